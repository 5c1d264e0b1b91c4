#!/usr/bin/env bash
# Configures and builds spa (Release) into ${SPA_BUILD_DIR:-build}. Usage: scripts/build.sh [cmake target...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${SPA_BUILD_DIR:-build}
jobs=${SPA_JOBS:-$(nproc)}
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >"$build.configure.log" 2>&1 || { cat "$build.configure.log"; exit 1; }
fi
if (($#)); then
  cmake --build "$build" -j "$jobs" --target "$@"
else
  cmake --build "$build" -j "$jobs"
fi
