#!/usr/bin/env bash
# A small real comparison through the CLI, then the report checks on it.
set -euo pipefail
pneuma=$1 src=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$pneuma" compare --problems chamber-sine,joint-1dof --solvers boxddp,ilqg,ipopt-ms --repeat 2 --quiet \
  --out "$dir/results.jsonl" --report "$dir/report" >"$dir/table.txt"
grep -q "winner" "$dir/table.txt"
test -f "$dir/results.winner.json"  # <out stem>.winner.json
/usr/bin/python3 "$src/tests/reports/test_report.py" "$dir/results.jsonl"
