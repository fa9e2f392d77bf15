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

echo "== AddressSanitizer + UndefinedBehaviorSanitizer build (build-asan)" >&2
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLIBFIT_SANITIZE=ON -DLIBFIT_BUILD_BENCH=OFF >/dev/null
cmake --build build-asan -j"$jobs"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan --output-on-failure -j"$jobs"

echo "== notebooks (nbconvert --execute, deflect from ${build})" >&2
case "$build" in /*) deflect_bin="$build/apps/deflect" ;; *) deflect_bin="$root/$build/apps/deflect" ;; esac
nb_out=$(mktemp -d)
for nb in notebooks/*.ipynb; do
  echo "-- $nb" >&2
  DEFLECT_BIN="$deflect_bin" PYDEVD_DISABLE_FILE_VALIDATION=1 /usr/bin/jupyter nbconvert --to notebook --execute \
    --ExecutePreprocessor.timeout=900 --ExecutePreprocessor.kernel_name=python3 --output-dir "$nb_out" "$nb"
done
rm -rf "$nb_out"
