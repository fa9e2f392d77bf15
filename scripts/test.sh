#!/usr/bin/env bash
# Every test: the unit/integration suite, then the sanitizer build, fuzz smoke
# runs and the notebooks. Called by bootstrap.sh test after the main build.
set -euo pipefail
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
jobs=$(nproc)

echo "== unit and integration tests (${build})" >&2
ctest --test-dir "$build" --output-on-failure -j"$jobs"

# The real-time side (model, runtime, interp) built for this CPU, as a
# controller build for its own target would be: with FMA the block kernels
# take their Horner branch instead of Estrin (libfit/model/src/model.cpp), and
# GCC contracts a * b + c, so results round differently; the same tests hold.
if grep -qw fma /proc/cpuinfo 2>/dev/null; then
  echo "== real-time side built with -march=native (build-native)" >&2
  cmake -S . -B build-native -DCMAKE_BUILD_TYPE=Release -DLIBFIT_BUILD_APPS=OFF -DLIBFIT_BUILD_BENCH=OFF \
    -DCMAKE_CXX_FLAGS=-march=native >/dev/null
  cmake --build build-native -j"$jobs"
  ctest --test-dir build-native --output-on-failure -j"$jobs"
else
  echo "== (no FMA on this CPU: the -march=native real-time build is skipped)" >&2
fi

# The whole suite again under ASan+UBSan: the real-time side, the fitter,
# the CLI and the bad-input corpus (about 20 min of build on 2 cores; the
# first full run found a dangling reference in a test). LIBFIT_ASAN_ALL=0
# limits it to the real-time side (model, runtime, interp) for a quick local run.
asan_apps=ON
[ "${LIBFIT_ASAN_ALL:-1}" = 0 ] && asan_apps=OFF
echo "== AddressSanitizer + UndefinedBehaviorSanitizer build (build-asan, toolkit: ${asan_apps})" >&2
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLIBFIT_SANITIZE=ON -DLIBFIT_BUILD_BENCH=OFF \
  -DLIBFIT_BUILD_APPS="$asan_apps" >/dev/null
cmake --build build-asan -j"$jobs"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan --output-on-failure -j"$jobs"

echo "== libFuzzer smoke runs (build-fuzz, clang; ${LIBFIT_FUZZ_SECONDS:-50} s per target; tests/fuzz/README.md)" >&2
CC=clang CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLIBFIT_FUZZ=ON \
  -DLIBFIT_BUILD_TESTS=OFF -DLIBFIT_BUILD_BENCH=OFF >/dev/null
cmake --build build-fuzz -j"$jobs" --target fuzz_log_reader fuzz_comp_file fuzz_path_file
fuzz_work=$(mktemp -d)
for target in log_reader comp_file path_file; do
  # New inputs go to a scratch corpus; the seeds in tests/fuzz/corpus stay as committed.
  # A crash, sanitizer report, leak or per-input timeout makes libFuzzer exit non-zero.
  mkdir -p "$fuzz_work/$target"
  echo "-- fuzz_$target" >&2
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "build-fuzz/tests/fuzz/fuzz_$target" -max_total_time="${LIBFIT_FUZZ_SECONDS:-50}" -timeout=25 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$fuzz_work/crash-$target-" \
    "$fuzz_work/$target" "tests/fuzz/corpus/$target" 2>"$fuzz_work/$target.log" ||
    { tail -n 60 "$fuzz_work/$target.log" >&2; echo "fuzz_$target failed; reproducer: $(ls "$fuzz_work"/crash-$target-* 2>/dev/null)" >&2; exit 1; }
  grep -E '^stat::number_of_executed_units' "$fuzz_work/$target.log" >&2 || true
done
rm -rf "$fuzz_work"

echo "== notebooks (nbconvert --execute, deflect from ${build})" >&2
case "$build" in /*) deflect_bin="$build/apps/deflect" ;; *) deflect_bin="$root/$build/apps/deflect" ;; esac
nb_out=$(mktemp -d)
for nb in notebooks/*.ipynb; do
  echo "-- $nb" >&2
  DEFLECT_BIN="$deflect_bin" PYDEVD_DISABLE_FILE_VALIDATION=1 /usr/bin/jupyter nbconvert --to notebook --execute \
    --ExecutePreprocessor.timeout=900 --ExecutePreprocessor.kernel_name=python3 --output-dir "$nb_out" "$nb"
done
rm -rf "$nb_out"
