#!/usr/bin/env python3
"""The pictures of docs/periodic_3d.md from the CSV files `mrisph-bench periodic-3d` writes.

    python3 scripts/plot_periodic_3d.py [DATA_DIR [IMG_DIR]]   (defaults: docs/data, docs/img)

Writes periodic_3d_vortex_pressure.png (the extruded vortex's pressure and its error on the
slice z < d at the end), periodic_3d_vortex_energy.png (E_k / E_k,exact, velocity and pressure
errors over time, 3-D against 2-D) and periodic_3d_abc_error.png (the ABC flow's velocity
error and E_k over time), each from the files present.
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

data = sys.argv[1] if len(sys.argv) > 1 else "docs/data"
img = sys.argv[2] if len(sys.argv) > 2 else "docs/img"


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def col(rs, key):
    return np.array([float(r[key]) for r in rs])


slice_path = os.path.join(data, "periodic_3d_vortex_slice_hybrid.csv")
if os.path.exists(slice_path):
    rs = rows(slice_path)
    x, y, d = col(rs, "x"), col(rs, "y"), col(rs, "spacing")
    p, pe = col(rs, "pressure"), col(rs, "pressure_exact")
    p = p - p.mean() + pe.mean()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.4))
    lim = np.abs(pe).max()
    for a, v, title, cmap, vmin, vmax in [
        (ax[0], p, "pressure (Pa)", "RdBu_r", -lim, lim),
        (ax[1], np.abs(p - pe), "|p - p_exact| (Pa)", "viridis", 0, None),
    ]:
        sc = a.scatter(x, y, c=v, s=(d / d.min()) ** 2 * 6, marker="s", cmap=cmap,
                       vmin=vmin, vmax=vmax, linewidths=0)
        a.set_aspect("equal")
        a.set_xlim(0, 1)
        a.set_ylim(0, 1)
        a.set_title(title)
        a.set_xlabel("x (m)")
        a.set_ylabel("y (m)")
        fig.colorbar(sc, ax=a)
    fig.suptitle("Extruded Taylor-Green vortex, hybrid, slice z < d, t = 1 s")
    fig.tight_layout()
    fig.savefig(os.path.join(img, "periodic_3d_vortex_pressure.png"), dpi=110)

vortex_path = os.path.join(data, "periodic_3d_vortex_hybrid.csv")
if os.path.exists(vortex_path):
    rs = rows(vortex_path)
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    for dim, style in [("2", "k-"), ("3", "r--")]:
        sel = [r for r in rs if r["dim"] == dim]
        t = col(sel, "t")
        ax[0].plot(t, col(sel, "energy_ratio"), style, label=f"{dim}-D")
        ax[1].plot(t, col(sel, "velocity_error"), style, label=f"{dim}-D")
        ax[2].plot(t, col(sel, "pressure_error"), style, label=f"{dim}-D")
    ax[0].axhline(1.0, color="grey", lw=0.8)
    for a, title in zip(ax, ["E_k / E_k,exact", "velocity rel. L2", "pressure rel. L2"]):
        a.set_title(title)
        a.set_xlabel("t (s)")
        a.legend()
    fig.suptitle("Taylor-Green vortex, hybrid: extruded along z (3-D) against the 2-D run")
    fig.tight_layout()
    fig.savefig(os.path.join(img, "periodic_3d_vortex_energy.png"), dpi=110)

abc_path = os.path.join(data, "periodic_3d_abc.csv")
if os.path.exists(abc_path):
    rs = rows(abc_path)
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for key in dict.fromkeys((r["layout"], r["mode"]) for r in rs):
        sel = [r for r in rs if (r["layout"], r["mode"]) == key]
        t = col(sel, "t")
        label = f"{key[0]}, {key[1]}"
        ax[0].plot(t, col(sel, "velocity_error"), label=label)
        ax[1].plot(t, col(sel, "energy_ratio"), label=label)
    ax[0].axhline(1e-2, color="grey", lw=0.8, ls=":")
    ax[1].axhline(1.0, color="grey", lw=0.8)
    ax[0].set_title("velocity rel. L2")
    ax[1].set_title("E_k / E_k,exact at the particles")
    for a in ax:
        a.set_xlabel("t (s)")
        a.legend()
    fig.suptitle("ABC flow, unit cube, to one e-folding time")
    fig.tight_layout()
    fig.savefig(os.path.join(img, "periodic_3d_abc_error.png"), dpi=110)
