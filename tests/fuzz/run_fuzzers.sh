#!/usr/bin/env bash
# The ctest Fuzz.BuildAndRun: configures and builds the libFuzzer targets (fuzz/) with clang++,
# ASan and UBSan into their own folder, then runs each for a few thousand inputs from its seeds
# (fuzz/corpus/<t>, and fuzz/regressions/<t> where present). A fuzz build that no longer
# configures or compiles, or a target that crashes, leaks, runs out of memory or time, fails it.
# Usage: run_fuzzers.sh SOURCE_DIR FUZZ_BUILD_DIR
#   (SPA_FUZZ_RUNS, SPA_FUZZ_SECONDS, SPA_FUZZ_SEED, SPA_FUZZ_TIMEOUT override the defaults below)
set -euo pipefail
src=$1 build=$2
runs=${SPA_FUZZ_RUNS:-3000}      # inputs per target, the seeds included
seconds=${SPA_FUZZ_SECONDS:-10}  # and no new input after this long
seed=${SPA_FUZZ_SEED:-1}         # the same mutations every run: a failure here is reproducible
# Per input: an image may decode to 16 M pixels within its budget (a 4096 x 4096 texture), and
# fuzz_image's PNG re-encode of that takes about 30 s under ASan on a busy 2-core machine.
timeout=${SPA_FUZZ_TIMEOUT:-90}

if ! command -v clang++ >/dev/null; then
  echo "Fuzz.BuildAndRun: clang++ not found; scripts/setup.sh --tests installs clang and libclang-rt-14-dev (libFuzzer)" >&2
  exit 1
fi
mkdir -p "$build"
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
if ! cmake -S "$src/fuzz" -B "$build" -DCMAKE_CXX_COMPILER=clang++ "${launcher[@]}" >"$build/configure.log" 2>&1; then
  cat "$build/configure.log" >&2
  echo "Fuzz.BuildAndRun: the fuzz build does not configure (cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++)" >&2
  exit 1
fi
# One job: ctest runs the other tests beside this one.
if ! cmake --build "$build" -j "${SPA_FUZZ_JOBS:-1}" >"$build/build.log" 2>&1; then
  tail -n 60 "$build/build.log" >&2
  echo "Fuzz.BuildAndRun: the fuzz targets do not build (log: $build/build.log)" >&2
  exit 1
fi

status=0
for t in npy npz pickle ply obj image; do
  # New inputs go into a scratch folder (libFuzzer writes to its first corpus folder), never into fuzz/.
  work=$build/run/$t
  rm -rf "$work" && mkdir -p "$work" "$build/artifacts"
  seeds=("$src/fuzz/corpus/$t")
  [[ -d $src/fuzz/regressions/$t ]] && seeds+=("$src/fuzz/regressions/$t")
  start=$(date +%s%N)
  if "$build/fuzz_$t" "$work" "${seeds[@]}" -runs="$runs" -max_total_time="$seconds" -seed="$seed" -rss_limit_mb=2048 -timeout="$timeout" \
       -artifact_prefix="$build/artifacts/$t-" -print_final_stats=1 >"$build/run/$t.log" 2>&1; then
    done_line=$(grep -E '^Done [0-9]+ runs' "$build/run/$t.log" | tail -n1 || true)
    execs=$(grep -E '^stat::number_of_executed_units' "$build/run/$t.log" | awk '{print $2}' || true)
    ms=$((($(date +%s%N) - start) / 1000000))
    printf 'fuzz_%-7s %6s inputs in %3d.%d s  (%s)\n' "$t" "${execs:-?}" $((ms / 1000)) $((ms % 1000 / 100)) "$done_line"
  else
    status=1
    tail -n 40 "$build/run/$t.log" >&2
    echo "Fuzz.BuildAndRun: fuzz_$t failed (log: $build/run/$t.log; input: $build/artifacts/$t-*)" >&2
  fi
done
exit $status
