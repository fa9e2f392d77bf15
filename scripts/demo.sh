#!/usr/bin/env bash
# The main job on bundled data.
set -euo pipefail
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
"$build"/apps/deflect validate
