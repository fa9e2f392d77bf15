#!/usr/bin/env bash
# The reduced field program of docs/field_procedure.md: the four cumulative
# options of data/plan/shift_*.json (core; + 80 kg; + second fork; + rail),
# each planned for the shortest run time whose predicted max sd of dz is
# 5 um, then checked on a simulated session of a robot that has every effect
# (x^3 bending, payload scaling, a second fork 6 % softer, a wavy rail):
# `deflect fit` with its diagnosis, the effects it finds, its hold-out rms and
# the error of the compensation against the simulator's truth over the
# conditions the option measured (less its mean: a constant is invisible to
# a tracker), and the run time of the grid program the procedure used before
# (data/clean's grid per load case and T position) for the same conditions on
# the same field times. Usage: bash scripts/plan_shift.sh [BUILD_DIR] [SEED]
set -euo pipefail
build=${1:-build}
seed=${2:-31}
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
deflect="$build/apps/deflect"
[ -x "$deflect" ] || { echo "plan_shift: $deflect not built" >&2; exit 2; }
command -v jq >/dev/null || { echo "plan_shift: needs jq" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Truth grid points within the conditions measured (theta -90..180, the given
# T range, payloads, arms) as deflect compensate input; dz error rms / max, um.
truth_error() {  # COMP TRUTH T_MAX PASSES_JSON ([[payload_kg, arm_id], ...])
  jq -r --argjson tmax "$3" --argjson passes "$4" '
    .grid as $g | ($g.axes | map(.name)) as $names | ($g.axes | map(.values)) as $vals | ($vals | map(length)) as $n |
    ([range(0; $n | length)] | map(. as $j | ($n[$j + 1:] | reduce .[] as $m (1; . * $m)))) as $stride |
    ($names | map(if . == "z_mm" then "z_cmd_mm" else . end) + ["dz_true_mm"] | join(",")),
    (range(0; $g.dz_mm | length) as $k | [range(0; $n | length) as $j | $vals[$j][(($k / $stride[$j]) | floor) % $n[$j]]] as $row |
     ([range(0; $n | length) as $j | select($names[$j] == "payload_kg") | $row[$j]] + [0])[0] as $p |
     ([range(0; $n | length) as $j | select($names[$j] == "arm_id") | $row[$j]] + [0])[0] as $a |
     select(([$p, $a] as $pa | $passes | index([$pa])) != null) |
     select(all(range(0; $n | length); . as $j | $row[$j] as $v |
       ($names[$j] != "theta_deg" or $v >= -90) and ($names[$j] != "T_mm" or $v <= $tmax))) |
     ($row + [$g.dz_mm[$k]]) | map(tostring) | join(","))' "$2" > "$work/grid.csv"
  "$deflect" compensate "$1" --forward --in "$work/grid.csv" --out "$work/dz.csv" 2>/dev/null
  # Less the mean: a constant dz (here the rail's value at T = 0) is the
  # stations' vertical offset to a tracker, which no calibration can see.
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
           { e[n++] = ($(c["dz_mm"]) - $(c["dz_true_mm"])) * 1000; mean += e[n - 1] }
           END { mean /= n; for (i = 0; i < n; i++) { d = e[i] - mean; s += d * d; if (d < 0) d = -d; if (d > m) m = d }
                 printf "%.1f / %.1f", m, sqrt(s / n) }' "$work/dz.csv"
}

# Run time (h) of the grid program for load cases PASSES_JSON at T positions T_JSON.
grid_hours() {
  jq --argjson p "$1" --argjson T "$2" '.program += {"passes": $p, "T_mm": $T}' data/plan/field_scenario.json > "$work/grid.json"
  "$deflect" plan data/plan/shift_core.json --evaluate "$work/grid.json" --sigma "$work/grid.sigma.json" --quiet
  jq -r '.time.duration_s / 3600 * 10 | round / 10' "$work/grid.sigma.json"
}

printf '| option | run time (min) | dwells | predicted sd max / rms (um) | effects the fit finds (simulated session) | hold-out rms (um) | truth error max / rms (um) | grid program, same conditions (h) |\n'
printf '|---|---|---|---|---|---|---|---|\n'
for o in core payload fork rail; do
  req=data/plan/shift_$o.json
  "$deflect" plan "$req" --program "$work/$o.json" --sigma "$work/$o.sigma.json" --quiet
  jq '.effects.bending.enabled = true | .effects.payload.enabled = true | .effects.arm.enabled = true | .effects.rail_T.enabled = true' \
    "$work/$o.json" > "$work/$o.robot.json"
  "$deflect" simulate "$work/$o.robot.json" --seed "$seed" --out "$work/log.csv" --truth "$work/truth.json" 2>/dev/null
  "$deflect" fit "$work/log.csv" --quiet --out "$work/comp.json" --report "$work/report.json"
  T=$(jq -c '.candidates.T_mm // [0]' "$req")
  tmax=$(jq -c 'max' <<<"$T")
  passes=$(jq -c '[.passes // [{}] | .[] | [.payload_kg // 0, .arm_id // 0]]' "$req")
  err=$(truth_error "$work/comp.json" "$work/truth.json" "$tmax" "$passes")
  effects=$(jq -r '[.effects[].name] | join(", ")' "$work/report.json")
  grid_h=$(grid_hours "$(jq -c '.passes // [{}]' "$req")" "$T")
  jq -r --arg o "$o" --arg err "$err" --arg eff "$effects" --arg grid "$grid_h" --slurpfile rep "$work/report.json" \
    '"| \($o) | \(.time.duration_s / 60 * 10 | round / 10) | \(.dwells.total) | \(.sigma_mm.max * 1e4 | round / 10) / \(.sigma_mm.rms * 1e4 | round / 10) | \($eff) | \($rep[0].final.holdout_rms_mm * 1e4 | round / 10) | \($err) | \($grid) |"' \
    "$work/$o.sigma.json"
done
echo
echo "The procedure's former program, the grid for 2 payloads x 2 forks at 7 T positions: $(grid_hours \
  '[{}, {"payload_kg": 80}, {"arm_id": 1}, {"payload_kg": 80, "arm_id": 1}]' '[0, 1167, 2333, 3500, 4667, 5833, 7000]') h"
echo "(grid: data/clean's 4 theta x 5 z x 5 x steps out and back per load case and T position, on the same field"
echo " times; its load changes take no time: the simulator's grid changes the load instantly)"
