#!/usr/bin/env bash
# Output files are never silently overwritten (issue 8): every command that
# writes files refuses to replace an existing one (exit 2, naming the file and
# --force, before doing any work, the file untouched) unless --force is
# given; the appending outputs (compare/sweep --out resume, solve --out
# appends) and compare's <out stem>.winner.json and --report (derived from --out) are the documented
# exceptions. Also: model.params_file resolves relative to the problem file,
# whatever the current directory.
set -euo pipefail
pneuma=$(realpath "$1")
dir=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -rf "$dir"
}
trap cleanup EXIT
cd "$dir"
refused=0 forced=0

# refuse FILE CMD...: CMD must exit 2 naming FILE and --force, and leave FILE as it was.
refuse() {
  local file=$1
  shift
  local before rc=0
  before=$(md5sum <"$file")
  "$@" >out.txt 2>err.txt || rc=$?
  if [ "$rc" -ne 2 ]; then echo "output_guard: expected exit 2 (refused), got $rc: $*"; cat err.txt; exit 1; fi
  grep -qF "$file exists" err.txt || { echo "output_guard: the error does not name $file: $*"; cat err.txt; exit 1; }
  grep -qF -- "--force" err.txt || { echo "output_guard: the error does not mention --force: $*"; cat err.txt; exit 1; }
  [ "$(md5sum <"$file")" = "$before" ] || { echo "output_guard: $file changed although refused: $*"; exit 1; }
  refused=$((refused + 1))
}
# forced CMD...: CMD (with --force) must succeed.
forced() {
  "$@" >out.txt 2>err.txt || { echo "output_guard: failed with --force: $*"; cat err.txt; exit 1; }
  forced=$((forced + 1))
}

# compare: --out resumes; c.winner.json and --report are derived from it, so a
# rerun of the finished study refreshes them.
"$pneuma" compare --problems chamber-sine --solvers boxddp --repeat 1 --quiet --out c.jsonl --report rep >/dev/null
test -f rep/index.html && test -f c.winner.json
"$pneuma" compare --problems chamber-sine --solvers boxddp --repeat 1 --quiet --out c.jsonl >/dev/null  # resume: fine
test "$(wc -l <c.jsonl)" -eq 1
rm rep/report.md
"$pneuma" compare --problems chamber-sine --solvers boxddp --repeat 1 --quiet --out c.jsonl --report rep >/dev/null
test "$(wc -l <c.jsonl)" -eq 1 && test -f rep/report.md  # nothing rerun, the report refreshed
forced "$pneuma" compare --problems chamber-sine --solvers ilqg --repeat 1 --quiet --out c.jsonl --report rep --force
test "$(wc -l <c.jsonl)" -eq 1 && grep -q '"solver":"ilqg"' c.jsonl  # --force started --out over

# report --out DIR.
refuse rep/index.html "$pneuma" report c.jsonl --out rep
rm rep/index.html
refuse rep/report.md "$pneuma" report c.jsonl --out rep
forced "$pneuma" report c.jsonl --out rep --force
test -f rep/index.html

# merge OUT.
cp c.jsonl merged.jsonl
refuse merged.jsonl "$pneuma" merge merged.jsonl c.jsonl
forced "$pneuma" merge merged.jsonl c.jsonl --force

# sweep: --report and --emit-slurm DIR.
cat >sweep.yaml <<'YAML'
name: guard-sweep
problems: [chamber-sine]
solvers: [boxddp]
repeat: 1
sweep: {horizon.N: [10, 20]}
YAML
"$pneuma" sweep sweep.yaml --out s.jsonl --report srep --quiet >/dev/null
test -f s.winner.json
"$pneuma" sweep sweep.yaml --out s.jsonl --report srep --quiet >/dev/null  # refreshed, not refused
test "$(wc -l <s.jsonl)" -eq 2
forced "$pneuma" sweep sweep.yaml --out s.jsonl --report srep --quiet --force
"$pneuma" sweep sweep.yaml --emit-slurm slurm --shards 2 >/dev/null
refuse slurm/sweep_array.sbatch "$pneuma" sweep sweep.yaml --emit-slurm slurm --shards 2
forced "$pneuma" sweep sweep.yaml --emit-slurm slurm --shards 3 --force
grep -q -- "--array=0-2" slurm/sweep_array.sbatch

# solve --out appends (documented), it never replaces.
"$pneuma" solve chamber-sine --solver boxddp --out solve.jsonl >/dev/null
"$pneuma" solve chamber-sine --solver boxddp --out solve.jsonl >/dev/null
test "$(wc -l <solve.jsonl)" -eq 2

# sysid: --out and --report (refused before the logs are even read).
printf 't,u,p,v,v_dot,p_c,p_r\n' >log.csv
echo "c3: 1" >fit.yaml
refuse fit.yaml "$pneuma" sysid log.csv --model parametric --out fit.yaml
mkdir -p sysrep && echo '{}' >sysrep/fit.json
refuse sysrep/fit.json "$pneuma" sysid log.csv --model parametric --out new.yaml --report sysrep

# excite: the log CSV(s), before binding the socket or waiting for a driver.
echo old >ex.csv
refuse ex.csv "$pneuma" excite --plan steps --out ex.csv
echo old >ex2_01.csv
refuse ex2_01.csv "$pneuma" excite --plan steps --out ex2.csv --n-act 2

# experiment: DIR/NAME.jsonl holds the last run.
mkdir -p exp && echo old >exp/mpc-vs-pidf.jsonl
refuse exp/mpc-vs-pidf.jsonl "$pneuma" experiment mpc-vs-pidf --out exp --duration 1

# rig --log DIR / --summary and mpc --log / --summary: refused before binding.
mkdir -p riglog && echo old >riglog/actuator_00.csv && echo old >rig.json && echo old >mpc.json && echo old >mpc.jsonl
refuse riglog/actuator_00.csv "$pneuma" rig --controller udp://127.0.0.1:9 --n-act 1 --mode chamber --log riglog
refuse rig.json "$pneuma" rig --controller udp://127.0.0.1:9 --n-act 1 --mode chamber --summary rig.json
refuse mpc.jsonl "$pneuma" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --log mpc.jsonl
refuse mpc.json "$pneuma" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --summary mpc.json
# With --force both replace their files: a short lockstep run.
"$pneuma" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --sync --duration 3 --log mpc.jsonl \
  --summary mpc.json --force >mpc.out 2>mpc.err &
pids+=($!)
for _ in $(seq 100); do grep -q "listening on" mpc.err && break; sleep 0.05; done
port=$(grep -m1 "listening on" mpc.err | grep -o "127\.0\.0\.1:[0-9]*" | grep -o "[0-9]*$")
forced "$pneuma" rig --controller "udp://127.0.0.1:$port" --n-act 1 --mode chamber --lockstep --ticks 40 --quiet \
  --log riglog --summary rig.json --force
wait "${pids[0]}"
pids=()
/usr/bin/python3 -c "import json; json.load(open('rig.json')); json.load(open('mpc.json'))"
test "$(head -c 3 riglog/actuator_00.csv)" = "t,u" && test "$(wc -l <mpc.jsonl)" -gt 10
forced=$((forced + 1))  # mpc's --force

# model.params_file resolves against the problem file's directory, not the current one.
mkdir -p studies/fits
printf 'params: {c3: 30.0}\n' >studies/fits/fit.yaml
printf 'problem: chamber-sine\nhorizon: {N: 20}\nmodel: {params_file: fits/fit.yaml}\n' >studies/run.yaml
printf 'name: rel\nproblems: [run.yaml]\nsolvers: [boxddp]\nrepeat: 1\n' >studies/study.yaml
(cd / && "$pneuma" solve "$dir/studies/run.yaml" --solver boxddp >"$dir/rel.json")
(cd "$dir/studies/fits" && "$pneuma" compare ../study.yaml --quiet --out "$dir/rel.jsonl" >/dev/null)
grep -q '"status":"converged"' rel.json && grep -q '"status":"converged"' rel.jsonl
# ... and the constants took effect: J differs from the same problem with the default constants.
printf 'problem: chamber-sine\nhorizon: {N: 20}\n' >plain.yaml
"$pneuma" solve plain.yaml --solver boxddp >default.json
/usr/bin/python3 - <<'PY'
import json
a = json.load(open("rel.json"))
b = json.load(open("default.json"))
assert a["N"] == 20 and abs(a["cost"] - b["cost"]) > 1e-9, (a["cost"], b["cost"])
PY
echo "output_guard: $refused refusals (exit 2, file named, untouched), $forced replacements with --force;" \
  "params_file resolved relative to its problem file from / and from a subdirectory"
