"""Plots the curves of the wall-bounded cases against their references from the CSV files that
c_examples/wall_cases.c writes (bash scripts/wall-cases.sh), for docs/walls.md.

Usage: python3 scripts/plot_wall_cases.py [OUTDIR [IMGDIR]]   (defaults output/wall_cases, docs/img)
Needs matplotlib. Writes IMGDIR/poiseuille_profiles.png, wave_elevation.png, dam_front.png and
dam_probe.png from the runs present, prints the MR dam fronts against the uniform one, and,
when Python's vtk module is there, writes dam_frames.png (six frames of the uniform dam break
from its VTK series, the tank and the jet above it).
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

RUNS = ["uniform", "mr_fixed", "mr_variable", "mr_hybrid"]
STYLE = {"uniform": "k-", "mr_fixed": "b--", "mr_variable": "g:", "mr_hybrid": "r-."}
KOSHIZUKA_OKA = [(0, 1.0), (0.381, 1.111), (0.769, 1.252), (1.153, 1.505), (1.537, 1.892),
                 (1.935, 2.241), (2.323, 2.615), (2.719, 3.003), (3.096, 3.624)]
MARTIN_MOYCE = [(0.832, 1.217), (1.219, 1.474), (1.997, 2.292), (2.547, 2.995), (3.345, 4.134)]


def rows(out, name):
    path = os.path.join(out, name)
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def summary_entries(out, case):
    """The summary.json entries of a case by run name (empty without a summary)."""
    path = os.path.join(out, "summary.json")
    if not os.path.exists(path):
        return {}
    with open(path) as f:
        return {e["run"]: e for e in json.load(f)["runs"] if e["case"] == case}


def poiseuille(out, img):
    fig, axes = plt.subplots(1, 3, figsize=(12, 4), sharey=True)
    times = None
    for run in RUNS:
        data = rows(out, f"poiseuille_{run}.csv")
        if not data:
            continue
        times = sorted({r["t"] for r in data})
        for ax, t in zip(axes, times):
            sel = sorted((r for r in data if r["t"] == t), key=lambda r: r["y"])
            ax.plot([r["u"] for r in sel], [r["y"] for r in sel], STYLE[run], label=run, lw=1)
            if run == "uniform":
                ax.plot([r["u_series"] for r in sel], [r["y"] for r in sel], "o", mfc="none",
                        color="0.5", ms=3, label="series solution")
            ax.set_title(f"t = {t:g} H^2/nu")
            ax.set_xlabel("u (m/s)")
    axes[0].set_ylabel("y / H")
    axes[0].legend(fontsize=8)
    fig.suptitle("Channel flow from rest, Re = 10: velocity across the channel")
    fig.tight_layout()
    fig.savefig(os.path.join(img, "poiseuille_profiles.png"), dpi=90)


def wave(out, img):
    fig, ax = plt.subplots(figsize=(9, 4))
    linear = None
    entries = summary_entries(out, "wave")
    amplitude = 0.02
    for run in RUNS:
        data = rows(out, f"wave_{run}.csv")
        if not data:
            continue
        label = run
        e = entries.get(run, {})
        amplitude = e.get("amplitude", amplitude)
        # A record that is no standing wave (a failed run) leaves a residual of order A: the
        # driver's "standing_wave" (residual at most 0.1 A).
        if e.get("standing_wave") and e.get("fitted_period_ratio", -1) > 0:
            label += f" (fitted period {e['fitted_period_ratio']:.4f} T_lin)"
        ax.plot([r["t"] for r in data], [r["eta"] for r in data], STYLE[run], label=label, lw=1)
        linear = data
    if linear:
        ax.plot([r["t"] for r in linear], [r["eta_linear"] for r in linear], color="0.6", lw=3,
                alpha=0.5, label="linear theory")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("elevation at the left wall (m)")
    ax.set_ylim(-2 * amplitude, 2 * amplitude)  # a failing run leaves the frame
    ax.set_title(f"Standing wave, A = {amplitude:g} L, depth L/2")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(img, "wave_elevation.png"), dpi=90)


def dam(out, img):
    fig, ax = plt.subplots(figsize=(7, 5))
    fig2, ax2 = plt.subplots(figsize=(7, 4))
    for run in RUNS:
        data = rows(out, f"dam_{run}.csv")
        if not data:
            continue
        ax.plot([r["T"] for r in data], [r["Z_over_a"] for r in data], STYLE[run], label=run, lw=1)
        ax2.plot([r["T"] for r in data], [r["p_probe_over_rho_g_a"] for r in data], STYLE[run],
                 label=run, lw=1)
    ax.plot(*zip(*KOSHIZUKA_OKA), "s", mfc="none", color="m", label="Koshizuka and Oka 1996")
    ax.plot(*zip(*MARTIN_MOYCE), "^", mfc="none", color="c", label="Martin and Moyce 1952")
    ax.set_xlabel("T = t sqrt(2 g / a)")
    ax.set_ylabel("Z / a")
    ax.set_xlim(0, 3.5)
    ax.set_ylim(1, 4.2)
    ax.set_title("Dam break: surge front")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(img, "dam_front.png"), dpi=90)
    ax2.set_xlabel("T = t sqrt(2 g / a)")
    ax2.set_ylabel("p / (rho g a) at (4a, 0.2a)")
    ax2.set_ylim(-0.5, 8)  # a failing run's last steps leave the frame
    ax2.set_title("Dam break: pressure on the right wall")
    ax2.legend(fontsize=8)
    fig2.tight_layout()
    fig2.savefig(os.path.join(img, "dam_probe.png"), dpi=90)


def interpolate(series, t):
    """Linear interpolation of [(T, Z)] at t (None outside the series)."""
    for (t0, z0), (t1, z1) in zip(series, series[1:]):
        if t0 <= t <= t1:
            return z0 + (z1 - z0) * (t - t0) / (t1 - t0) if t1 > t0 else z0
    return None


def dam_fronts_against_uniform(out):
    """Prints each MR run's front against the uniform run's (signed %, at T = 0.5, 1, ..., 3,
    and the worst of every 0.01 in 0.5 <= T <= 3), the comparison docs/walls.md reports."""
    uniform = rows(out, "dam_uniform.csv")
    if not uniform:
        return
    u = [(r["T"], r["Z_over_a"]) for r in uniform]
    for run in RUNS[1:]:
        data = rows(out, f"dam_{run}.csv")
        if not data:
            continue
        m = [(r["T"], r["Z_over_a"]) for r in data]

        def diff(t):
            zm, zu = interpolate(m, t), interpolate(u, t)
            return None if zm is None or zu is None else 100 * (zm / zu - 1)

        coarse = [diff(0.5 * k) for k in range(1, 7)]
        fine = [d for d in (diff(0.5 + 0.01 * k) for k in range(251)) if d is not None]
        shown = ", ".join("—" if d is None else f"{d:+.1f}" for d in coarse)
        worst = max((abs(d) for d in fine), default=float("nan"))
        print(f"dam {run}: front against uniform at T = 0.5 ... 3: {shown} %; "
              f"worst every 0.01 T: {worst:.1f} %")


def dam_frames(out, img):
    """Six frames of the uniform dam break: fluid coloured by pressure, walls grey, the flagged
    free surface black, cropped to the tank and the run-up above it."""
    pvd = os.path.join(out, "dam_uniform.pvd")
    try:
        import re

        import vtk
        from vtk.util.numpy_support import vtk_to_numpy
    except ImportError:
        print("dam_frames.png skipped: no vtk module")
        return
    if not os.path.exists(pvd):
        return
    with open(pvd) as f:
        frames = re.findall(r'timestep="([^"]*)"[^>]*file="([^"]*)"', f.read())
    unit = (1.0 / (2 * 9.81)) ** 0.5  # t = T sqrt(a / 2g), a = 1 m
    # The column, the impact, then four frames evenly from the run-up to the run's last frame
    # (T = 8 when it got there).
    t_end = min(8.0, max(float(fr[0]) / unit for fr in frames))
    wanted = [1.0, 3.0] + [3.5 + k * (t_end - 3.5) / 3 for k in range(4)]
    fig, axes = plt.subplots(2, 3, figsize=(12, 8.5), sharex=True, sharey=True)
    for ax, target in zip(axes.flat, wanted):
        t, name = min(frames, key=lambda fr: abs(float(fr[0]) / unit - target))
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(os.path.join(out, name))
        reader.Update()
        data = reader.GetOutput()
        xy = vtk_to_numpy(data.GetPoints().GetData())
        fields = data.GetPointData()
        kind = vtk_to_numpy(fields.GetArray("kind"))
        surface = vtk_to_numpy(fields.GetArray("free_surface"))
        pressure = vtk_to_numpy(fields.GetArray("pressure"))
        fluid = kind == 0
        ax.scatter(xy[~fluid, 0], xy[~fluid, 1], s=0.3, c="0.6")
        sc = ax.scatter(xy[fluid, 0], xy[fluid, 1], s=0.6, c=pressure[fluid], cmap="viridis",
                        vmin=0, vmax=2 * 1000 * 9.81)
        top = fluid & (surface > 0.5)
        ax.scatter(xy[top, 0], xy[top, 1], s=0.3, c="k")
        ax.set_title(f"T = {float(t) / unit:.2f}")
        ax.set_aspect("equal")
        ax.set_xlim(-0.3, 4.4)
        ax.set_ylim(-0.3, 6.0)
    for ax in axes[1]:
        ax.set_xlabel("x / a")
    for ax in axes[:, 0]:
        ax.set_ylabel("y / a")
    fig.colorbar(sc, ax=axes, shrink=0.6, label="pressure (Pa); black: free surface")
    fig.suptitle("Dam break, uniform a/40: the column, the impact and the run-up jet")
    fig.savefig(os.path.join(img, "dam_frames.png"), dpi=80)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "output/wall_cases"
    img = sys.argv[2] if len(sys.argv) > 2 else "docs/img"
    os.makedirs(img, exist_ok=True)
    poiseuille(out, img)
    wave(out, img)
    dam(out, img)
    dam_fronts_against_uniform(out)
    dam_frames(out, img)
    print(f"plots written to {img}")


if __name__ == "__main__":
    main()
