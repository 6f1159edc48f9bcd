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
# Closed-loop runs: their own section and figures, never judged as solves.
for p in chamber-sine chamber-random chamber-jump hand-2; do
  for f in closed_loop_tracking_$p closed_loop_commands_$p closed_loop_timing_$p; do
    test -s "$dir/report/$f.png"
    grep -q "$f.png" "$dir/report/index.html"
  done
  grep -q "^## Closed loop $p" "$dir/report/report.md"
done
! grep -q "no converged solve" "$dir/report/report.md"
# The deployable controller (docs/reference-channel.md): hand-40 following a
# commander's joint torques over the reference channel, MPC then PIDF.
"$pneuma" experiment commanded --duration 2 --out "$dir" >"$dir/table3.txt"
cat "$dir/table3.txt"
grep -q "PIDF/MPC mean pressure RMSE ratio" "$dir/table3.txt"
/usr/bin/python3 - "$dir" <<'PY'
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1] + "/commanded.jsonl")]
assert [l["solver"] for l in lines] == ["mpc/boxddp", "pidf"], [l["solver"] for l in lines]
for line in lines:
    ref = line["reference"]
    assert ref["accepted"] > 10 and ref["refused"] == 0, ref
    assert len(line["rmse_kPa"]) == 40 and len(ref["torque_rmse_Nm"]) == 20, line
    assert ref["target_changes"] >= ref["changes_reacted"], ref
    assert all(0 <= x < 0.5 for x in ref["torque_rmse_Nm"]), ref["torque_rmse_Nm"]
for label in ("mpc", "pidf"):
    cmd = json.load(open(sys.argv[1] + "/commanded-commander-" + label + ".json"))
    assert cmd["acked"] > 10 and cmd["faults"]["4"] == 0, cmd
PY
# Online adaptation (docs/adaptation.md): six short runs, three targets without and with --adapt, the jump
# bound (the rig's own valve in the planner), and its figures.
"$pneuma" experiment adapt --duration 3 --out "$dir" >"$dir/table4.txt" 2>"$dir/adapt.err"
grep -q "goals:" "$dir/table4.txt"
grep -q "rig's own valve and seal in the planner" "$dir/table4.txt"
/usr/bin/python3 - "$dir" <<'PY'
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1] + "/adapt.jsonl")]
bound = [l for l in lines if l.get("reference_model")]
assert len(bound) == 1 and bound[0]["target"] == "jump-rig-valve" and not bound[0]["adapt"], bound
assert bound[0]["problem"] == "chamber-jump-rig-valve", bound[0]["problem"]
lines = [l for l in lines if not l.get("reference_model")]
assert sorted((l["target"], l["adapt"]) for l in lines) == sorted(
    (t, a) for t in ("sine", "random", "jump") for a in (False, True)), [(l["target"], l["adapt"]) for l in lines]
assert all(l["states_answered"] >= 500 for l in lines), [l["states_answered"] for l in lines]
PY
/usr/bin/python3 "$(dirname "$0")/../../reports/adapt_figures.py" "$dir" >/dev/null
for f in adapt-rmse adapt-constants adapt-heldout; do test -s "$dir/$f.png"; done
echo "experiments: 12 closed-loop figures in the report; commanded: MPC and PIDF followed the streamed joint torques; adapt: six runs, the jump bound and three figures"
