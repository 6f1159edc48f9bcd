#!/usr/bin/env bash
# A small real comparison through the CLI, then the report checks on it; then a
# closed-loop sweep's report.
set -euo pipefail
pneuma=$1 src=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$pneuma" compare --problems chamber-sine,joint-1dof --solvers boxddp,ilqg,ipopt-ms --repeat 2 --quiet \
  --out "$dir/results.jsonl" --report "$dir/report" >"$dir/table.txt"
grep -q "winner" "$dir/table.txt"
test -f "$dir/results.winner.json"  # <out stem>.winner.json
/usr/bin/python3 "$src/tests/reports/test_report.py" "$dir/results.jsonl"
# A small closed-loop weight sweep through the CLI with --pareto: the Pareto
# plot takes the named axes; an unknown metric is refused naming it.
cat >"$dir/sweep.yaml" <<'YAML'
name: t-report-sweep
problems: [chamber-sine]
solvers: [boxddp]
repeat: 1
modes: [closed_loop]
sweep:
  cost.alpha_u: [1.0e-5, 1.0e-3]
  cost.alpha_w: [0.0, 1.0e-3]
closed_loop: {duration_s: 0.5, settle_s: 0.1, latency: "0", plant: rig}
YAML
"$pneuma" sweep "$dir/sweep.yaml" --out "$dir/sweep.jsonl" --quiet --report "$dir/sweep_report" \
  --pareto compute_ms_p99,rmse_kPa >/dev/null
/usr/bin/python3 - "$dir/sweep_report" <<'PY'
import os, sys
d = sys.argv[1]
png = os.path.join(d, "pareto_chamber-sine_closed_loop_simulated_rig.png")
data = open(png, "rb").read()
assert b"compute p99 (ms)" in data and b"tracking RMSE (kPa)" in data, "--pareto axes not in the Pareto plot"
heat = open(os.path.join(d, "sweep_chamber-sine_boxddp_closed_loop_simulated_rig.png"), "rb").read()
assert b"cost.alpha_u" in heat and b"cost.alpha_w" in heat, "heat maps not labelled with the swept keys"
md = open(os.path.join(d, "report.md"), encoding="utf-8").read()
assert "## Closed loop chamber-sine" in md and "no converged solve" not in md, "closed-loop lines judged as solves"
PY
/usr/bin/python3 "$src/tests/reports/test_report.py" "$dir/sweep.jsonl"
if "$pneuma" report "$dir/sweep.jsonl" --out "$dir/bad" --pareto bogus,rmse_kPa 2>"$dir/err.txt"; then
  echo "--pareto bogus was accepted" >&2
  exit 1
fi
grep -q "'bogus' is not a metric" "$dir/err.txt"
echo "reports: compare and closed-loop sweep reports checked"
