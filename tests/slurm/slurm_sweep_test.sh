#!/usr/bin/env bash
# A real single-node Slurm runs a 3-shard sweep through the scripts that
# `pneuma sweep --emit-slurm` writes, and the merged result equals a local
# unsharded run of the same study (timings, dates and machine aside).
#   bash tests/slurm/slurm_sweep_test.sh PNEUMA_BINARY
# Needs root and Debian's slurm-wlm + munge (scripts/ci_slurm.sh installs
# them); exits 77 (CTest's skip) without them. Everything the daemons touch
# lives in one temp dir: the munge key, socket and state, slurm.conf, the
# controller's state, the node's spool and the logs. The daemons listen on
# ports of their own (the first free pair from 16817), and whatever happens
# they are stopped by pid on exit.
set -euo pipefail
pneuma=$(readlink -f "${1:?usage: slurm_sweep_test.sh PNEUMA_BINARY}")
timeout_s=${PNEUMA_SLURM_TIMEOUT:-300}

skip() { echo "slurm: SKIP: $*"; exit 77; }
[ "$(id -u)" -eq 0 ] || skip "needs root (starts munged, slurmctld and slurmd)"
for b in munged slurmctld slurmd sbatch squeue scontrol scancel; do
  command -v "$b" >/dev/null || skip "$b not installed (apt-get install slurm-wlm munge, or scripts/ci_slurm.sh)"
done
[ -x "$pneuma" ] || { echo "slurm: FAIL: $pneuma is not an executable" >&2; exit 1; }

t0=$(date +%s)
# One run at a time on a machine (parallel ctest runs of several checkouts):
# the port check below is then free of races. The daemons do not inherit it.
exec 9>/tmp/pneuma-slurm-test.lock
flock -w 600 9 || { echo "slurm: FAIL: another run holds /tmp/pneuma-slurm-test.lock" >&2; exit 1; }
dir=$(mktemp -d /tmp/pneuma-slurm.XXXXXX)
chmod 755 "$dir"
node=$(hostname -s)
munged_pid="" ctld_pid="" slurmd_pid="" jobs=""

stop_pid() {  # stop_pid NAME PID: TERM, up to 10 s, then KILL; only our own pid
  local name=$1 pid=$2
  [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null || return 0
  kill -TERM "$pid" 2>/dev/null || true
  for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "$pid" 2>/dev/null; then
    echo "slurm: $name ($pid) ignored SIGTERM, killing it" >&2
    kill -KILL "$pid" 2>/dev/null || true
  fi
  wait "$pid" 2>/dev/null || true
}
cleanup() {
  local rc=$?
  set +e
  # Our jobs first (a failed or timed-out run may leave some), while the
  # daemons that can cancel them still run.
  if [ -n "$jobs" ] && [ -n "$ctld_pid" ] && kill -0 "$ctld_pid" 2>/dev/null; then
    scancel $jobs 2>/dev/null
    for _ in $(seq 50); do [ -z "$(squeue -h -j "${jobs// /,}" 2>/dev/null)" ] && break; sleep 0.2; done
  fi
  stop_pid slurmd "$slurmd_pid"
  stop_pid slurmctld "$ctld_pid"
  stop_pid munged "$munged_pid"
  if [ $rc -ne 0 ] && [ $rc -ne 77 ]; then
    for f in "$dir"/log/*.log "$dir"/log/*.out "$dir"/slurm/*.log; do
      [ -s "$f" ] || continue
      echo "----- $f (last 40 lines)" >&2
      tail -n 40 "$f" >&2
    done
    echo "slurm: FAIL (logs above; rc $rc)" >&2
  fi
  rm -rf "$dir"
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM
fail() { echo "slurm: FAIL: $*" >&2; exit 1; }
wait_for() {  # wait_for SECONDS PID COMMAND...: polls until COMMAND succeeds; fails at once if PID died
  local secs=$1 pid=$2; shift 2
  for _ in $(seq $((secs * 5))); do
    "$@" >/dev/null 2>&1 && return 0
    kill -0 "$pid" 2>/dev/null || fail "the daemon (pid $pid) exited while waiting for: $*"
    sleep 0.2
  done
  return 1
}
# Nothing answers on the port (bash's /dev/tcp: no iproute2 needed).
port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }

# Two free ports of our own, so a system Slurm or a second run does not clash.
ctld_port=16817
while ! port_free $ctld_port || ! port_free $((ctld_port + 1)); do
  ctld_port=$((ctld_port + 2))
  [ $ctld_port -lt 16900 ] || fail "no free port pair in 16817-16900"
done
slurmd_port=$((ctld_port + 1))

# munge: own key, socket, pid, seed and log.
mkdir -p "$dir"/munge "$dir"/log "$dir"/ctld "$dir"/spool "$dir"/slurm
chmod 755 "$dir/munge"   # munged wants its socket dir searchable by all
dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$dir/munge/munge.key"
sock="$dir/munge/munge.socket"
munged --foreground --key-file="$dir/munge/munge.key" --socket="$sock" \
  --pid-file="$dir/munge/munged.pid" --seed-file="$dir/munge/munged.seed" \
  --log-file="$dir/log/munged.log" >"$dir/log/munged.out" 2>&1 9>&- &
munged_pid=$!
wait_for 10 "$munged_pid" test -S "$sock" || fail "munged did not create its socket in 10 s"

# slurm.conf: this host as controller and only node, its real CPUs and memory.
hw=$(slurmd -C | head -n 1 | sed 's/^NodeName=[^ ]* //')
cat >"$dir/slurm.conf" <<CONF
ClusterName=pneuma-test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$dir/ctld
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MailProg=/bin/true
MinJobAge=600
NodeName=$node NodeAddr=127.0.0.1 $hw State=UNKNOWN
PartitionName=pneuma Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$dir/slurm.conf"
# A caller inside a Slurm job must not leak its job's settings into ours.
for v in $(env | sed -n 's/^\(SLURM_[A-Z_]*\)=.*/\1/p'); do [ "$v" = SLURM_CONF ] || unset "$v"; done

slurmctld -D -i -f "$SLURM_CONF" >"$dir/log/slurmctld.out" 2>&1 9>&- &
ctld_pid=$!
wait_for 30 "$ctld_pid" scontrol ping || fail "slurmctld does not answer on port $ctld_port after 30 s"
slurmd -D -N "$node" -f "$SLURM_CONF" >"$dir/log/slurmd.out" 2>&1 9>&- &
slurmd_pid=$!
node_idle() { sinfo -h -n "$node" -o %T | grep -qx idle; }
wait_for 60 "$slurmd_pid" node_idle || fail "node $node not idle after 60 s: $(sinfo -h -n "$node" -o '%T %E' 2>/dev/null)"
up_s=$(( $(date +%s) - t0 ))
echo "slurm: munged, slurmctld (port $ctld_port) and slurmd (port $slurmd_port) up on $node in ${up_s} s"

# The study: cheap chamber-sine entries, open and closed loop, two solvers,
# three horizons; latency 0 keeps the closed loop deterministic.
cat >"$dir/study.yaml" <<'YAML'
name: slurm-sweep
problems: [chamber-sine]
solvers: [ilqg, boxddp]
repeat: 1
modes: [open_loop, closed_loop]
sweep:
  horizon.N: [25, 50, 100]
closed_loop: {duration_s: 0.3, settle_s: 0.1, latency: "0", plant: rig}
YAML
"$pneuma" sweep "$dir/study.yaml" --out "$dir/local.jsonl" --quiet >/dev/null
entries=$(wc -l <"$dir/local.jsonl")
[ "$entries" -eq 12 ] || fail "local run wrote $entries lines, expected 12"

"$pneuma" sweep "$dir/study.yaml" --emit-slurm "$dir/slurm" --shards 3 >/dev/null
t_submit=$(date +%s)
out=$(cd "$dir" && bash "$dir/slurm/submit.sh")
echo "slurm: $out"
array=$(sed -n 's/.*array job \([0-9]*\).*/\1/p' <<<"$out")
merge=$(sed -n 's/.*merge job \([0-9]*\).*/\1/p' <<<"$out")
[ -n "$array" ] && [ -n "$merge" ] || fail "submit.sh did not report its job ids: $out"
jobs="$array $merge"

# The merge job depends on every shard (afterok) and is cancelled if one
# fails (--kill-on-invalid-dep), so its end is the end of the run.
job_state() { scontrol -o show job "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | sort -u | tr '\n' ' '; }
task_states() {  # "0:COMPLETED 1:FAILED ..." for the array's tasks
  scontrol -o show job "$1" 2>/dev/null |
    sed -n 's/.*ArrayTaskId=\([0-9-]*\).*JobState=\([A-Z_]*\).*/\1:\2/p' | sort | tr '\n' ' '
}
deadline=$(( $(date +%s) + timeout_s ))
while :; do
  state=$(job_state "$merge")
  case "$state" in
    "COMPLETED ") break ;;
    *FAILED*|*CANCELLED*|*TIMEOUT*|*NODE_FAIL*|*OUT_OF_MEMORY*|*BOOT_FAIL*|*DEADLINE*|*PREEMPTED*)
      fail "merge job $merge ended $state; array tasks $(task_states "$array")" ;;
  esac
  [ "$(date +%s)" -lt "$deadline" ] || fail "timed out after ${timeout_s} s: merge job $merge $state, array tasks $(task_states "$array")"
  sleep 0.5
done
run_s=$(( $(date +%s) - t_submit ))
[ "$(job_state "$array")" = "COMPLETED " ] || fail "array tasks ended $(task_states "$array")"
tasks=$(scontrol -o show job "$array" | grep -c "ArrayTaskId=")
[ "$tasks" -eq 3 ] || fail "the array ran $tasks tasks, expected 3"
for i in 0 1 2; do
  [ -s "$dir/slurm/shard_$i.jsonl" ] || fail "shard $i wrote no results"
  [ -f "$dir/slurm/shard_$i.log" ] || fail "Slurm wrote no output file for shard $i (--output)"
done

/usr/bin/python3 - "$dir/local.jsonl" "$dir/slurm/merged.jsonl" "$dir/slurm" <<'PY'
import json, math, sys, glob
# What may differ between two runs of the same binary: wall-clock times,
# dates, the machine record, the revision (the tree may be committed in
# between) and the closed loop's measured compute times (and their histogram).
IGNORED = {"solve_time_s", "time_per_iteration_s", "timings", "wall_time_s", "date", "machine",
           "git_revision", "parallel_jobs", "compute_ms_p50", "compute_ms_p99", "compute_ms_max",
           "compute_ms_histogram", "deadline_misses"}
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in IGNORED}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
def same(a, b, path):
    if isinstance(a, float) or isinstance(b, float):
        assert isinstance(a, (int, float)) and isinstance(b, (int, float)), path
        assert a == b or abs(a - b) <= 1e-9 * max(1.0, abs(a)), (path, a, b)
    elif isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), (path, sorted(set(a) ^ set(b)))
        for k in a: same(a[k], b[k], path + "." + k)
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), (path, "lengths", len(a), len(b))
        for i, (x, y) in enumerate(zip(a, b)): same(x, y, f"{path}[{i}]")
    else:
        assert a == b, (path, a, b)
def load(p):
    out = {}
    for line in open(p):
        d = json.loads(line)
        assert d["key"] not in out, ("duplicate key", p, d["key"])
        out[d["key"]] = d
    return out
local, merged = load(sys.argv[1]), load(sys.argv[2])
assert local.keys() == merged.keys(), "merged shards hold other entries than the local run"
shards = [load(p) for p in sorted(glob.glob(sys.argv[3] + "/shard_*.jsonl"))]
keys = [set(s) for s in shards]
assert len(keys) == 3 and all(keys), ("three non-empty shards", [len(k) for k in keys])
assert sum(len(k) for k in keys) == len(local) and set().union(*keys) == local.keys(), "shards overlap or miss entries"
for k in local:
    same(strip(local[k]), strip(merged[k]), merged[k]["mode"] + str(merged[k]["grid"]))
modes = sorted({d["mode"] for d in merged.values()})
print(f"slurm: merged == local unsharded on {len(local)} entries ({', '.join(modes)}; "
      f"shards of {', '.join(str(len(k)) for k in keys)}), every field but timings")
PY
echo "slurm: jobs: array $array (3 tasks) + merge $merge; ${entries} entries; daemons up ${up_s} s; submit to merged ${run_s} s; total $(( $(date +%s) - t0 )) s"
echo "slurm: all checks passed"
