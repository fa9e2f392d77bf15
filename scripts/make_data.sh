#!/usr/bin/env bash
# Regenerates the bundled datasets data/<name>/ from their scenario.json with
# the built deflect (deterministic per seed). Seeds are for data/ only; tests
# use other seeds. Usage: bash scripts/make_data.sh [BUILD_DIR]
set -euo pipefail
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
deflect="$build/apps/deflect"
[ -x "$deflect" ] || { echo "make_data: $deflect not built" >&2; exit 2; }

# name seed
datasets=(
  "clean 1001"
  "xcubed 1002"
  "payload 1003"
  "rail_T 1004"
  "drift_temp 1005"
  "backlash 1006"
  "arm_id 1007"
  "z_error 1008"
  "two_effects 1009"
)
for entry in "${datasets[@]}"; do
  read -r name seed <<<"$entry"
  d="data/$name"
  "$deflect" simulate "$d/scenario.json" --seed "$seed" --out "$d/log.csv" --truth "$d/truth.json"
done
# The split pair: separate tracker and controller logs with a clock offset.
"$deflect" simulate data/split/scenario.json --seed 1010 --split data/split/tracker.csv data/split/controller.csv \
  --truth data/split/truth.json
ls -l data/*/*.csv data/*/*.json | awk '{print $5, $9}' >&2
