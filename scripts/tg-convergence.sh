#!/usr/bin/env bash
# The Taylor-Green convergence study (docs/taylor_green.md, "Convergence under refinement"):
# resolution scales 0.52, 0.72, 1 and 1.4 (6,760 to 49,000 particles: 25 S must be a whole number
# for the band edges to fall on both lattices; dt = 0.15 d_small / U)
# to t = 1 s in the fixed, variable and hybrid modes, with the defaults, 2 threads. Writes the
# runs' outputs into the directory given (default output/tg_convergence), then the table and
# the log-log plot (docs/img/tg_convergence.png; needs matplotlib) with
# scripts/plot_tg_convergence.py. About 70 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/prerequisites.sh
require main
out="${1:-output/tg_convergence}"
mkdir -p "$out"
cargo build --release --locked --example taylor_green_study
for mode in hybrid fixed variable; do
    for scale in 0.52 0.72 1 1.4; do
        echo "$mode, scale $scale"
        # A refused step is part of the result (the variable mode): keep going.
        ./target/release/examples/taylor_green_study --mode "$mode" --scale "$scale" \
            --t-end 1 --threads 2 > "$out/conv_${mode}_${scale}.txt" || true
    done
done
python3 scripts/plot_tg_convergence.py "$out" docs/img/tg_convergence.png
