#!/usr/bin/env bash
# Runs every test of mrisph: the Rust unit and integration tests of the workspace (release
# profile: the physical cases are too slow unoptimised), a check that the core builds without
# the PNG feature, then the C, C++ and Fortran drivers, the VTK read-back, the image checks and
# the install test through ctest. Installs what a fresh machine lacks first (CMake, a C++
# compiler, gfortran, pkg-config, Python's vtk module), or says exactly what to install and
# stops before building anything (scripts/prerequisites.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/prerequisites.sh
require tests
cargo test --release --locked --workspace
cargo check --locked --lib --no-default-features
cmake -S c_examples -B target/ctest -DCMAKE_BUILD_TYPE=Release -DMRISPH_REQUIRE_ALL=ON
cmake --build target/ctest -j 2
ctest --test-dir target/ctest --output-on-failure
