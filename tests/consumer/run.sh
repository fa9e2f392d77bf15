#!/usr/bin/env bash
# Installs the build tree into a temporary prefix and builds + runs the consumer
# against it, on the bundled compensation file (tests/consumer/comp.json: a
# `deflect fit data/clean/log.csv` output, so files written by earlier versions
# keep loading) and, when the toolkit is installed too, on a fresh fit.
set -euo pipefail
build=$1; src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
cmake -S "$src/tests/consumer" -B "$work/build" -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/build" >/dev/null
comps=("$src/tests/consumer/comp.json")
if [ -x "$work/prefix/bin/deflect" ]; then
  "$work/prefix/bin/deflect" fit "$src/data/clean/log.csv" --quiet --out "$work/comp.json" --report "$work/report.json" 2>/dev/null
  comps+=("$work/comp.json")
fi
"$work/build/consumer" "${comps[@]}"
