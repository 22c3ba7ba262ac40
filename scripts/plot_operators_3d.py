#!/usr/bin/env python3
"""Plots the slice y = 0.5 of the 3-D discretisation benchmark (docs/operators_3d.md).

Reads the CSV written by `mrisph-bench operators-3d --csv FILE` (x, z, d, exact_lap and the
Laplacian errors per order and mode) and writes a PNG with one panel per column: |error| of
lap G relative to max |lap G| over the slice, on a log colour scale, each particle drawn as
a square of its spacing.

    python3 scripts/plot_operators_3d.py slice.csv docs/img/operators_3d_laplacian_error.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402


def main(src, dst):
    with open(src) as f:
        rows = list(csv.DictReader(f))
    cols = [c for c in rows[0] if c.startswith("err_lap_")]
    x = np.array([float(r["x"]) for r in rows])
    z = np.array([float(r["z"]) for r in rows])
    d = np.array([float(r["d"]) for r in rows])
    scale = max(abs(float(r["exact_lap"])) for r in rows)
    norm = LogNorm(vmin=1e-5, vmax=1.0)
    fig, axes = plt.subplots(1, len(cols), figsize=(4.2 * len(cols), 4.4), constrained_layout=True)
    for ax, c in zip(axes, cols):
        e = np.array([abs(float(r[c])) for r in rows]) / scale
        patches = [Rectangle((xi - di / 2, zi - di / 2), di, di) for xi, zi, di in zip(x, z, d)]
        pc = PatchCollection(patches, cmap="viridis", norm=norm, linewidth=0)
        pc.set_array(np.clip(e, 1e-5, 1.0))
        ax.add_collection(pc)
        for zi in (0.25, 0.75):
            ax.axhline(zi, color="white", lw=0.6, ls="--")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_aspect("equal")
        order, mode = c.split("_")[2:4]
        ax.set_title(f"{order} order, {mode}: max {e.max():.2e}")
        ax.set_xlabel("x")
        ax.set_ylabel("z")
    fig.colorbar(pc, ax=axes, shrink=0.8, label="|lap G error| / max |lap G| (slice y = 0.5)")
    fig.savefig(dst, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
