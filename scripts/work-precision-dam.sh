#!/usr/bin/env bash
# The dam break's work-precision diagram (docs/performance.md, "Accuracy per second"): the
# surge front's error against the wall time of the whole run from rest to T = 3, for the
# uniform fine layout and the MR layout (fine walls and graded walls) in each MR mode at
# several resolutions, the error measured against a uniform run of a finer resolution.
#
#   bash scripts/work-precision-dam.sh [OUT_DIR]      # default output/work_precision_dam
#
# Environment: NS (coarse spacings per column width, even; default 10,14,20,28), REF_N (the
# reference's coarse spacings per width, its uniform spacing being a/(2 REF_N); default 56),
# MODES (default fixed,variable,hybrid), THREADS (default 2).
# Writes OUT_DIR/dam_n*.json, OUT_DIR/dam_reference.json, docs/data/work_precision_dam.json and
# docs/img/work_precision_dam.png. About 15 minutes on 2 cores with the defaults.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-output/work_precision_dam}"
NS="${NS:-10,14,20,28}"
REF_N="${REF_N:-56}"
MODES="${MODES:-fixed,variable,hybrid}"
THREADS="${THREADS:-2}"
mkdir -p "$OUT"
cargo build --release --locked -p mrisph-bench
IFS=',' read -ra NLIST <<< "$NS"
for n in "${NLIST[@]}"; do
  ./target/release/mrisph-bench dam-run --n "$n" --threads "$THREADS" --modes "$MODES" \
    --graded-walls --json "$OUT/dam_n$n.json" > "$OUT/dam_n$n.log"
  echo "work-precision-dam: n = $n done"
done
./target/release/mrisph-bench dam-run --n "$REF_N" --threads "$THREADS" --uniform-only \
  --json "$OUT/dam_reference.json" > "$OUT/dam_reference.log"
echo "work-precision-dam: reference n = $REF_N done"
python3 scripts/plot_work_precision_dam.py "$OUT" docs/data/work_precision_dam.json \
  docs/img/work_precision_dam.png
