#!/usr/bin/env python3
"""Pictures of the 3-D wall cases (docs/walls_3d.md) from the CSV files of
`mrisph-bench walls-3d` (scripts/walls-3d.sh): the duct's velocity across the duct against the
series solution, and the still tank's pressure against depth."""
import csv
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

DATA = "docs/data"
IMG = "docs/img"


def rows(path):
    with open(path) as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def duct():
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, marker in [("uniform", "o"), ("mr", "s")]:
        path = f"{DATA}/walls_3d_duct_{name}.csv"
        if not os.path.exists(path):
            continue
        r = rows(path)
        run = json.load(open(f"{DATA}/walls_3d_duct_{name}.json"))["runs"][0]
        t = run["samples"][-1]["t_nu_over_l2"]
        # The particles within 0.75 spacings of the mid-plane z = L/2 (the two rows beside it),
        # binned by their lattice column in y and averaged along x and over the two rows.
        line = {}
        for p in r:
            d = p["spacing"]
            if abs(p["z"] - 0.5) < 0.75 * d:
                key = (d, round(p["y"] / d - 0.5))
                line.setdefault(key, []).append((p["y"], p["u"], p["series"]))
        keys = sorted(line, key=lambda k: (k[1] + 0.5) * k[0])
        mean = lambda k, c: sum(v[c] for v in line[k]) / len(line[k])
        ys = [mean(k, 0) for k in keys]
        u = [mean(k, 1) for k in keys]
        s = [mean(k, 2) for k in keys]
        z0 = 0.5
        ax.plot(ys, u, marker, mfc="none", label=f"SPH {name}, nu t / L^2 = {t}")
        ax.plot(ys, s, "-", lw=1, label=f"series at the same particles ({name})")
    ax.set_xlabel("y / L")
    ax.set_ylabel("u / U_c")
    ax.set_title("Square duct: u across the duct near z = L/2")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(f"{IMG}/walls_3d_duct_profile.png", dpi=120)


def tank():
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, marker in [("uniform", "o"), ("mr", "s")]:
        path = f"{DATA}/walls_3d_tank_{name}.csv"
        if not os.path.exists(path):
            continue
        r = rows(path)
        ax.plot([p["pressure"] / 9810 for p in r], [p["z"] for p in r], marker,
                mfc="none", ms=3, label=f"SPH {name}")
    r = rows(f"{DATA}/walls_3d_tank_uniform.csv")
    zs = sorted(p["z"] for p in r)
    ax.plot([p["hydrostatic"] / 9810 for p in sorted(r, key=lambda p: p["z"])], zs, "k-",
            lw=1, label="rho g (h_s - z)")
    ax.set_xlabel("p / (rho g H)")
    ax.set_ylabel("z / H")
    ax.set_title("3-D still tank: pressure against depth")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(f"{IMG}/walls_3d_tank_pressure.png", dpi=120)


if __name__ == "__main__":
    os.makedirs(IMG, exist_ok=True)
    duct()
    tank()
