#!/usr/bin/env bash
# Configures and builds spa (Release) into ${SPA_BUILD_DIR:-build}. Usage: scripts/build.sh [cmake target...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${SPA_BUILD_DIR:-build}
jobs=${SPA_JOBS:-$(nproc)}
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  # ccache, when installed, lets a second checkout (a git worktree) reuse the first one's objects.
  launcher=()
  # A precompiled header embeds its checkout's path, so with PCH no object would hit across checkouts.
  if command -v ccache >/dev/null; then
    launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache -DSPA_USE_PCH=OFF)
  fi
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" >"$build.configure.log" 2>&1 || { cat "$build.configure.log"; exit 1; }
fi
# Paths under the checkout reach ccache relative to it, so a second checkout hits the first's objects.
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}
if (($#)); then
  cmake --build "$build" -j "$jobs" --target "$@"
else
  cmake --build "$build" -j "$jobs"
fi
