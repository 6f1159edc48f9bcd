#!/usr/bin/env bash
# From study to deployment through the CLI: a closed-loop sweep writes
# <out stem>.winner.json (rule, winner with its complete configuration,
# exclusions, Pareto set); `pneuma mpc --solver winner:FILE --print-config`
# resolves exactly the winning sweep entry's problem, with and without
# --problem; the refusals; compare's skipped lines and winner file name.
set -euo pipefail
pneuma=$1
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cat >"$dir/sweep.yaml" <<'YAML'
name: t-deploy
problems: [chamber-sine]
solvers: [boxddp]
repeat: 1
modes: [closed_loop]
sweep:
  horizon.N: [20, 40]
  cost.alpha_u: [1.0e-4, 1.0e-3]
closed_loop: {duration_s: 0.5, settle_s: 0.1, latency: "0", plant: rig}
YAML
"$pneuma" sweep "$dir/sweep.yaml" --out "$dir/out/s.jsonl" --quiet >"$dir/sweep.txt"
grep -q "winner (tracking): chamber-sine: boxddp" "$dir/sweep.txt"
test -f "$dir/out/s.winner.json"
"$pneuma" mpc --solver "winner:$dir/out/s.winner.json" --print-config >"$dir/own.json"
"$pneuma" mpc --solver "winner:$dir/out/s.winner.json" --problem chamber-sine --print-config >"$dir/given.json"
/usr/bin/python3 - "$dir/out/s.jsonl" "$dir/out/s.winner.json" "$dir/own.json" "$dir/given.json" <<'PY'
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
w = json.load(open(sys.argv[2]))
assert w["rule"] == "tracking", w["rule"]
win = w["winners"]["chamber-sine"]
for k in ("solver", "settings", "mode", "grid", "problem_config", "metrics", "study_hash", "description"):
    assert k in win, k
assert isinstance(win["settings"]["max_iterations"], int), "typed settings"
assert w["study"]["hash"] == win["study_hash"] == lines[0]["study"]["hash"]
assert len(w["pareto"]["chamber-sine"]) >= 1
entry = [l for l in lines if l["grid"] == win["grid"]]
assert len(entry) == 1, "the winner is one sweep entry"
best = min(l["metrics"]["rmse_kPa"] for l in lines if l["metrics"]["deadline_misses"] == 0)
assert abs(win["metrics"]["rmse_kPa"] - best) <= 1e-3 * best, (win["metrics"], best)
for path in sys.argv[3:]:
    cfg = json.load(open(path))
    assert cfg["problem_config"] == entry[0]["problem_config"], path + ": mpc runs the sweep entry's problem"
    assert cfg["N"] == win["grid"]["horizon.N"] and cfg["cost"]["alpha_u"] == win["grid"]["cost.alpha_u"]
    assert cfg["solver"] == "boxddp" and cfg["source"]["mode"] == "closed_loop"
print("deploy: mpc resolves the winning entry (N=%d, alpha_u=%g)" % (cfg["N"], cfg["cost"]["alpha_u"]))
PY
# Refusals: another problem, a tick other than the winner's dt, a planning-model-only winner.
if "$pneuma" mpc --solver "winner:$dir/out/s.winner.json" --problem chamber-steps --print-config 2>"$dir/err"; then exit 1; fi
grep -q "no winner for problem 'chamber-steps'" "$dir/err"
if "$pneuma" mpc --solver "winner:$dir/out/s.winner.json" --rate 100 --print-config 2>"$dir/err"; then exit 1; fi
grep -q "this run ticks every 0.01 s" "$dir/err"
sed 's/plant: rig/plant: model/; s/t-deploy/t-model/' "$dir/sweep.yaml" >"$dir/model.yaml"
"$pneuma" sweep "$dir/model.yaml" --out "$dir/m.jsonl" --quiet >/dev/null
if "$pneuma" mpc --solver "winner:$dir/m.winner.json" --print-config 2>"$dir/err"; then exit 1; fi
grep -q "planning model only" "$dir/err"
# compare: a skipped line per unsupported pair (once), the winner file named after --out.
printf 'problem: chamber-sine\nconstraints: {p_max_kPa: 480}\n' >"$dir/constrained.yaml"
for run in 1 2; do
  "$pneuma" compare --problems "$dir/constrained.yaml" --solvers boxddp,ipopt-ms --repeat 1 --quiet \
    --out "$dir/c/r.jsonl" >"$dir/compare.txt" 2>/dev/null
done
test "$(grep -c '"status":"skipped"' "$dir/c/r.jsonl")" -eq 1
test -f "$dir/c/r.winner.json"
grep -q "violation" "$dir/compare.txt"
echo "deploy: ok"
