#!/usr/bin/env bash
# The main job: builds mrisph and its Taylor-Green driver (Rust and a C compiler are all it
# needs), then runs the Taylor-Green vortex at Re = 1e6 (docs/method.md, "Benchmark 2") in
# hybrid mode at the default resolution (25,000 particles) to t = 2 s on every core. Writes into
# the directory given (default output/taylor_green): the VTK series hybrid.pvd +
# hybrid_NNNNNN.vtp (every 0.1 s), pressure_t<time>.png and pressure_error_t<time>.png at
# t = 1 and 2 s, pressure_hybrid_t<time>.csv and summary.json; prints the figures of merit and
# the per-phase timing table. Extra options go to the driver (see c_examples/taylor_green.c),
# e.g. --mode all, --scale 0.4, --t-end 0.5.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/prerequisites.sh
require main
out="${1:-output/taylor_green}"
shift || true
build_c_driver taylor_green
./target/main/taylor_green --mode hybrid --scale 1 --t-end 2 --threads 0 --out "$out" "$@"
