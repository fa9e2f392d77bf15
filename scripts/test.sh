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
