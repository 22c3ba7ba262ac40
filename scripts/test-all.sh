#!/usr/bin/env bash
# Runs every test of mrisph: the Rust unit and integration tests (release profile: the physical
# cases are too slow unoptimised) and the C/C++ drivers through ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release --locked
cmake -S c_examples -B target/ctest -DCMAKE_BUILD_TYPE=Release
cmake --build target/ctest -j 2
ctest --test-dir target/ctest --output-on-failure
