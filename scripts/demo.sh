#!/usr/bin/env bash
# The main job (README quick start): installs what is missing, builds, runs `spa demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --web   # node + npm for the viewer that report.html embeds
scripts/build.sh spa
exec "${SPA_BUILD_DIR:-build}/spa" demo "$@"
