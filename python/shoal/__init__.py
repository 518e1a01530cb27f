"""Shoal from Python: compile a scene, render it, get numpy arrays back.

    import shoal
    scene = shoal.compile("lang_examples/clear_ocean.shoal", set={"wind": "8 m/s"})
    results = scene.render(quality="draft", photons=200_000, seed=1)
    ed = results["profile"]["Ed"]          # xarray.DataArray (depth, wavelength)

Radiometers come back as an ``xarray.Dataset`` (dimensions ``depth`` and
``wavelength``) when xarray is installed, else as a dict of numpy arrays
with the coordinates under ``"depth"`` and ``"wavelength"``; cameras as an
``xarray.DataArray`` (``y``, ``x``, ``wavelength``) or a dict with
``"radiance"``. Units: W m⁻² nm⁻¹ for irradiances, W m⁻² sr⁻¹ nm⁻¹ for
radiances, nm, m (each variable's ``units`` attribute says).

The GIL is released while Shoal renders; Ctrl-C stops the render and
raises ``KeyboardInterrupt``. The same scene and seed give bit-identical
results at any ``threads``.
"""

from __future__ import annotations

import itertools
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

from . import _native

__all__ = [
    "Diagnostic",
    "Label",
    "CompileError",
    "Scene",
    "Results",
    "check",
    "compile",
    "sweep",
    "version",
]

__version__ = _native.version()

Source = Union[str, os.PathLike]


def version() -> str:
    """The version of the Shoal crate this package was built from."""
    return _native.version()


@dataclass(frozen=True)
class Label:
    """A labelled stretch of source text (1-based lines and columns)."""

    file: str
    start: int
    end: int
    line: int
    column: int
    end_line: int
    end_column: int
    message: str


@dataclass(frozen=True)
class Diagnostic:
    """One error or warning, as the CLI reports it.

    ``str(d)`` is the rendered text, with the source excerpt and help.
    """

    code: str
    severity: str
    message: str
    help: Optional[str]
    labels: Sequence[Label]
    text: str = field(repr=False)

    @property
    def is_error(self) -> bool:
        return self.severity == "error"

    def __str__(self) -> str:
        return self.text


class CompileError(ValueError):
    """The scene has errors; ``.diagnostics`` lists them (and any warnings)."""

    def __init__(self, diagnostics: Sequence[Diagnostic]):
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(str(d) for d in self.diagnostics if d.is_error))


def _diagnostics(text: str) -> list[Diagnostic]:
    out = []
    for d in json.loads(text):
        labels = [Label(**lab) for lab in d.pop("labels")]
        out.append(Diagnostic(labels=labels, **d))
    return out


def _looks_like_path(source: Source) -> bool:
    if isinstance(source, os.PathLike):
        return True
    return "\n" not in source and source.endswith(".shoal")


def _overrides(values: Optional[Mapping[str, Any]]) -> list[tuple[str, str]]:
    """``set=`` values as Shoal text: strings as written, numbers plain."""
    if not values:
        return []
    return [(str(k), v if isinstance(v, str) else repr(v)) for k, v in values.items()]


def _compile(source: Source, set=None, allow: Iterable[Source] = ()):
    allow = [str(a) for a in allow]
    if _looks_like_path(source):
        native, diags = _native.compile_path(str(source), _overrides(set), allow)
    else:
        native, diags = _native.compile_text(source, "scene.shoal", None, _overrides(set), allow)
    return native, _diagnostics(diags)


def check(source: Source, set: Optional[Mapping[str, Any]] = None, allow: Iterable[Source] = ()) -> list[Diagnostic]:
    """Diagnostics of a scene (a path ending in ``.shoal``, or scene text)."""
    return _compile(source, set, allow)[1]


def compile(source: Source, set: Optional[Mapping[str, Any]] = None, allow: Iterable[Source] = ()) -> "Scene":
    """Compiles a scene (a path ending in ``.shoal``, or scene text).

    ``set`` overrides the scene's params with Shoal expressions
    (``{"wind": "8 m/s"}``). Raises :class:`CompileError` on errors; the
    warnings are in ``scene.warnings``.
    """
    native, diags = _compile(source, set, allow)
    if native is None:
        raise CompileError(diags)
    return Scene(native, [d for d in diags if not d.is_error])


class Scene:
    """A compiled scene: its scene graph (``.ir``), plan and renders."""

    def __init__(self, native, warnings: Sequence[Diagnostic]):
        self._native = native
        self.warnings = list(warnings)

    @property
    def ir(self) -> dict:
        """The scene graph as a dict (what ``shoal compile`` prints)."""
        return json.loads(self._native.ir_json())

    def plan(self) -> dict:
        """The effects plan: which passes run, and why."""
        return json.loads(self._native.plan_json())

    def render(
        self,
        quality: Optional[str] = None,
        photons: Optional[int] = None,
        seed: Optional[int] = None,
        threads: Optional[int] = None,
        progress: Union[bool, Callable[[str, int, int], None]] = False,
    ) -> "Results":
        """Renders every sensor; returns :class:`Results` keyed by sensor name.

        ``quality`` is ``"draft"``, ``"standard"`` or ``"final"``; ``photons``
        and ``seed`` override the scene's ``render { }`` block; ``threads``
        sizes this render's own thread pool (default: all cores).
        ``progress=True`` prints the stage and count to stderr; a callable
        gets ``(stage, done, total)`` about ten times a second.
        """
        callback = _print_progress if progress is True else (progress or None)
        meta, arrays = self._native.render(quality, photons, seed, threads, callback)
        if progress is True:
            _print_progress.finish()
        return Results._build(json.loads(meta), dict(arrays))


class _Printer:
    """``progress=True``: one line on stderr, rewritten in place."""

    def __init__(self):
        self.last = ""

    def __call__(self, stage: str, done: int, total: int) -> None:
        import sys

        line = f"{stage}: {done}/{total}" if total else stage
        if line != self.last:
            sys.stderr.write("\r" + line.ljust(len(self.last)))
            sys.stderr.flush()
            self.last = line

    def finish(self) -> None:
        import sys

        if self.last:
            sys.stderr.write("\n")
        self.last = ""


_print_progress = _Printer()


def _xarray():
    try:
        import xarray

        return xarray
    except ImportError:
        return None


class Results(dict):
    """Sensor name → its result; ``.report`` has the run's facts (passes
    with their reasons and times, seed, photons, warnings)."""

    report: dict

    @classmethod
    def _build(cls, meta: dict, arrays: Mapping[str, bytes]) -> "Results":
        xr = _xarray()
        out = cls()
        for r in meta["radiometers"]:
            out[r["sensor"]] = _radiometer(r, xr)
        wl = np.asarray(meta["wavelengths_nm"], dtype=float)
        for c in meta["cameras"]:
            data = np.frombuffer(arrays[c["name"]], dtype="<f8")
            cube = data.reshape(c["height"], c["width"], c["bands"]).copy()
            out[c["name"]] = _camera(cube, wl, xr)
        out.report = {k: meta[k] for k in ("passes", "seed", "photons", "photons_stored", "warnings")}
        return out


def _radiometer(r: dict, xr):
    depth = np.asarray(r["depths_m"], dtype=float)
    wl = np.asarray(r["bands_nm"], dtype=float)
    units = r.get("units", {})

    def grid(rows) -> np.ndarray:
        return np.array([[np.nan if v is None else v for v in row] for row in rows], dtype=float).reshape(
            len(depth), len(wl)
        )

    profiles = {}
    for name, rows in r["quantities"].items():
        profiles[name] = grid(rows)
        if name in r.get("stderr", {}):
            profiles[name + "_stderr"] = grid(r["stderr"][name])
    for name, rows in r.get("products", {}).items():
        profiles[name] = grid(rows)
    above = {f"{k}_above": np.asarray(v, dtype=float) for k, v in r.get("above_surface", {}).items()}
    if xr is None:
        out = {"depth": depth, "wavelength": wl, **profiles, **above, "units": units}
        return out
    ds = xr.Dataset(coords={"depth": ("depth", depth, {"units": "m"}), "wavelength": ("wavelength", wl, {"units": "nm"})})
    for name, v in profiles.items():
        base = name[: -len("_stderr")] if name.endswith("_stderr") else name
        ds[name] = (("depth", "wavelength"), v, {"units": units.get(base, "")} if base in units else {})
    for name, v in above.items():
        ds[name] = (("wavelength",), v, {"units": units.get(name[: -len("_above")], "")})
    ds.attrs["sensor"] = r["sensor"]
    ds.attrs["view_deg"] = list(r.get("view_deg", []))
    return ds


def _camera(cube: np.ndarray, wl: np.ndarray, xr):
    if xr is None:
        return {"radiance": cube, "wavelength": wl, "units": "W/m^2/sr/nm"}
    return xr.DataArray(
        cube,
        dims=("y", "x", "wavelength"),
        coords={"wavelength": ("wavelength", wl, {"units": "nm"})},
        attrs={"units": "W/m^2/sr/nm", "long_name": "radiance"},
        name="radiance",
    )


def sweep(
    source: Source,
    vary: Mapping[str, Sequence[Any]],
    sensor: Optional[str] = None,
    allow: Iterable[Source] = (),
    **render: Any,
):
    """Renders every combination of the ``vary`` params (``{"wind": ["2 m/s",
    "8 m/s"]}``) and returns the look-up table: a ``pandas.DataFrame`` with
    one row per (combination, sensor, quantity, depth, wavelength) and the
    params as columns, or a list of row dicts when pandas is absent.
    Radiometers only; ``sensor`` picks one. ``render`` goes to
    :meth:`Scene.render` (quality, photons, seed, threads, progress).
    """
    names = list(vary)
    rows = []
    for combo in itertools.product(*(vary[n] for n in names)):
        values = dict(zip(names, combo))
        results = compile(source, set=values, allow=allow).render(**render)
        for name, res in results.items():
            if sensor is not None and name != sensor:
                continue
            rows.extend(_rows(name, res, values))
    try:
        import pandas

        return pandas.DataFrame(rows)
    except ImportError:
        return rows


def _rows(name: str, res, values: Mapping[str, Any]) -> list[dict]:
    """Long-form rows of one radiometer result (cameras are skipped)."""
    if hasattr(res, "data_vars"):
        depth, wl = res["depth"].values, res["wavelength"].values
        data = {k: res[k].values for k in res.data_vars if res[k].dims == ("depth", "wavelength")}
    elif isinstance(res, dict) and "depth" in res:
        depth, wl = res["depth"], res["wavelength"]
        data = {k: v for k, v in res.items() if isinstance(v, np.ndarray) and v.shape == (len(depth), len(wl))}
    else:
        return []
    rows = []
    for q, v in data.items():
        if q.endswith("_stderr"):
            continue
        err = data.get(q + "_stderr")
        for i, z in enumerate(depth):
            for j, w in enumerate(wl):
                row = dict(values)
                row.update(sensor=name, quantity=q, depth=float(z), wavelength=float(w), value=float(v[i, j]))
                if err is not None:
                    row["stderr"] = float(err[i, j])
                rows.append(row)
    return rows
