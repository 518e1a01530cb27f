"""The Python package against the same physics the Rust tests check, plus
what only a Python host sees: diagnostics as objects, numpy/xarray results,
thread-count determinism, Ctrl-C and progress callbacks."""

import _thread
import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import shoal

REPO = Path(__file__).resolve().parents[2]
SLAB = REPO / "lang_examples" / "validation" / "slab.shoal"


def fresnel_unpolarised(mu_i: float, n1: float, n2: float) -> float:
    """Fresnel reflectance of unpolarised light (textbook equations)."""
    sin_t = n1 / n2 * math.sqrt(max(0.0, 1.0 - mu_i * mu_i))
    if sin_t >= 1.0:
        return 1.0
    mu_t = math.sqrt(1.0 - sin_t * sin_t)
    rs = (n1 * mu_i - n2 * mu_t) / (n1 * mu_i + n2 * mu_t)
    rp = (n1 * mu_t - n2 * mu_i) / (n1 * mu_t + n2 * mu_i)
    return 0.5 * (rs * rs + rp * rp)


def as_arrays(result):
    """A radiometer result as a dict of arrays, whichever form it came in."""
    if hasattr(result, "data_vars"):
        return {k: result[k].values for k in result.variables}
    return result


@pytest.mark.parametrize("zenith,a", [(0.0, 0.1), (30.0, 0.2), (60.0, 0.05)])
def test_pure_absorber_follows_beer_lambert_through_the_surface(zenith, a):
    scene = shoal.compile(
        SLAB,
        set={
            "a": f"{a} /m",
            "b": "0 /m",
            "sun_zenith": f"{zenith} deg",
            "depths": "[0 m, 1 m, 3 m, 8 m]",
        },
    )
    n = scene.ir["surface"]["n_water"][0]
    res = as_arrays(scene.render(photons=200_000, seed=1)["profile"])
    mu0 = math.cos(math.radians(zenith))
    ed_above = res["Ed_above"][0]
    t = 1.0 - fresnel_unpolarised(mu0, 1.0, n)
    mu_w = math.sqrt(1.0 - (1.0 - mu0 * mu0) / (n * n))
    for i, z in enumerate(res["depth"]):
        want = ed_above * t * math.exp(-a * z / mu_w)
        got, se = res["Ed"][i, 0], res["Ed_stderr"][i, 0]
        # The sun's disk changes mu_w by < 1e-4 relative.
        assert abs(got - want) <= 4 * se + 2e-4 * want, (z, got, want, se)
        assert res["Eu"][i, 0] == 0.0


def test_results_are_bit_identical_at_any_thread_count():
    scene = shoal.compile(SLAB, set={"depths": "[0 m, 2 m, 5 m]"})
    one = scene.render(photons=30_000, seed=7, threads=1)
    two = scene.render(photons=30_000, seed=7, threads=2)
    a, b = as_arrays(one["profile"]), as_arrays(two["profile"])
    for k in ("Ed", "Eu", "Eod", "Lu"):
        assert np.array_equal(a[k], b[k], equal_nan=True), k
    other = as_arrays(scene.render(photons=30_000, seed=8, threads=2)["profile"])
    assert not np.array_equal(a["Eu"], other["Eu"]), "the seed must matter"


def test_a_camera_comes_back_as_a_cube_with_its_wavelengths():
    cam = REPO / "lang_examples" / "validation" / "slab_camera.shoal"
    scene = shoal.compile(cam, set={"resolution": "6"})
    res = scene.render(quality="draft", photons=20_000, seed=3, threads=2)
    img = res["view"]
    cube = img.values if hasattr(img, "values") else img["radiance"]
    assert cube.shape == (6, 6, 1)
    assert np.all(np.isfinite(cube)) and np.all(cube >= 0) and cube.sum() > 0
    same = scene.render(quality="draft", photons=20_000, seed=3, threads=1)["view"]
    assert np.array_equal(cube, same.values if hasattr(same, "values") else same["radiance"])


def test_without_xarray_results_are_dicts_of_arrays(monkeypatch):
    monkeypatch.setattr(shoal, "_xarray", lambda: None)
    res = shoal.compile(SLAB, set={"depths": "[0 m, 1 m]"}).render(photons=5_000, seed=1)
    r = res["profile"]
    assert isinstance(r, dict)
    assert r["Ed"].shape == (2, 1) and list(r["depth"]) == [0.0, 1.0]
    assert r["wavelength"][0] == 550.0
    assert res.report["seed"] == 1 and res.report["photons"] == 5_000


def test_xarray_results_carry_coordinates_and_units():
    xr = pytest.importorskip("xarray")
    ds = shoal.compile(SLAB, set={"depths": "[0 m, 1 m]"}).render(photons=5_000, seed=1)["profile"]
    assert isinstance(ds, xr.Dataset)
    assert ds["Ed"].dims == ("depth", "wavelength")
    assert list(ds["depth"].values) == [0.0, 1.0]
    assert "W" in ds["Ed"].attrs["units"]


def test_bad_text_gives_diagnostics_with_spans_and_help():
    text = "import std.water\nbands 550 nm\nsun { zenith = 30 m  irradiance = 1 W/m^2/nm }\nmedium m { base = water.sea }\n"
    diags = shoal.check(text)
    errors = [d for d in diags if d.is_error]
    assert [d.code for d in errors] == ["shoal::unit::mismatch"]
    d = errors[0]
    assert "zenith" in d.message
    lab = d.labels[0]
    assert lab.line == 3 and text.splitlines()[2][lab.column - 1 :].startswith("30 m")
    assert "zenith" in str(d) and "│" in str(d)  # the rendered excerpt
    with pytest.raises(shoal.CompileError) as e:
        shoal.compile(text)
    assert e.value.diagnostics[0].code == "shoal::unit::mismatch"


def test_a_misspelt_field_suggests_the_right_one():
    text = "import std.water\nbands 550 nm\nsun { zenit = 30 deg  irradiance = 1 W/m^2/nm }\nmedium m { base = water.sea }\n"
    unknown = [d for d in shoal.check(text) if d.code == "shoal::field::unknown"]
    assert unknown and unknown[0].help == "did you mean `zenith`?"


def test_a_bad_override_is_a_diagnostic_not_a_crash():
    diags = shoal.check(SLAB, set={"a": "3 m/s"})
    assert any(d.is_error and d.code.startswith("shoal::") for d in diags)


def test_ir_and_plan_are_dicts():
    scene = shoal.compile(SLAB)
    assert scene.ir["bands"]["center_nm"] == [550.0]
    plan = scene.plan()
    names = {p["name"]: p for p in plan["passes"]}
    assert names["sun_photons"]["enabled"] and names["sun_photons"]["reason"]


def test_ctrl_c_cancels_a_render_promptly():
    scene = shoal.compile(SLAB, set={"b": "1 /m"})
    timer = threading.Timer(0.5, _thread.interrupt_main)
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        scene.render(photons=500_000_000, seed=1)
    took = time.monotonic() - start
    timer.cancel()
    # 500 M photons take minutes; the cancel lands within a pass-1 chunk.
    assert took < 20, f"took {took:.1f} s to stop"


def test_progress_is_reported_and_an_error_in_it_stops_the_render():
    scene = shoal.compile(SLAB, set={"b": "1 /m"})
    seen = []

    def progress(stage, done, total):
        seen.append((stage, done, total))
        if len(seen) >= 3:
            raise RuntimeError("enough")

    start = time.monotonic()
    with pytest.raises(RuntimeError, match="enough"):
        scene.render(photons=500_000_000, seed=1, progress=progress)
    assert time.monotonic() - start < 20
    assert len(seen) == 3 and all(isinstance(s, str) for s, _, _ in seen)


def test_sweep_returns_the_look_up_table():
    table = shoal.sweep(
        SLAB,
        vary={"a": ["0.1 /m", "0.4 /m"]},
        photons=5_000,
        seed=1,
    )
    rows = table.to_dict("records") if hasattr(table, "to_dict") else table
    ed = {(r["a"], r["depth"]): r["value"] for r in rows if r["quantity"] == "Ed"}
    # More absorption, less light at depth.
    assert ed[("0.4 /m", 10.0)] < ed[("0.1 /m", 10.0)]
    assert {r["sensor"] for r in rows} == {"profile"}
