#!/usr/bin/env bash
# The test command (README, .ci/run): installs what is missing, builds, runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --tests
scripts/build.sh
export SPA_REQUIRE_PYTHON=1   # numpy-backed tests fail instead of skipping when numpy is missing
export SPA_REQUIRE_WEB=1      # so do the node / chromium tests (web/, setup.sh --web)
export OMP_WAIT_POLICY=passive
ctest --test-dir "${SPA_BUILD_DIR:-build}" --output-on-failure -j 2 "$@"
