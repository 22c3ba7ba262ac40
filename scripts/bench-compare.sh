#!/usr/bin/env bash
# Side-by-side speed of two builds of mrisph-bench (docs/performance.md, "Before and after"):
#
#   bash scripts/bench-compare.sh BEFORE_BENCH AFTER_BENCH [OUT_DIR]
#
# BEFORE_BENCH and AFTER_BENCH are mrisph-bench executables (e.g. one built from an earlier
# commit: `git worktree add /tmp/before <commit> && cargo build --release -p mrisph-bench`
# there). Every measurement runs both, one after the other in the same minute, in this order:
#   1. taylor-green, all modes, 2 threads (10 steps x 5 repeats), twice each (A B A B);
#   2. threads 1 and 2, all modes (5 steps x 3 repeats): the per-phase speed-up;
#   3. periodic-3d cost --n 28 (the extruded vortex, 28,224 particles, hybrid and fixed);
#   4. walls-3d --what cost --n 28 (the square duct, 32,368 particles).
# JSON reports and the printed tables go to OUT_DIR (default output/bench-compare). About 10
# minutes on 2 cores; the machine should be otherwise idle.
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 BEFORE_BENCH AFTER_BENCH [OUT_DIR]" >&2
  exit 2
fi
A="$1"
B="$2"
OUT="${3:-output/bench-compare}"
for b in "$A" "$B"; do
  [ -x "$b" ] || { echo "bench-compare: $b is not an executable" >&2; exit 2; }
done
mkdir -p "$OUT"
run() { # label bench args...
  local label="$1" bench="$2"
  shift 2
  echo "== $label: $bench $*" | tee -a "$OUT/log.txt"
  "$bench" "$@" 2>&1 | tee -a "$OUT/log.txt"
}
for round in 1 2; do
  run "before, round $round" "$A" taylor-green --threads 2 --json "$OUT/tg_before_$round.json"
  run "after, round $round" "$B" taylor-green --threads 2 --json "$OUT/tg_after_$round.json"
done
run before "$A" threads --steps 5 --repeat 3 --json "$OUT/threads_before.json"
run after "$B" threads --steps 5 --repeat 3 --json "$OUT/threads_after.json"
run before "$A" periodic-3d cost --n 28 --json "$OUT/vortex3d_before.json"
run after "$B" periodic-3d cost --n 28 --json "$OUT/vortex3d_after.json"
run before "$A" walls-3d --what cost --n 28 --steps 3 --json "$OUT/duct_before.json"
run after "$B" walls-3d --what cost --n 28 --steps 3 --json "$OUT/duct_after.json"
echo "bench-compare: done; $OUT/log.txt"
