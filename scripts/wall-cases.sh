#!/usr/bin/env bash
# The wall-bounded cases (docs/method.md, "Walls and free surfaces"; results in docs/walls.md):
# channel flow, still tank, standing wave and dam break, each on the uniform layout (hybrid
# mode) and on its multi-resolution layout in the fixed, variable and hybrid modes. Builds the
# library and c_examples/wall_cases.c (Rust and a C compiler are all it needs) and writes into
# the directory given (default output/wall_cases): summary.json, per run <case>_<run>.csv (the
# measured curve against its reference), the PNG maps and the VTK series. Extra options go to
# the driver (see c_examples/wall_cases.c), e.g. --case dam --runs uniform,mr_hybrid.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/prerequisites.sh
require main
out="${1:-output/wall_cases}"
shift || true
build_c_driver wall_cases
./target/main/wall_cases --threads 2 --out "$out" "$@"
