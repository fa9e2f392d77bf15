#!/usr/bin/env bash
# The main job on bundled data: validate the paper's closed form, fit a
# laser-tracker log with the residual diagnosis, gate it, export it, and run
# the paper's continuous-motion experiment with both interpolators.
# Outputs go to out/demo/ (REPORT.json, COMP.json, plots, HTML report).
set -euo pipefail
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
deflect="$build/apps/deflect"
out=out/demo
mkdir -p "$out"
log=data/two_effects/log.csv

echo "== deflect validate (paper Eq. 6/7/17 closed form)"
"$deflect" validate

echo "== deflect fit $log"
"$deflect" fit "$log" --out "$out/comp.json" --report "$out/report.json" \
  --plots "$out/plots" --html "$out/report.html"

echo "== deflect check (gate: rms <= 0.05 mm, max <= 0.5 mm)"
"$deflect" check "$out/comp.json" "$log" --max-rms 0.05 --max-abs 0.5

echo "== deflect export (legacy 12-delta table for controllers with the paper's formula)"
"$deflect" export "$out/comp.json" --format legacy-csv --out "$out/legacy.csv"
cat "$out/legacy.csv"

echo "== deflect interp data/paths/paper_lp_cp.json (paper Table 2)"
for m in single dual; do
  "$deflect" interp data/paths/paper_lp_cp.json --method "$m" --out "$out/traj_$m.csv" --report "$out/interp_$m.json"
done
"$deflect" interp data/paths/paper_lp_cp.json --method dual --out "$out/traj_dual.csv" --plot "$out/interp.png"
echo "outputs in $out/"
