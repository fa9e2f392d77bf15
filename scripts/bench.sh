#!/usr/bin/env bash
# Speed table: builds the bench targets in Release and prints ONE
# table of ratios, each figure against a baseline measured in the same run:
#   log parse MB/s            vs getline+strtod over the same bytes (io_bench)
#   fit time vs rows 10k..1M  vs the 10k-row fit (deflect fit end to end on deflect simulate logs)
#   fit time vs sample rate   one program at 10..1000 Hz (800 Hz with 1 ms stamps) vs `deflect check`
#                             of the same log (reading + classifying it): the fit beyond reading is flat
#   runtime ns per call       vs a plain polynomial of the same function (runtime_bench),
#                             portable x86-64 build and again built with -march=native (FMA)
#   interpolator ns per tick  vs Orocos KDL path sample + IK (interp_bench)
#   deflect fit               vs numpy/scipy least_squares of the same model (scripts/bench_scipy_fit.py)
#   doubling                  a header of 2N columns vs N, interp of 2N segments vs N: ~2x when
#                             linear, ~4x when quadratic (deflect end to end, best of 3)
# Not part of scripts/test.sh (slow, noisy). Usage: bash scripts/bench.sh [BUILD_DIR] [all|doubling]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
build=${1:-build-rel}
only=${2:-all}
jobs=$(nproc)
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DLIBFIT_BUILD_BENCH=ON >/dev/null
if [ "$only" = doubling ]; then
  cmake --build "$build" -j"$jobs" --target deflect >&2
else
  cmake --build "$build" -j"$jobs" --target deflect io_bench runtime_bench interp_bench >&2
fi
bench="$build/tests/bench"
deflect="$build/apps/deflect"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Doubling: what was quadratic (a wide header's columns, interp's path error
# over every segment) must take ~2x the time for 2x the size.
best_of_3() {  # command...: the shortest wall time of three runs, s
  local best=""
  for _ in 1 2 3; do
    local t0 t1 t
    t0=$(date +%s.%N)
    "$@" >/dev/null 2>&1 || true
    t1=$(date +%s.%N)
    t=$(echo "$t1 - $t0" | bc -l)
    if [ -z "$best" ] || [ "$(echo "$t < $best" | bc -l)" = 1 ]; then best=$t; fi
  done
  echo "$best"
}
/usr/bin/python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
for n in (25000, 50000, 100000):  # columns; no x motion: the fit stops after reading and grouping
    with open(f'{w}/wide_{n}.csv', 'w') as f:
        f.write('t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm,' + ','.join(f'c{i}' for i in range(n)) + '\n')
        row = ',' + ','.join('0' for _ in range(n)) + '\n'
        for r in range(20):
            f.write(f'{r / 10:.1f},0,0,0,1,2,3' + row)
for n in (2500, 5000, 10000):  # segments: 10 mm moves back and forth
    segs = [{"type": "LP", "to": {"x_mm": 540 - 10 * ((i + 1) % 2), "y_mm": 1110, "phi_deg": 90},
             "speed_mm_s": 1000, "acc_s": 0.005} for i in range(n)]
    json.dump({"robot": {"type": "scara", "link_mm": [700, 700, 450], "joint_max_deg_s": [210, 210, 250]},
               "start": {"x_mm": 540, "y_mm": 1110, "phi_deg": 90}, "segments": segs}, open(f'{w}/path_{n}.json', 'w'))
PY
: > "$work/doubling.txt"
for n in 25000 50000 100000; do
  echo "-- deflect fit, header of $n columns" >&2
  echo "header $n $(best_of_3 "$deflect" fit "$work/wide_$n.csv" --out "$work/w.json" --report "$work/wr.json" --quiet)" >> "$work/doubling.txt"
done
for n in 2500 5000 10000; do
  echo "-- deflect interp, $n segments" >&2
  echo "interp $n $(best_of_3 "$deflect" interp "$work/path_$n.json" --out "$work/t.csv" --report "$work/tr.json")" >> "$work/doubling.txt"
done

# This VM's speed drifts in episodes of seconds: repetitions are randomly
# interleaved, so an episode spreads over every benchmark and the median
# (what the table shows) skips it. The ns-scale runtime calls get 15 short ones.
run_bench() {  # name [dir [out [extra args]]]: Google Benchmark JSON into $work/out.json
  echo "-- $1 ${2:-}" >&2
  "${2:-$bench}/$1" --benchmark_format=json --benchmark_out="$work/${3:-$1}.json" --benchmark_repetitions=3 \
    --benchmark_enable_random_interleaving=true --benchmark_report_aggregates_only=true ${4:-} >/dev/null
}
rt_args="--benchmark_repetitions=15 --benchmark_min_time=0.1"
if [ "$only" != doubling ]; then
run_bench io_bench
run_bench runtime_bench "$bench" runtime_bench "$rt_args"
run_bench interp_bench
# The real-time side built for this CPU, as a controller build for its own
# target would be (FMA; the kernels pick Horner or Estrin on it, model.cpp).
native="$build-native"
cmake -S . -B "$native" -DCMAKE_BUILD_TYPE=Release -DLIBFIT_BUILD_BENCH=ON -DLIBFIT_BUILD_APPS=OFF \
  -DCMAKE_CXX_FLAGS=-march=native >/dev/null
cmake --build "$native" -j"$jobs" --target runtime_bench >&2
run_bench runtime_bench "$native/tests/bench" runtime_bench_native "$rt_args"

# Fit scaling: data/clean's scenario with the sample rate scaled to the row count.
base_rows=$(grep -vc '^#' data/clean/log.csv)
: > "$work/fit_times.txt"
for rows in 10000 100000 1000000; do
  /usr/bin/python3 - "$rows" "$base_rows" "$work/scenario_$rows.json" <<'PY'
import json, sys
rows, base, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
s = json.load(open('data/clean/scenario.json'))
s['program']['sample_rate_hz'] = s['program'].get('sample_rate_hz', 10) * rows / base
json.dump(s, open(out, 'w'))
PY
  echo "-- deflect simulate + fit, ~$rows rows" >&2
  "$deflect" simulate "$work/scenario_$rows.json" --seed 1001 --out "$work/log_$rows.csv" --truth "$work/truth_$rows.json" 2>/dev/null
  n=$(grep -vc '^#' "$work/log_$rows.csv")
  t0=$(date +%s.%N)
  "$deflect" fit "$work/log_$rows.csv" --out "$work/comp_$rows.json" --report "$work/report_$rows.json" --quiet 2>/dev/null
  t1=$(date +%s.%N)
  echo "$rows $((n - 1)) $(echo "$t1 - $t0" | bc -l)" >> "$work/fit_times.txt"
done

# Fit time against sample rate: data/clean's program at each rate, written
# with 4 decimals of t_s, or 3 (stamps rounded to 1 ms, steps of 1 and 2 ms
# at 800 Hz). Baseline in the same run: `deflect check` of the same log with
# the fitted file, which reads and classifies it but fits no model. CPU
# seconds (user + system) of each process.
: > "$work/rate_times.txt"
for spec in 10:4 50:4 100:4 200:4 500:4 800:3 1000:4; do
  rate=${spec%%:*} dec=${spec##*:}
  /usr/bin/python3 - "$rate" "$work/scenario_r$rate.json" <<'PY'
import json, sys
s = json.load(open('data/clean/scenario.json'))
s['program']['sample_rate_hz'] = float(sys.argv[1])
json.dump(s, open(sys.argv[2], 'w'))
PY
  echo "-- deflect simulate + fit + check, $rate Hz ($dec decimals of t_s)" >&2
  log="$work/log_r$rate.csv"
  "$deflect" simulate "$work/scenario_r$rate.json" --seed 1001 --time-decimals "$dec" --out "$log" \
    --truth "$work/truth_r$rate.json" 2>/dev/null
  n=$(grep -vc '^#' "$log"); mb=$(du -m "$log" | cut -f1)
  /usr/bin/time -f "%U %S %M" -o "$work/fit_r$rate.time" "$deflect" fit "$log" --out "$work/comp_r$rate.json" \
    --report "$work/report_r$rate.json" --quiet 2>/dev/null
  /usr/bin/time -f "%U %S %M" -o "$work/check_r$rate.time" "$deflect" check "$work/comp_r$rate.json" "$log" \
    >/dev/null 2>&1 || true
  groups=$(/usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['samples']['groups'])" "$work/report_r$rate.json")
  echo "$rate $dec $((n - 1)) $mb $(cat "$work/fit_r$rate.time") $(cat "$work/check_r$rate.time") $groups" >> "$work/rate_times.txt"
  rm -f "$log"
done

echo "-- scipy least_squares vs deflect fit (100k rows)" >&2
/usr/bin/python3 scripts/bench_scipy_fit.py "$work/log_100000.csv" --deflect "$deflect" > "$work/scipy.txt"
fi

/usr/bin/python3 - "$work" <<'PY'
import json, os, re, sys
w = sys.argv[1]
def bm(name):
    d = json.load(open(f'{w}/{name}.json'))
    out = {}
    for b in d['benchmarks']:
        if b.get('aggregate_name', 'median') == 'median':
            out[b['run_name']] = b
    return out
def ns(b):
    scale = {'ns': 1, 'us': 1e3, 'ms': 1e6, 's': 1e9}[b['time_unit']]
    return b['real_time'] * scale
rows = []
sizes = {}
for kind, n, t in (l.split() for l in open(f'{w}/doubling.txt')):
    sizes.setdefault(kind, []).append((int(n), float(t)))
for kind, unit, cmd in [('header', 'columns', 'fit'), ('interp', 'segments', 'interp')]:
    runs = sizes.get(kind, [])
    for (n0, t0), (n1, t1) in zip(runs, runs[1:]):
        rows.append((f'deflect {cmd} {n1 / 1e3:g}k {unit}', f'{t1:.2f} s', f'{n0 / 1e3:g}k {unit} {t0:.2f} s',
                     f'{t1 / t0:.2f}x time for {n1 / n0:.0f}x size'))
full = os.path.exists(f'{w}/io_bench.json')  # not `bench.sh BUILD doubling`
sc = ''
if full:
    io = bm('io_bench')
    for k, b in io.items():
        if k.startswith('BM_ParseLog') or k.startswith('BM_ReadLogFile'):
            rows.append((f'log parse {k[3:]}', f"{b['MB_s']:.0f} MB/s", 'getline+strtod', f"{b['x_getline']:.2f}x faster"))
    for file, tag in [('runtime_bench', ''), ('runtime_bench_native', ' (-march=native)')]:
        rt = bm(file)
        for op in ['PaperInverse', 'PaperForward', 'GeneralInverse', 'GeneralForward']:
            a, base = rt.get('BM_' + op), rt.get('BM_' + op + 'Baseline')
            if a and base:
                rows.append((f'runtime {op}{tag}', f'{ns(a):.1f} ns/call', f'plain polynomial {ns(base):.1f} ns',
                             f'{ns(a) / ns(base):.2f}x the baseline time'))
    ip = bm('interp_bench')
    kdl = ip.get('BM_KdlSamplePlusIk')
    for op in ['BM_TickDual', 'BM_TickSingle']:
        if op in ip and kdl:
            rows.append((f'interpolator {op[3:]}', f'{ns(ip[op]):.1f} ns/tick', f'KDL sample+IK {ns(kdl):.1f} ns',
                         f'{ns(ip[op]) / ns(kdl):.2f}x the baseline time'))
    for op in ['BM_TickDual', 'BM_TickSingle']:  # the runtime compensator in the loop (interp --comp)
        c = ip.get(op + 'Comp')
        if c and op in ip:
            rows.append((f'interpolator {op[3:]} + compensator', f'{ns(c):.1f} ns/tick',
                         f'{op[7:]} without it {ns(ip[op]):.1f} ns', f'{ns(c) / ns(ip[op]):.2f}x the baseline time'))
    fit = [l.split() for l in open(f'{w}/fit_times.txt')]
    r0, t0 = float(fit[0][1]), float(fit[0][2])
    for _, n, t in fit:
        n, t = float(n), float(t)
        rows.append((f'deflect fit {n / 1e3:.0f}k rows', f'{t:.2f} s', f'fit of {r0 / 1e3:.0f}k rows {t0:.2f} s',
                     f'{t / t0:.1f}x time for {n / r0:.1f}x rows'))
    for l in open(f'{w}/rate_times.txt'):
        rate, dec, n, mb, uf, sf, mf, uc, sc_, mc, groups = l.split()
        tf, tc = float(uf) + float(sf), float(uc) + float(sc_)  # CPU s: robust to a shared machine
        stamp = ' (1 ms stamps)' if dec == '3' else ''
        rows.append((f'deflect fit {rate} Hz{stamp}, {int(n) / 1e3:.0f}k rows ({mb} MB), {groups} groups',
                     f'{tf:.2f} s CPU, {int(mf) / 1024:.0f} MB peak',
                     f'check (read + classify) {tc:.2f} s CPU',
                     f'{tf - tc:+.2f} s beyond reading'))
    sc = open(f'{w}/scipy.txt').read()
    ts = re.search(r'total ([\d.]+) s', sc); td = re.search(r'deflect fit \(end to end[^:]*: ([\d.]+) s', sc)
    if ts and td:
        rows.append(('deflect fit 100k rows (paper model)', f'{float(td.group(1)):.2f} s',
                     f'scipy least_squares {float(ts.group(1)):.2f} s', f'{float(ts.group(1)) / float(td.group(1)):.1f}x faster'))
hdr = ('measurement', 'figure', 'baseline (same run)', 'ratio')
wd = [max(len(str(r[i])) for r in rows + [hdr]) for i in range(4)]
line = lambda r: '| ' + ' | '.join(str(r[i]).ljust(wd[i]) for i in range(4)) + ' |'
print(line(hdr)); print('|' + '|'.join('-' * (x + 2) for x in wd) + '|')
for r in rows: print(line(r))
if sc:
    print()
    print(sc.strip().replace('\n', '\n    ').join(['    ', '']))
PY
