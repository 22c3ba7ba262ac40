#!/usr/bin/env bash
# The work-precision diagram of the Taylor-Green vortex (docs/performance.md, "Accuracy per
# second"): pressure error at T against the computer time of the run, for mrisph's MR modes on
# the band layout and the uniform fine lattice at several resolutions, and for PySPH's ISPH
# scheme at several resolutions on the same axes.
#
#   bash scripts/work-precision.sh [OUT_DIR]        # default output/work_precision
#
# Environment: T (default 0.5 s), SCALES (default 0.5,0.71,1), THREADS (default 2),
# PYSPH_VENV: a Python venv with PySPH 1.0b2 installed (python3 -m venv DIR &&
#   DIR/bin/pip install numpy cython mako cyarray compyle && DIR/bin/pip install pysph mpi4py mpich);
#   without it the PySPH runs are skipped. PYSPH_NX (default 80,112,158).
# Writes OUT_DIR/mrisph.json, OUT_DIR/pysph.json and docs/img/work_precision.png. About 15 minutes
# on 2 cores with the defaults (PySPH compiles its kernels once per resolution first, untimed).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-output/work_precision}"
T="${T:-0.5}"
SCALES="${SCALES:-0.5,0.71,1}"
THREADS="${THREADS:-2}"
mkdir -p "$OUT"
cargo build --release --locked -p mrisph-bench
./target/release/mrisph-bench work-precision --scales "$SCALES" --t-end "$T" --threads "$THREADS" \
  --json "$OUT/mrisph.json"

if [ -n "${PYSPH_VENV:-}" ] && [ -x "$PYSPH_VENV/bin/python" ]; then
  PY="$PYSPH_VENV/bin/python"
  RUNNER="$OUT/run_pysph.py"
  # A thin wrapper around PySPH's command line that times the solver's solve() only.
  cat > "$RUNNER" <<'PY'
from mpi4py import MPI  # noqa: F401  (initialised before PySPH turns auto-init off)
import json, os, sys, time
from pysph.solver import solver as solver_module
original = solver_module.Solver.solve
def timed(self, *a, **k):
    w0, c0 = time.perf_counter(), time.process_time()
    result = original(self, *a, **k)
    json.dump(dict(wall=time.perf_counter() - w0, cpu=time.process_time() - c0, count=self.count),
              open(os.path.join(self.output_directory, 'solve_time.json'), 'w'))
    return result
solver_module.Solver.solve = timed
from pysph.tools.cli import main
sys.exit(main())
PY
  export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS="$THREADS"
  openmp=""
  [ "$THREADS" -gt 1 ] && openmp="--openmp"
  IFS=',' read -ra NXS <<< "${PYSPH_NX:-80,112,158}"
  for nx in "${NXS[@]}"; do
    dir="$OUT/pysph_nx$nx"
    # Untimed: compiles the kernels for this resolution.
    "$PY" "$RUNNER" run taylor_green --scheme isph --shift-freq 1 --nx "$nx" --tf 0.01 --re 1e6 \
      --pfreq 1000000 $openmp -d "$dir.compile" > "$dir.compile.log" 2>&1
    # Timed: to T, one dump every 100000 steps (only the last one, at T, is written).
    "$PY" "$RUNNER" run taylor_green --scheme isph --shift-freq 1 --nx "$nx" --tf "$T" --re 1e6 \
      --pfreq 100000 $openmp -d "$dir" > "$dir.log" 2>&1
    echo "work-precision: PySPH nx $nx done"
  done
  "$PY" - "$OUT" "$T" "${NXS[@]}" <<'PY'
import glob, json, os, sys
import numpy as np
from pysph.solver.utils import load
out, t_end, nxs = sys.argv[1], float(sys.argv[2]), sys.argv[3:]
rows = []
for nx in nxs:
    d = os.path.join(out, f"pysph_nx{nx}")
    files = sorted(glob.glob(os.path.join(d, "taylor_green_*.*")),
                   key=lambda f: int(f.rsplit("_", 1)[1].split(".")[0]))
    data = load(files[-1])
    fluid = data["arrays"]["fluid"]
    t = data["solver_data"]["t"]
    timing = json.load(open(os.path.join(d, "solve_time.json")))
    # The exact Taylor-Green fields (L = 1, U = 1, rho0 = 1, b = -8 pi^2 / Re), evaluated at the
    # particles; the pressure with its mean removed, as mrisph's figures.
    b = -8.0 * np.pi**2 / 1e6
    x, y = fluid.x % 1.0, fluid.y % 1.0
    p_exact = -0.25 * (np.cos(4 * np.pi * x) + np.cos(4 * np.pi * y)) * np.exp(2 * b * t)
    u_exact = -np.cos(2 * np.pi * x) * np.sin(2 * np.pi * y) * np.exp(b * t)
    v_exact = np.sin(2 * np.pi * x) * np.cos(2 * np.pi * y) * np.exp(b * t)
    p = fluid.p - fluid.p.mean()
    pe = p_exact - p_exact.mean()
    pressure_error = float(np.sqrt(np.sum((p - pe) ** 2) / np.sum(pe ** 2)))
    du2 = (fluid.u - u_exact) ** 2 + (fluid.v - v_exact) ** 2
    velocity_error = float(np.sqrt(np.sum(du2) / np.sum(u_exact ** 2 + v_exact ** 2)))
    energy_ratio = float(np.sum(fluid.u ** 2 + fluid.v ** 2) / np.sum(u_exact ** 2 + v_exact ** 2))
    rows.append(dict(configuration=f"PySPH isph nx{nx}", particles=int(fluid.get_number_of_particles()),
                     steps=timing["count"], seconds=timing["wall"], cpu_seconds=timing["cpu"], t=float(t),
                     pressure_error=pressure_error, velocity_error=velocity_error, energy_ratio=energy_ratio))
    print(f"PySPH nx{nx}: {rows[-1]['particles']} particles, {timing['count']} steps to t = {t:.4f}, "
          f"{timing['wall']:.1f} s, p rel L2 {pressure_error:.4e}, u rel L2 {velocity_error:.4e}")
json.dump(dict(command="pysph isph", t_end=t_end, runs=rows), open(os.path.join(out, "pysph.json"), "w"), indent=2)
PY
else
  echo "work-precision: PYSPH_VENV not set (or no python in it): PySPH runs skipped"
fi
python3 scripts/plot_work_precision.py "$OUT" docs/img/work_precision.png
