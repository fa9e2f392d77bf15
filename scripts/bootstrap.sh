#!/usr/bin/env bash
# The README's two set-up commands:
#   bash scripts/bootstrap.sh demo   install what is missing, build, run the main job on bundled data
#   bash scripts/bootstrap.sh test   install what is missing, build, run every test
set -euo pipefail
mode=${1:-demo}
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
jobs=$(nproc)

bash scripts/deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DLIBFIT_WERROR=ON >/dev/null  # warning-clean, kept so
cmake --build build -j"$jobs"

case "$mode" in
  demo)
    bash scripts/demo.sh build
    ;;
  test)
    DEFLECT_REQUIRE_BROWSER=1 bash scripts/test.sh build
    ;;
  *)
    echo "usage: bash scripts/bootstrap.sh demo|test" >&2
    exit 2
    ;;
esac
