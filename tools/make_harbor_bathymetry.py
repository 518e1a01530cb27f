#!/usr/bin/env python3
"""Writes lang_examples/harbor_bathymetry.asc, the sea floor of the default
scene: an invented but plausible small harbour, not survey data.

A beach in the west shelving to 12 m in the east, a dredged north-south
channel, a sand shoal in the north-west and metre-scale sand waves. 64 x 64
cells of 3.5 m centred on (0, 0): 224 m square, covering the aerial camera's
~210 m footprint. Depth positive down, metres (values = "depth").

Run from the repository root:  python3 tools/make_harbor_bathymetry.py
"""
import math

N, CELL = 64, 3.5
HALF = N * CELL / 2


def depth(x, y):
    t = (x + HALF) / (2 * HALF)                    # 0 at the beach, 1 offshore
    d = 0.5 + 11.5 * t ** 1.4                      # shelving floor
    d += 3.0 * math.exp(-((x - 50.0) / 12.0) ** 2)  # dredged channel
    d -= 4.0 * math.exp(-((x + 30.0) ** 2 + (y - 50.0) ** 2) / 15.0 ** 2)  # shoal
    d += 0.2 * math.sin(2 * math.pi * (x + 0.3 * y) / 14.0)  # sand waves
    return max(0.4, min(d, 13.0))


def main():
    lines = [
        f"ncols {N}",
        f"nrows {N}",
        f"xllcorner {-HALF}",
        f"yllcorner {-HALF}",
        f"cellsize {CELL}",
        "NODATA_value -9999",
    ]
    # ESRI ASCII rows run from north to south.
    for j in reversed(range(N)):
        y = -HALF + (j + 0.5) * CELL
        lines.append(" ".join(f"{depth(-HALF + (i + 0.5) * CELL, y):.2f}" for i in range(N)))
    with open("lang_examples/harbor_bathymetry.asc", "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
