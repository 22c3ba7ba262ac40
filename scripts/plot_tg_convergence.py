"""Table and log-log plot of the Taylor-Green convergence study (bash scripts/tg-convergence.sh).

Usage: python3 scripts/plot_tg_convergence.py DIR [PNG]
Reads DIR/conv_<mode>_<scale>.txt (taylor_green_study outputs to t = 1 s), prints per mode and
scale the coarse spacing d, pressure rel L2, velocity rel L2 and 1 - E_k/E_k,exact at the report
nearest t = 1 s with the observed order log(e1 / e2) / log(d1 / d2) between successive scales,
and plots the three errors against d (needs matplotlib for the plot).
"""
import math
import os
import sys

MODES = ["fixed", "variable", "hybrid"]
SCALES = ["0.52", "0.72", "1", "1.4"]


def nearest_t1(path):
    """(t, energy ratio, velocity error, pressure error) of the report nearest t = 1 s, and the
    stop message if the run was refused."""
    best, stopped = None, None
    with open(path) as f:
        for line in f:
            parts = line.split()
            if line.startswith("stopped"):
                stopped = line.strip()
            try:
                t, ek, vel, p = (float(x) for x in parts[:4])
            except (ValueError, IndexError):
                continue
            if best is None or abs(t - 1.0) < abs(best[0] - 1.0):
                best = (t, ek, vel, p)
    return best, stopped


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "output/tg_convergence"
    png = sys.argv[2] if len(sys.argv) > 2 else None
    data = {}
    print(f"{'mode':9} {'scale':>5} {'d':>8} {'t':>7} {'pressure':>10} {'order':>6} "
          f"{'velocity':>10} {'order':>6} {'1-E_k':>10} {'order':>6}")
    for mode in MODES:
        rows = []
        for scale in SCALES:
            path = os.path.join(out, f"conv_{mode}_{scale}.txt")
            if not os.path.exists(path):
                continue
            best, stopped = nearest_t1(path)
            if best is None or abs(best[0] - 1.0) > 0.01:
                print(f"{mode:9} {scale:>5}  no report at t = 1 s: {stopped}")
                continue
            d = 0.01 / float(scale)
            rows.append((d, best[3], best[2], 1.0 - best[1], best[0]))
        data[mode] = rows
        for k, (d, p, v, e, t) in enumerate(rows):
            orders = ["", "", ""]
            if k > 0:
                d0 = rows[k - 1][0]
                for m, (a, b) in enumerate(zip(rows[k - 1][1:4], (p, v, e))):
                    if a > 0 and b > 0:
                        orders[m] = f"{math.log(a / b) / math.log(d0 / d):.2f}"
            print(f"{mode:9} {0.01 / d:>5.2f} {d:>8.5f} {t:>7.4f} {p:>10.3e} {orders[0]:>6} "
                  f"{v:>10.3e} {orders[1]:>6} {e:>10.3e} {orders[2]:>6}")
    if png is None:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    style = {"fixed": "bs--", "variable": "g^:", "hybrid": "ro-"}
    for ax, (k, title) in zip(axes, [(1, "pressure rel L2"), (2, "velocity rel L2"),
                                     (3, "1 - E_k / E_k,exact")]):
        for mode, rows in data.items():
            if rows:
                ax.loglog([r[0] for r in rows], [max(r[k], 1e-12) for r in rows], style[mode],
                          label=mode)
        ax.set_xlabel("coarse spacing d (m)")
        ax.set_title(f"{title} at t = 1 s")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("Taylor-Green vortex, Re = 1e6: errors against resolution (defaults)")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
