#!/usr/bin/env bash
# The 3-D wall cases at full size (docs/walls_3d.md): still tank, square duct, cost against the
# 2-D channel, and the measurements behind the 3-D constants; JSON and CSV into docs/data/,
# pictures into docs/img/ (scripts/plot_walls_3d.py). About 25 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p mrisph-bench
bench=target/release/mrisph-bench
data=docs/data
$bench walls-3d --what constants --n 8 --json $data/walls_3d_constants.json >/dev/null
$bench walls-3d --what tank --n 12 --t-end 2 --json $data/walls_3d_tank.json --csv $data/walls_3d_tank.csv >/dev/null
$bench walls-3d --what duct --n 16 --period 0.375 --t-end 0.3 --layouts uniform \
    --json $data/walls_3d_duct_uniform.json --csv $data/walls_3d_duct.csv >/dev/null
$bench walls-3d --what duct --n 16 --period 0.75 --t-end 0.1 --layouts mr \
    --json $data/walls_3d_duct_mr.json --csv $data/walls_3d_duct.csv >/dev/null
$bench walls-3d --what cost --n 28 --steps 3 --json $data/walls_3d_cost_30k.json >/dev/null
$bench walls-3d --what cost --n 60 --steps 2 --json $data/walls_3d_cost_250k.json >/dev/null
python3 scripts/plot_walls_3d.py
