#!/usr/bin/env python3
"""The work-precision diagram from scripts/work-precision.sh's JSON reports.

Usage: python3 scripts/plot_work_precision.py OUT_DIR IMAGE.png

Pressure rel. L2 error at T against the computer time of the run (wall clock of the steps,
log-log), one line per configuration over its resolutions: mrisph's fixed, variable and hybrid
modes on the band layout, the uniform fine lattice, and PySPH's ISPH where OUT_DIR/pysph.json
exists.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    out, image = sys.argv[1], sys.argv[2]
    mrisph = json.load(open(os.path.join(out, "mrisph.json")))
    series = {}
    for r in mrisph["runs"]:
        key = "mrisph uniform fine" if r["layout"] == "uniform" else f"mrisph {r['mode']} (band)"
        series.setdefault(key, []).append(r)
    pysph_path = os.path.join(out, "pysph.json")
    if os.path.exists(pysph_path):
        series["PySPH ISPH (uniform)"] = json.load(open(pysph_path))["runs"]
    styles = {
        "mrisph fixed (band)": ("tab:blue", "s"),
        "mrisph variable (band)": ("tab:orange", "^"),
        "mrisph hybrid (band)": ("tab:green", "o"),
        "mrisph uniform fine": ("tab:purple", "D"),
        "PySPH ISPH (uniform)": ("tab:red", "x"),
    }
    fig, ax = plt.subplots(figsize=(7, 5))
    for name, runs in series.items():
        runs = sorted(runs, key=lambda r: r["seconds"])
        colour, marker = styles.get(name, ("k", "."))
        ax.loglog([r["seconds"] for r in runs], [r["pressure_error"] for r in runs],
                  marker=marker, color=colour, label=name)
        for r in runs:
            ax.annotate(f"{r['particles'] // 1000}k", (r["seconds"], r["pressure_error"]),
                        textcoords="offset points", xytext=(4, 4), fontsize=7, color=colour)
    ax.set_xlabel(f"computer time of the run to t = {mrisph['t_end']} s [s], {mrisph['threads']} threads")
    ax.set_ylabel("pressure rel. L2 error at the end")
    ax.set_title("Taylor-Green vortex, Re = 1e6: error against computer time")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(image, dpi=120)
    print(f"plot_work_precision: {image}")


if __name__ == "__main__":
    main()
