#!/usr/bin/env bash
# Compares, at equal run time, three calibration programs on the bundled
# robot (data/clean/scenario.json): the program `deflect plan` chooses, the
# paper's 12-point layout (3 z x 4 theta at x = x_m, each column from x = 0,
# repeated to fill the time) and the bundled program itself. For each: the
# predicted sd of dz over the envelope (max, rms), and the error of the fitted
# compensation against the simulator's truth grid (simulate, fit --no-diagnose,
# evaluate), over SEEDS simulated sessions. Prints the table of
# docs/field_procedure.md. Usage: bash scripts/plan_compare.sh [BUILD_DIR] [SEEDS]
set -euo pipefail
build=${1:-build}
seeds=${2:-8}
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
deflect="$build/apps/deflect"
[ -x "$deflect" ] || { echo "plan_compare: $deflect not built" >&2; exit 2; }
command -v jq >/dev/null || { echo "plan_compare: needs jq" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
base=data/clean/scenario.json

# The envelope the figures are judged over: the truth grid's z and x levels
# (9 each over the strokes) and its directions within the stations' working
# range, -90 .. 180 deg every 15 deg. The simulator's tracker noise; it has no
# dwell-to-dwell floor, so dwell_um = 0.
cat > "$work/request.json" <<EOF
{
  "format": "deflect-plan-request/1",
  "scenario": "$root/$base",
  "envelope": {"theta_range_deg": [-90, 180, 15], "z_levels": 9, "x_levels": 9},
  "noise": {"dwell_um": 0}
}
EOF

# Equal run time: the bundled program's.
"$deflect" plan "$work/request.json" --evaluate "$base" --sigma "$work/bundled.sigma.json" --quiet
T=$(jq '.time.duration_s' "$work/bundled.sigma.json")

# The paper's layout, repeated 4 times, its dwell set so that the run time is T.
paper_program() {  # $1 dwell_s
  jq --argjson d "$1" '.program += {"z_mm": [0, 1200, 2400], "x_steps": 2, "dwell_s": $d, "passes": [{}, {}, {}, {}]}
                       | del(.program.sweeps) | .description = "the paper 12-point layout x 4"' "$base" > "$work/paper.json"
}
paper_program 4
"$deflect" plan "$work/request.json" --evaluate "$work/paper.json" --sigma "$work/paper.sigma.json" --quiet
d=$(jq --argjson T "$T" '4 - (.time.duration_s - $T) / .dwells.total' "$work/paper.sigma.json")
paper_program "$d"
"$deflect" plan "$work/request.json" --evaluate "$work/paper.json" --sigma "$work/paper.sigma.json" --quiet

# The plan, with the same time as budget.
"$deflect" plan "$work/request.json" --budget-s "$T" --program "$work/plan.json" --sigma "$work/plan.sigma.json" --quiet

# The truth grid points within the envelope, as the input of deflect compensate
# (z_cmd_mm with --forward: dz_mm is then dz at that z, the fit's convention).
"$deflect" simulate "$base" --seed 1 --out "$work/grid_log.csv" --truth "$work/grid_truth.json" 2>/dev/null
jq -r '.grid as $g | ($g.axes | map(.values)) as $a | ($a[1] | length) as $nx | ($a[2] | length) as $nt |
  "z_cmd_mm,x_mm,theta_deg,dz_true_mm",
  (range(0; $a[0] | length) as $i | range(0; $nx) as $j | range(0; $nt) as $k | select($a[2][$k] >= -90) |
   "\($a[0][$i]),\($a[1][$j]),\($a[2][$k]),\($g.dz_mm[($i * $nx + $j) * $nt + $k])")' \
  "$work/grid_truth.json" > "$work/grid.csv"

# rms and max of (fitted - true dz) over the grid, um.
truth_error() {  # $1 COMP.json
  "$deflect" compensate "$1" --forward --in "$work/grid.csv" --out "$work/dz.csv" 2>/dev/null
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
           { e = ($(c["dz_mm"]) - $(c["dz_true_mm"])) * 1000; s += e * e; n++; if (e < 0) e = -e; if (e > m) m = e }
           END { printf "%.6f %.6f\n", sqrt(s / n), m }' "$work/dz.csv"
}

printf '| program | run time (min) | dwells | predicted sd max / rms (um) | truth error max / rms (um), mean of %d sessions |\n' "$seeds"
printf '|---|---|---|---|---|\n'
for name in plan paper bundled; do
  case $name in
    plan) prog="$work/plan.json"; label="\`deflect plan\` (I-optimal)" ;;
    paper) prog="$work/paper.json"; label="paper 12-point layout x 4 (dwell $(printf '%.2f' "$d") s)" ;;
    bundled) prog="$base"; label="bundled (\`data/clean\`)" ;;
  esac
  sig="$work/$name.sigma.json"
  errs=""
  for s in $(seq 1 "$seeds"); do
    "$deflect" simulate "$prog" --seed $((2000 + s)) --out "$work/log.csv" --truth "$work/truth.json" 2>/dev/null
    "$deflect" fit "$work/log.csv" --no-diagnose --quiet --out "$work/comp.json" --report "$work/report.json"
    errs+="$(truth_error "$work/comp.json")"$'\n'
  done
  err=$(printf '%s' "$errs" | awk '{ r += $1 * $1; m += $2; n++ } END { printf "%.2f / %.2f", m / n, sqrt(r / n) }')
  jq -r --arg prog_name "$label" --arg err "$err" \
    '"| \($prog_name) | \(.time.duration_s / 60 * 10 | round / 10) | \(.dwells.total) | \(.sigma_mm.max * 1e5 | round / 100) / \(.sigma_mm.rms * 1e5 | round / 100) | \($err) |"' "$sig"
done
echo
echo "(truth error rms: the root mean square over the sessions of each session's rms; max: the mean of each session's max)"
