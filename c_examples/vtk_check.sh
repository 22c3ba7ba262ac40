#!/bin/sh
# Runs vtk_output into a fresh folder, then checks the files with VTK's Python readers.
set -eu
program="$1"
out="$2"
rm -rf "$out"
mkdir -p "$out"
"$program" "$out"
"${PYTHON:-python3}" "$(dirname "$0")/vtk_check.py" "$out"
