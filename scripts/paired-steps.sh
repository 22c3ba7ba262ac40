#!/usr/bin/env bash
# Two builds of libmrisph stepped side by side in one process (docs/performance.md, "Paired
# steps"): the same Taylor-Green band case in each, the two solvers stepping in turn, so that a
# machine whose speed drifts from minute to minute slows both alike.
#
#   bash scripts/paired-steps.sh LIB_BEFORE LIB_AFTER [MODE [THREADS [STEPS [SCALE [WARMUP [DIM]]]]]]
#
# LIB_* are libmrisph.so files of this ABI version (e.g. target/release/libmrisph.so of a
# worktree at an earlier commit: `git worktree add /tmp/before <commit>` and `cargo build
# --release` there). MODE: fixed, variable or hybrid (default hybrid); THREADS: one count, or
# BEFORE,AFTER (default 2; one library twice with 1,2 gives the two-thread speed-up); STEPS
# (default 60); SCALE (default 1: 25,000 particles); WARMUP untimed steps first (default 0); DIM
# 2 (default), 3 (the extruded 3-D vortex of `mrisph-bench periodic-3d`, 28,224 particles at
# SCALE 1) or duct (the square duct of `mrisph-bench walls-3d --what cost`, uniform, 28 spacings
# across at SCALE 1: 32,368 particles, walls, from rest).
# Needs a C compiler (cc) and the header
# include/mrisph.h; the driver is built into target/paired_steps.
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 LIB_BEFORE LIB_AFTER [MODE [THREADS [STEPS [SCALE [WARMUP [DIM]]]]]]" >&2
  exit 2
fi
root="$(cd "$(dirname "$0")/.." && pwd)"
for lib in "$1" "$2"; do
  [ -f "$lib" ] || { echo "paired-steps: $lib is not a file" >&2; exit 2; }
done
command -v cc >/dev/null || { echo "paired-steps: needs a C compiler (cc); install gcc" >&2; exit 2; }
mkdir -p "$root/target"
cc -O2 -std=c11 -Wall -Wextra -I"$root/include" -o "$root/target/paired_steps" \
  "$root/scripts/paired_steps.c" -ldl -lm
# dlopen needs a path with a slash to load a file instead of searching.
abs() { case "$1" in /*) echo "$1" ;; *) echo "$PWD/$1" ;; esac; }
exec "$root/target/paired_steps" "$(abs "$1")" "$(abs "$2")" "${3:-hybrid}" "${4:-2}" "${5:-60}" "${6:-1}" "${7:-0}" "${8:-2}"
