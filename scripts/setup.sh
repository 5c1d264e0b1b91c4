#!/usr/bin/env bash
# Installs exactly the Debian packages spa needs that are missing. Idempotent; quiet when
# nothing is to do. Usage: scripts/setup.sh [--tests] [--web]   (--web adds node and npm and
# builds the web viewer, web/dist; --tests adds what the tests use, chromium included, and
# implies --web)
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libtorch-dev libopenblas0-openmp          # LibTorch; OpenBLAS-OpenMP is 50x faster than reference BLAS
  libgloo-dev                               # headers of c10d's ProcessGroupGloo (spa train --dist)
  libeigen3-dev libnanoflann-dev            # linear algebra, KD-trees
  zlib1g-dev libdeflate-dev libstb-dev      # npz (writing: zlib; reading: libdeflate), PNG/JPEG
  libcli11-dev nlohmann-json3-dev libspdlog-dev libfmt-dev
  libopen3d-dev                             # screened Poisson reference mesher
  libfftw3-dev                              # FFTs of the spectral Poisson mesher (mesh area)
  libembree-dev                             # ray casting for renders and inside tests
  liblemon-dev                              # exact assignment (EMD reference)
  libtinygltf-dev                           # glTF export and its round-trip check
  libcpp-httplib-dev                        # spa view's HTTP server
  libgtest-dev libgmock-dev libbenchmark-dev
  pybind11-dev python3-dev                  # the Python module spa (python/, SPA_PYTHON)
)
tests=0 web=0
for a in "$@"; do
  case "$a" in
    --tests) tests=1 web=1 ;;
    --web) web=1 ;;
    *) echo "setup: unknown option '$a' (valid: --tests, --web)" >&2; exit 2 ;;
  esac
done
if ((tests)); then
  packages+=(python3-numpy python3-scipy)   # real producers of .npy/.npz/.pkl for the tests
  packages+=(python3-pytest)                # the Python module's tests (tests/python)
  packages+=(chromium)                      # the viewer's browser tests (playwright-core drives it)
  packages+=(clang libclang-rt-14-dev)      # the fuzz targets' build and run (ctest Fuzz.BuildAndRun: libFuzzer, ASan, UBSan)
fi
if ((web)); then                            # web/: the viewer (three.js), glTF-Validator, Playwright
  # Debian's node + npm, unless a node with npm is already there (a nodesource nodejs ships npm).
  command -v node >/dev/null && command -v npm >/dev/null || packages+=(nodejs npm)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# web/: npm ci from the lockfile (when it changed), then the viewer's dist/ (three.js copied in).
if ((web)); then
  cd "$(dirname "$0")/../web"
  if [[ ! -f node_modules/.package-lock.json || package-lock.json -nt node_modules/.package-lock.json ]]; then
    echo "setup: npm ci in web/"
    npm ci --ignore-scripts --no-audit --no-fund --loglevel=error >/dev/null  # no package's install scripts run
  fi
  if [[ ! -f dist/index.html || -n "$(find src build.mjs -newer dist/index.html -print -quit)" ]]; then
    node build.mjs >/dev/null
  fi
fi
