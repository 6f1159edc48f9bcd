#!/usr/bin/env bash
# The real-time experiments run from one command each, and their figures land in the report.
set -euo pipefail
pneuma=$1
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$pneuma" experiment mpc-vs-pidf --duration 2 --out "$dir" >"$dir/table1.txt"
"$pneuma" experiment robustness --duration 2 --out "$dir" >"$dir/table2.txt"
cat "$dir/table1.txt" "$dir/table2.txt"
test "$(wc -l <"$dir/mpc-vs-pidf.jsonl")" -eq 6
test "$(wc -l <"$dir/robustness.jsonl")" -eq 2
grep -q "PIDF/MPC RMSE ratio" "$dir/table1.txt"
grep -q "RMSE growth" "$dir/table2.txt"
"$pneuma" report "$dir/mpc-vs-pidf.jsonl" "$dir/robustness.jsonl" --out "$dir/report" >/dev/null
for f in trajectories_chamber-sine trajectories_chamber-random trajectories_chamber-jump trajectories_hand-2; do
  test -s "$dir/report/$f.png"
  grep -q "$f.png" "$dir/report/index.html"
done
echo "experiments: 4 figures in the report"
