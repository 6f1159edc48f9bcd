#!/usr/bin/env bash
# pneuma sweep: open and closed loop over a grid, resumable, sharded shards
# that merge to the unsharded result (timings aside), the Slurm scripts, and
# clear errors for an empty grid or a bad key.
set -euo pipefail
pneuma=$1
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cat >"$dir/sweep.yaml" <<'YAML'
name: t-sweep
problems: [chamber-sine]
solvers: [boxddp]
repeat: 1
modes: [open_loop, closed_loop]
sweep:
  horizon.N: [25, 50]
  cost.alpha_u: [1.0e-4, 1.0e-3]
closed_loop: {duration_s: 0.5, settle_s: 0.1, latency: "0", plant: rig}
YAML
"$pneuma" sweep "$dir/sweep.yaml" --out "$dir/all.jsonl" --quiet
test "$(wc -l <"$dir/all.jsonl")" -eq 8
# Resumable: a rerun runs nothing and writes no duplicates.
"$pneuma" sweep "$dir/sweep.yaml" --out "$dir/all.jsonl" --quiet | grep -q "8 already in .*, 0 run"
test "$(wc -l <"$dir/all.jsonl")" -eq 8
# Shards: disjoint slices that merge to the same entries and numbers.
for i in 0 1 2; do "$pneuma" sweep "$dir/sweep.yaml" --shard $i/3 --out "$dir/shard_$i.jsonl" --quiet >/dev/null; done
"$pneuma" merge "$dir/merged.jsonl" "$dir"/shard_*.jsonl >/dev/null
/usr/bin/python3 - "$dir/all.jsonl" "$dir/merged.jsonl" <<'PY'
import json, sys
def load(p):
    out = {}
    for line in open(p):
        d = json.loads(line)
        out[d["key"]] = (d["mode"], json.dumps(d["grid"], sort_keys=True), d.get("cost"),
                         (d.get("metrics") or {}).get("rmse_kPa"))
    return out
a, b = load(sys.argv[1]), load(sys.argv[2])
assert a.keys() == b.keys(), "merged shards hold other entries"
for k in a:
    assert a[k][:2] == b[k][:2], k
    for x, y in zip(a[k][2:], b[k][2:]):
        assert (x is None and y is None) or abs(x - y) <= 1e-9 * max(1.0, abs(x)), (k, x, y)
print("sweep: sharded == unsharded on", len(a), "entries")
PY
# A missing shard is reported.
if "$pneuma" merge "$dir/partial.jsonl" "$dir/shard_0.jsonl" "$dir/shard_1.jsonl" 2>"$dir/err.txt"; then exit 1; fi
grep -q "missing" "$dir/err.txt"
# Slurm scripts: an array over the shards and a merge that depends on it.
"$pneuma" sweep "$dir/sweep.yaml" --emit-slurm "$dir/slurm" --shards 3 >/dev/null
grep -q -- "--array=0-2" "$dir/slurm/sweep_array.sbatch"
grep -q -- "--shard \${SLURM_ARRAY_TASK_ID}/3" "$dir/slurm/sweep_array.sbatch"
grep -q -- "--dependency=afterok" "$dir/slurm/submit.sh"
grep -q "merge" "$dir/slurm/merge.sbatch"
# Bad input: an empty grid and an unknown key fail with a message naming them.
printf 'problems: [chamber-sine]\nsolvers: [boxddp]\nsweep: {}\n' >"$dir/empty.yaml"
if "$pneuma" sweep "$dir/empty.yaml" --out "$dir/x.jsonl" 2>"$dir/err.txt"; then exit 1; fi
grep -q "sweep" "$dir/err.txt"
printf 'problems: [chamber-sine]\nsolvers: [boxddp]\nsweep: {horizon.NN: [1]}\n' >"$dir/badkey.yaml"
if "$pneuma" sweep "$dir/badkey.yaml" --out "$dir/x.jsonl" 2>"$dir/err.txt"; then exit 1; fi
grep -q "NN" "$dir/err.txt"
# Values of the wrong kind name the file and the key (not yaml-cpp's bare
# "bad conversion"); a grid too large to be meant, and a settle time outside
# the run, are refused before anything runs.
bad() {  # bad NAME YAML TEXT...: the sweep fails and its message holds every TEXT
  local name=$1 yaml=$2
  shift 2
  printf 'problems: [chamber-sine]\nsolvers: [boxddp]\n%b' "$yaml" >"$dir/$name.yaml"
  if "$pneuma" sweep "$dir/$name.yaml" --out "$dir/x.jsonl" 2>"$dir/err.txt"; then echo "$name: accepted"; exit 1; fi
  for t in "$dir/$name.yaml" "$@"; do
    grep -qF -- "$t" "$dir/err.txt" || { echo "$name: '$t' not in: $(cat "$dir/err.txt")"; exit 1; }
  done
}
bad duration 'modes: [closed_loop]\nsweep: {horizon.N: [10]}\nclosed_loop: {duration_s: abc}\n' "closed_loop.duration_s" "got abc"
bad settle 'modes: [closed_loop]\nsweep: {horizon.N: [10]}\nclosed_loop: {duration_s: 1, settle_s: 2}\n' "closed_loop.settle_s"
bad infinite 'modes: [closed_loop]\nsweep: {horizon.N: [10]}\nclosed_loop: {duration_s: .inf}\n' "closed_loop.duration_s"
bad modes 'modes: [[open_loop]]\nsweep: {horizon.N: [10]}\n' "modes" "got a sequence"
bad closed_loop 'sweep: {horizon.N: [10]}\nclosed_loop: [1]\n' "closed_loop: expected"
values=$(seq -s, 1 101)
bad huge "sweep: {horizon.N: [$values], cost.alpha_u: [$values], solver.max_iterations: [$values]}\n" \
  "the grid has 3.09e+06 entries" "at most 1000000"  # 101^3 points x repeat 3
echo "sweep: all checks passed"
