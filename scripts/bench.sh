#!/usr/bin/env bash
# The performance benchmark: builds mrisph-bench (the workspace member bench/) in release mode
# and runs, on the Taylor-Green band case (25,000 particles), the three MR modes side by side
# (per-phase medians and spreads, PPE iterations, ratios), 1 against 2 threads, the PPE solvers
# side by side, the memory-bandwidth floor, and the wall-bounded cases: the dam break and the
# still tank per step (`walls`), and the dam break's whole run from rest to T = 3, uniform fine
# against MR (`dam-run`, about 1 minute). Numbers go to stdout and, as JSON, to the directory given (default
# output/bench). With --scaling it also runs the size scaling, 25k to 1.6M particles (about 10
# more minutes and 10 GB of memory); with --lu one step with the sparse-LU PPE solver (about
# 4 minutes).
set -uo pipefail
cd "$(dirname "$0")/.."
# Every benchmark runs even when one fails; the exit status says whether any failed.
failed=0
run() { "$@" || { echo "bench.sh: failed: $*" >&2; failed=1; }; }
out="output/bench"
scaling=0
lu=0
for a in "$@"; do
  case "$a" in
    --scaling) scaling=1 ;;
    --lu) lu=1 ;;
    *) out="$a" ;;
  esac
done
mkdir -p "$out"
cargo build --release --locked -p mrisph-bench || exit 1
bench=./target/release/mrisph-bench
run $bench taylor-green --threads 2 --steps 10 --repeat 5 --json "$out/taylor_green.json"
run $bench threads --threads-list 1,2 --steps 5 --repeat 5 --json "$out/threads.json"
run $bench solvers --modes hybrid,fixed --ppe-list amg,jacobi --threads 2 --steps 5 --repeat 3 \
  --json "$out/solvers.json"
if [ "$lu" = 1 ]; then
  # Sparse LU refactorises every step (about 200 s per step here): one hybrid step.
  run $bench solvers --modes hybrid --ppe-list lu --threads 2 --steps 1 --repeat 1 --warmup 0 \
    --json "$out/solvers_lu.json"
fi
run $bench floor --threads 2 --json "$out/floor.json"
run $bench walls --threads 2 --steps 10 --repeat 3 --json "$out/walls.json"
run $bench dam-run --threads 2 --json "$out/dam_run.json"
if [ "$scaling" = 1 ]; then
  run $bench scaling --modes hybrid,fixed --threads 2 --steps 2 --repeat 3 --warmup 1 \
    --json "$out/scaling.json"
fi
exit $failed
