#!/usr/bin/env bash
# Property (issue 16): the file-writing commands (solve, compare, merge,
# report, mpc, rig, excite, sysid --out/--report, sweep --emit-slurm), run against a write that
# fails (ENOSPC) after a seeded random number of bytes, either leaves its full
# output or none of it (appending outputs: only whole lines), exits non-zero
# when it failed, and a rerun without the fault succeeds.
# Args: PNEUMA FAULT_WRITE_SO. PNEUMA_FAULT_SEED (default 16), PNEUMA_FAULT_TRIALS
# per command (default 4).
set -euo pipefail
pneuma=$(realpath "$1")
source "$(dirname "$0")/../support/fault_shim_env.sh" "$1" "$2"  # sets $shim
seed=${PNEUMA_FAULT_SEED:-16}
trials=${PNEUMA_FAULT_TRIALS:-4}
dir=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -rf "$dir"
}
trap cleanup EXIT
cd "$dir"
RANDOM=$seed
echo "fault_property: seed $seed, $trials trials per command (PNEUMA_FAULT_SEED, PNEUMA_FAULT_TRIALS)"
fail() { echo "fault_property: $*"; [ -f err.txt ] && sed 's/^/  /' err.txt; exit 1; }
mkdir w
# In a subshell so that shell functions (two-process runs) work too.
faulty() { (export LD_PRELOAD="$shim" PNEUMA_FAULT_DIR="$dir/w" PNEUMA_FAULT_BYTES="$1"; "${@:2}"); }
# The bytes a fault-free run writes into w/ bound the random fault points.
bytes_in_w() { du -sb w | cut -f1; }
# Only whole result lines: every line parses as a JSON object.
whole_lines() {
  /usr/bin/python3 -c "
import json, sys
data = open(sys.argv[1], 'rb').read()
assert data == b'' or data.endswith(b'\n'), 'torn last line'
for l in data.decode().splitlines():
    assert isinstance(json.loads(l), dict)
" "$1"
}
failed=0 whole=0

# trial NAME CHECK_FULL CHECK_NONE CMD...: reference run sizes the budget, then faulty runs.
# CHECK_FULL / CHECK_NONE: shell functions that test the output is complete / absent.
trial() {
  local name=$1 full=$2 none=$3
  shift 3
  rm -rf w && mkdir w
  "$@" >out.txt 2>err.txt || fail "$name: the fault-free run failed"
  $full || fail "$name: the fault-free run's output is incomplete"
  local size
  size=$(bytes_in_w)
  for _ in $(seq "$trials"); do
    rm -rf w && mkdir w
    local budget=$((RANDOM * 32768 + RANDOM))
    budget=$((budget % (size + 1)))
    local rc=0
    faulty "$budget" "$@" >out.txt 2>err.txt || rc=$?
    # Two-process runs on a loaded box: a link that timed out (not a file
    # fault) is run again once with the same fault point.
    if [ "$rc" -ne 0 ] && ! grep -qF "No space left on device" err.txt && grep -qE "HELLO|fell silent|timed out" err.txt; then
      echo "fault_property: $name: the link timed out at byte $budget, not the write; once more: $(tail -1 err.txt)"
      rm -rf w && mkdir w
      rc=0
      faulty "$budget" "$@" >out.txt 2>err.txt || rc=$?
    fi
    if [ "$rc" -ne 0 ]; then
      $none || fail "$name: failed at byte $budget (rc $rc) but left output: $(ls -AR w)"
      grep -qF "No space left on device" err.txt || fail "$name: the failure at byte $budget does not say why"
      failed=$((failed + 1))
    else
      $full || fail "$name: exit 0 at byte $budget but the output is incomplete"
      whole=$((whole + 1))
    fi
    "$@" >out.txt 2>err.txt || fail "$name: the rerun after a fault at byte $budget failed"
    $full || fail "$name: the rerun's output is incomplete"
  done
  echo "fault_property: $name: $trials faulty runs (budget < $size bytes), rerun succeeded each time"
}

# solve --out (appends one line).
solve_full() { [ "$(grep -c . w/s.jsonl 2>/dev/null)" -ge 1 ] && whole_lines w/s.jsonl; }
solve_none() { [ ! -s w/s.jsonl ]; }
trial "solve --out" solve_full solve_none "$pneuma" solve chamber-sine --solver boxddp --out w/s.jsonl

# compare --out (resumable: whole lines only) + winner.json + --report.
cmp() { "$pneuma" compare --problems chamber-sine,chamber-steps --solvers boxddp,ilqg --repeat 1 --quiet --out w/c.jsonl \
  --report w/rep "$@"; }
cmp_full() { [ "$(wc -l <w/c.jsonl)" -eq 4 ] && whole_lines w/c.jsonl && [ -s w/c.winner.json ] && [ -s w/rep/index.html ]; }
cmp_none() { { [ ! -e w/c.jsonl ] || whole_lines w/c.jsonl; } && [ ! -e w/rep/index.html ]; }
cmp_rerun() { cmp --force; }
trial "compare --out --report" cmp_full cmp_none cmp_rerun

# merge OUT (whole file).
"$pneuma" compare --problems chamber-sine --solvers boxddp,ilqg --repeat 1 --quiet --out in.jsonl >/dev/null
merge_full() { [ "$(wc -l <w/m.jsonl)" -eq 2 ] && whole_lines w/m.jsonl; }
merge_none() { [ -z "$(ls -A w)" ]; }
merge() { "$pneuma" merge w/m.jsonl in.jsonl --force; }
trial "merge" merge_full merge_none merge

# report --out DIR.
rep_full() { [ -s w/r/index.html ] && [ -s w/r/report.md ]; }
rep_none() { [ -z "$(ls -A w)" ]; }
rep() { "$pneuma" report in.jsonl --out w/r --force; }
trial "report" rep_full rep_none rep

# mpc --log --summary and rig --log --summary: both ends of a short lockstep run.
pair() {
  local rc_m=0 rc_r=0
  "$pneuma" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --sync --duration 2 --log w/mpc.jsonl \
    --summary w/mpc.json --force >pair.out 2>pair.err &
  local m=$!
  pids=("$m")
  for _ in $(seq 200); do grep -q "listening on" pair.err && break; sleep 0.05; done
  local port
  port=$(grep -m1 "listening on" pair.err | grep -o "127\.0\.0\.1:[0-9]*" | grep -o "[0-9]*$")
  "$pneuma" rig --controller "udp://127.0.0.1:$port" --n-act 1 --mode chamber --lockstep --ticks 100 --quiet \
    --log w/riglog --summary w/rig.json --force || rc_r=$?
  wait "$m" || rc_m=$?
  pids=()
  cat pair.err >&2
  [ "$rc_m" -eq 0 ] && [ "$rc_r" -eq 0 ]
}
pair_full() { [ -s w/mpc.json ] && [ -s w/rig.json ] && [ "$(wc -l <w/mpc.jsonl)" -gt 10 ] && \
  [ "$(wc -l <w/riglog/actuator_00.csv)" -gt 10 ] && whole_lines w/mpc.jsonl; }
# Each of a side's outputs is whole or absent; the other side may have finished.
# (The rig's log files are one set, all or none; its summary is written after
# them, so the log may be whole while the summary failed.)
pair_none() {
  { [ ! -e w/mpc.jsonl ] || { [ "$(wc -l <w/mpc.jsonl)" -gt 10 ] && whole_lines w/mpc.jsonl; }; } &&
  { [ ! -e w/mpc.json ] || [ -s w/mpc.json ]; } &&
  { [ ! -e w/rig.json ] || [ -s w/rig.json ]; } &&
  { [ -z "$(ls -A w/riglog 2>/dev/null)" ] || [ "$(wc -l <w/riglog/actuator_00.csv)" -gt 10 ]; }
}
trial "mpc+rig --log --summary" pair_full pair_none pair

# excite --out against a lockstep rig (the rig writes nothing; FAULT 6 ends it).
ex() {  # ex OUT [PLAN ARGS...] (default: 1 s of random commands)
  local rc_e=0 out=$1
  shift
  [ $# -gt 0 ] || set -- --plan random --duration 1
  "$pneuma" excite --listen udp://127.0.0.1:0 "$@" --out "$out" --force >ex.out 2>ex.err &
  local e=$!
  pids=("$e")
  for _ in $(seq 200); do grep -q "listening on" ex.err && break; sleep 0.05; done
  local port
  port=$(grep -m1 "listening on" ex.err | grep -o "127\.0\.0\.1:[0-9]*" | grep -o "[0-9]*$")
  "$pneuma" rig --controller "udp://127.0.0.1:$port" --n-act 1 --mode chamber --lockstep --duration 30 --quiet \
    2>ex.rig.err || cat ex.rig.err >&2
  wait "$e" || rc_e=$?
  pids=()
  cat ex.err >&2
  [ "$rc_e" -eq 0 ]
}
ex_w() { ex w/ex.csv; }
ex_full() { [ "$(wc -l <w/ex.csv)" -gt 100 ] && head -1 w/ex.csv | grep -q "^t,u,p,v,v_dot,p_c,p_r$"; }
ex_none() { [ -z "$(ls -A w)" ]; }
trial "excite --out" ex_full ex_none ex_w

# sysid --out (the fitted parameters) from an excitation log made above.
ex in_ex.csv --plan steps --hold 0.3 --reset 0.1 2>/dev/null || fail "excite for the sysid input failed"
sysid_full() { [ -s w/params.yaml ] && grep -q "problem\|model" w/params.yaml; }
sysid_none() { [ -z "$(ls -A w)" ]; }
trial "sysid --out" sysid_full sysid_none "$pneuma" sysid steps:in_ex.csv --model thinplate --out w/params.yaml --force

# sysid --report DIR: the data files and the Python figures appear together (a staging folder) or not at all.
srep_full() { [ -s w/p.yaml ] && [ -s w/rep/fit.json ] && [ -s w/rep/index.html ] && [ -s w/rep/report.md ]; }
srep_none() { [ ! -e w/rep ] && { [ ! -e w/p.yaml ] || [ -s w/p.yaml ]; }; }  # the params are written before the report
srep() { "$pneuma" sysid steps:in_ex.csv --model thinplate --out w/p.yaml --report w/rep --force >/dev/null; }
trial "sysid --report" srep_full srep_none srep

# sweep --emit-slurm DIR: three scripts, each whole or absent.
cat >sweep.yaml <<'YAML'
name: fp-slurm
problems: [chamber-sine]
solvers: [boxddp]
sweep:
  horizon.N: [20, 40]
YAML
slurm_full() { for f in sweep_array.sbatch merge.sbatch submit.sh; do [ -s "w/sl/$f" ] || return 1; done
  grep -q -- "--dependency=afterok" w/sl/submit.sh && grep -q "merged.jsonl" w/sl/merge.sbatch; }
slurm_none() { for f in sweep_array.sbatch merge.sbatch submit.sh; do
  [ ! -e "w/sl/$f" ] || [ -s "w/sl/$f" ] || return 1; done; }
slurm() { "$pneuma" sweep sweep.yaml --emit-slurm w/sl --shards 2 --force >/dev/null; }
trial "sweep --emit-slurm" slurm_full slurm_none slurm

echo "fault_property: all commands: $failed faulty runs failed cleanly (non-zero, nothing partial), $whole completed whole"
