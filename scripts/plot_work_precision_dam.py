#!/usr/bin/env python3
"""The dam break's work-precision diagram from scripts/work-precision-dam.sh's JSON reports.

Usage: python3 scripts/plot_work_precision_dam.py OUT_DIR SUMMARY.json IMAGE.png [T0,T1]

The surge front Z/a of every run, every 0.01 in T = t sqrt(2 g / a) from T0 to T1 (default 0.5
to 1.4), against the front of the reference run (OUT_DIR/dam_reference.json, the uniform layout
at a finer spacing): the RMS and the largest |Z / Z_ref - 1| over those times, against the wall
time of the whole run from rest to T = 3 (log-log), one line per configuration over its
resolutions. Writes the figures to SUMMARY.json and draws IMAGE.png.

The default window ends before T = 1.45, where the thin tip of the a/112 reference's front parts
from the fluid behind it (docs/performance.md): from there on the front is a particle-scale
event's and does not converge with the resolution; the summary also gives every run's figures
over 0.5 <= T <= 3.
"""
import glob
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# The converging part of the front (module documentation) and the experiments' whole window.
DEFAULT_WINDOW = (0.5, 1.4)
FULL_WINDOW = (0.5, 3.0)


def configuration(label):
    """'dam MR graded hybrid' -> 'MR hybrid, graded walls'; 'dam uniform fine hybrid' -> 'uniform fine'."""
    words = label.split()[1:]
    if words[0] == "uniform":
        return "uniform fine"
    if words[1] == "graded":
        return f"MR {words[2]}, graded walls"
    return f"MR {words[1]}, fine walls"


def errors(run, reference, dense_every, dense_from, window):
    """RMS and worst |Z / Z_ref - 1| over the window (None when the run did not reach its end)."""
    ratios = []
    for k, (z, z_ref) in enumerate(zip(run["front_dense_over_a"], reference["front_dense_over_a"])):
        t = dense_from + k * dense_every
        if window[0] - 1e-9 <= t <= window[1] + 1e-9:
            ratios.append(z / z_ref - 1.0)
    expected = round((window[1] - window[0]) / dense_every) + 1
    if len(ratios) < expected:
        return None, None
    rms = math.sqrt(sum(r * r for r in ratios) / len(ratios))
    worst = max(ratios, key=abs)
    return rms, worst


def main():
    out, summary_path, image = sys.argv[1], sys.argv[2], sys.argv[3]
    window = tuple(float(t) for t in sys.argv[4].split(",")) if len(sys.argv) > 4 else DEFAULT_WINDOW
    ref_report = json.load(open(os.path.join(out, "dam_reference.json")))
    reference = ref_report["runs"][0]
    every, start = ref_report["front_dense_every_T"], ref_report["front_dense_from_T"]
    rows = []
    for path in sorted(glob.glob(os.path.join(out, "dam_n*.json"))):
        report = json.load(open(path))
        assert report["front_dense_every_T"] == every and report["front_dense_from_T"] == start
        for run in report["runs"]:
            if "error" in run:
                continue
            rms, worst = errors(run, reference, every, start, window)
            rms_full, worst_full = errors(run, reference, every, start, FULL_WINDOW)
            rows.append(dict(configuration=configuration(run["label"]),
                             coarse_spacings_per_width=report["coarse_spacings_per_width"],
                             particles=run["particles"], steps=run["steps"],
                             wall_seconds=run["wall_seconds"], reached_T=run["reached_T"],
                             front_rms_error=rms, front_worst_error=worst,
                             front_rms_error_to_T3=rms_full, front_worst_error_to_T3=worst_full))
    rows.sort(key=lambda r: (r["configuration"], r["coarse_spacings_per_width"]))
    summary = dict(command="bash scripts/work-precision-dam.sh", threads=ref_report["threads"],
                   reference=dict(label=reference["label"],
                                  coarse_spacings_per_width=ref_report["coarse_spacings_per_width"],
                                  particles=reference["particles"], steps=reference["steps"],
                                  wall_seconds=reference["wall_seconds"]),
                   window_T=list(window), every_T=every, runs=rows)
    with open(summary_path, "w") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")

    styles = {"uniform fine": ("k", "o", "-")}
    colours = {"fixed": "tab:blue", "variable": "tab:green", "hybrid": "tab:red"}
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    for name in sorted({r["configuration"] for r in rows}):
        pts = [r for r in rows if r["configuration"] == name and r["front_rms_error"] is not None]
        if not pts:
            continue
        if name in styles:
            colour, marker, line = styles[name]
        else:
            mode = name.split()[1].rstrip(",")
            colour = colours.get(mode, "tab:gray")
            marker, line = ("s", "--") if "graded" in name else ("^", ":")
        ax.plot([r["wall_seconds"] for r in pts], [r["front_rms_error"] for r in pts],
                marker=marker, linestyle=line, color=colour, label=name)
        for r in pts:
            ax.annotate(f"a/{2 * r['coarse_spacings_per_width']}", (r["wall_seconds"], r["front_rms_error"]),
                        textcoords="offset points", xytext=(4, 3), fontsize=7, color=colour)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"wall time of the run to T = 3 [s], {ref_report['threads']} threads")
    ax.set_ylabel(f"front error: RMS of Z / Z_ref - 1, {window[0]:g} <= T <= {window[1]:g}")
    ax.set_title(f"2-D dam break: front against the uniform a/{2 * ref_report['coarse_spacings_per_width']} run "
                 "(labels: fine spacing)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(image, dpi=120)
    for r in rows:
        rms = "-" if r["front_rms_error"] is None else f"{100 * r['front_rms_error']:.2f} %"
        worst = "-" if r["front_worst_error"] is None else f"{100 * r['front_worst_error']:+.2f} %"
        rms_full = "-" if r["front_rms_error_to_T3"] is None else f"{100 * r['front_rms_error_to_T3']:.2f} %"
        print(f"{r['configuration']:<28} a/{2 * r['coarse_spacings_per_width']:<4} {r['particles']:>7} "
              f"{r['wall_seconds']:>9.2f} s  rms {rms:>8}  worst {worst:>8}  (to T = 3: rms {rms_full})")
    print(f"summary written to {summary_path}, picture to {image}")


if __name__ == "__main__":
    main()
