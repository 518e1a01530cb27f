"""Render the clear-ocean scene at two chlorophyll concentrations and plot
Ed(z) and the remote-sensing reflectance Rrs(λ) = Lw / Ed(0⁺).

    tools/test                            # or: pip install ./python
    target/py/bin/python examples/python/profile.py   # writes out/python/profile.png

Without matplotlib the numbers are printed instead of plotted.
"""

from pathlib import Path

import numpy as np

import shoal

REPO = Path(__file__).resolve().parents[2]
OUT = REPO / "out" / "python"
SCENE = REPO / "lang_examples" / "clear_ocean.shoal"


def array(result, name):
    v = result[name]
    return np.asarray(v.values if hasattr(v, "values") else v)


runs = {}
for chl in ("0.05 mg/m^3", "2 mg/m^3"):
    scene = shoal.compile(SCENE, set={"chl": chl})
    profile = scene.render(quality="draft", photons=300_000, seed=1, progress=True)["profile"]
    runs[chl] = {
        "depth": array(profile, "depth"),
        "wavelength": array(profile, "wavelength"),
        "Ed": array(profile, "Ed"),  # (depth, wavelength), W m^-2 nm^-1
        "Rrs": array(profile, "Lw_above") / array(profile, "Ed_above"),  # 1/sr
    }

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    for chl, r in runs.items():
        print(f"chl = {chl}")
        print("  wavelength (nm)   Rrs (1/sr)   Ed(5 m) (W m^-2 nm^-1)")
        i5 = int(np.argmin(abs(r["depth"] - 5)))
        for w, q, e in zip(r["wavelength"], r["Rrs"], r["Ed"][i5]):
            print(f"  {w:8.0f}          {q:.4g}     {e:.4g}")
else:
    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 4))
    for chl, r in runs.items():
        i = int(np.argmin(abs(r["wavelength"] - 480)))
        left.semilogx(r["Ed"][:, i], r["depth"], "o-", label=f"{chl}, 480 nm")
        right.plot(r["wavelength"], r["Rrs"], "o-", label=chl)
    left.invert_yaxis()
    left.set_xlabel("Ed (W m$^{-2}$ nm$^{-1}$)")
    left.set_ylabel("depth (m)")
    left.legend(fontsize=8)
    right.set_xlabel("wavelength (nm)")
    right.set_ylabel("Rrs (sr$^{-1}$)")
    right.legend(fontsize=8)
    fig.tight_layout()
    OUT.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT / "profile.png", dpi=120)
    print(f"wrote {OUT / 'profile.png'}")
