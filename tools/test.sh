#!/usr/bin/env bash
# Configures, builds (-j2) and runs the unit tier with ctest (README command 2). Arguments
# replace the tier: they go to ctest as they are, e.g. `-L realdata`, or `-L .` for all.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${VIF_BUILD_DIR:-$root/build}"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j2
cd "$build"
if [ $# -eq 0 ]; then
  set -- -L unit
fi
ctest --output-on-failure -j2 "$@"
