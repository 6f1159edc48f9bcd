#!/usr/bin/env bash
# Issue 16, Outputs and Processes: no command loses, clobbers or destroys a
# file, every failure is reported (non-zero exit, the path and the reason),
# and no child outlives pneuma. Args: PNEUMA FAULT_WRITE_SO.
set -euo pipefail
pneuma=$(realpath "$1")
source "$(dirname "$0")/../support/fault_shim_env.sh" "$1" "$2"  # sets $shim
dir=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -rf "$dir"
}
trap cleanup EXIT
trap 'echo "reliability: line $LINENO: a command failed"' ERR
cd "$dir"
fail() { echo "reliability: $*"; for f in err.txt out.txt; do [ -f "$f" ] && sed 's/^/  /' "$f"; done; exit 1; }
checks=0
ok() { checks=$((checks + 1)); }

# expect_fail RC_NONZERO GREP CMD...: CMD exits non-zero and stderr says GREP.
expect_fail() {
  local want=$1
  shift
  local rc=0
  "$@" >out.txt 2>err.txt || rc=$?
  [ "$rc" -ne 0 ] || fail "expected a failure: $*"
  grep -qF -- "$want" err.txt || fail "the error does not say '$want': $*"
  ok
}

# Our own character device (1:7 is /dev/full) and a FIFO: the real devices are
# never the target of --force.
have_dev=0
if mknod mydev c 1 7 2>/dev/null; then have_dev=1; fi
mkfifo myfifo

# 1. Paths are checked before the work: --summary / --log into a missing folder.
expect_fail "missing/s.json" "$pneuma" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --summary missing/s.json
expect_fail "missing/l.jsonl" "$pneuma" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --log missing/l.jsonl
expect_fail "missing/r.json" "$pneuma" rig --controller udp://127.0.0.1:9 --n-act 1 --mode chamber --summary missing/r.json
[ ! -e missing ] || fail "a missing folder was created"
# solve, compare and sysid create their output folders (issue 13): the file is there, whole.
"$pneuma" solve chamber-sine --solver boxddp --out made/x.jsonl >/dev/null || fail "solve --out made/x.jsonl failed"
[ "$(wc -l < made/x.jsonl)" -eq 1 ] || fail "solve --out into a new folder: expected one whole line"

# 2. --force replaces regular files only: a FIFO, a folder and (as root) a character device stay.
"$pneuma" compare --problems chamber-sine --solvers boxddp --repeat 1 --quiet --out c.jsonl >/dev/null
mkdir emptydir
for target in myfifo emptydir $([ $have_dev = 1 ] && echo mydev); do
  expect_fail "$target" "$pneuma" merge "$target" c.jsonl --force
  expect_fail "$target" "$pneuma" compare --problems chamber-sine --solvers boxddp --repeat 1 --quiet --out "$target" --force
  expect_fail "$target" "$pneuma" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --summary "$target" --force
done
[ -p myfifo ] && [ -d emptydir ] || fail "--force replaced a FIFO or a folder"
if [ $have_dev = 1 ]; then [ -c mydev ] || fail "--force turned a character device into a file"; fi

# 3. A character device is never read as a results file or a log (it hung, reading zeros).
if [ $have_dev = 1 ]; then
  expect_fail "is a character device" timeout 20 "$pneuma" compare --problems chamber-sine --solvers boxddp --repeat 1 --quiet --out mydev
  expect_fail "not a regular file" timeout 20 "$pneuma" sysid random:mydev --model parametric --out fit.yaml
fi
expect_fail "not a regular file" timeout 20 "$pneuma" sysid random:myfifo --model parametric --out fit.yaml
[ ! -e fit.yaml ] || fail "sysid left fit.yaml after failing"

# 4. A write failure is an error naming the path and the reason, and leaves no file:
#    the fault-injecting write (tests/support/fault_write.c) stands in for a full disk.
mkdir full
faulty() { env LD_PRELOAD="$shim" PNEUMA_FAULT_DIR="$dir/full" PNEUMA_FAULT_BYTES="$1" "${@:2}"; }
expect_fail "No space left on device" faulty 0 "$pneuma" merge full/m.jsonl c.jsonl
[ -z "$(ls -A full)" ] || fail "merge left a file after a failed write: $(ls -A full)"
expect_fail "No space left on device" faulty 100 "$pneuma" solve chamber-sine --solver boxddp --out full/s.jsonl
[ ! -s full/s.jsonl ] || fail "solve left a partial line"
rm -f full/s.jsonl
# rig --log on a full disk (a short lockstep run against mpc): exit non-zero, the file named, no 0-byte log.
"$pneuma" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --sync --duration 2 >mpc.out 2>mpc.err &
pids+=($!)
for _ in $(seq 200); do grep -q "listening on" mpc.err && break; sleep 0.05; done
port=$(grep -m1 "listening on" mpc.err | grep -o "127\.0\.0\.1:[0-9]*" | grep -o "[0-9]*$")
expect_fail "full/riglog/actuator_00.csv" faulty 1000 "$pneuma" rig --controller "udp://127.0.0.1:$port" --n-act 1 \
  --mode chamber --lockstep --ticks 200 --quiet --log full/riglog --summary full/rig.json
grep -qF "No space left on device" err.txt || fail "rig: the reason is not named"
[ -z "$(ls -A full/riglog 2>/dev/null)" ] && [ ! -e full/rig.json ] || fail "rig left files: $(ls -AR full)"
kill "${pids[0]}" 2>/dev/null || true
wait "${pids[0]}" 2>/dev/null || true
pids=()
# fsync failing (a disk error at the end) is an error too.
expect_fail "fsync failed" env LD_PRELOAD="$shim" PNEUMA_FAULT_DIR="$dir/full" PNEUMA_FAULT_FSYNC=1 \
  "$pneuma" merge full/m.jsonl c.jsonl
[ -z "$(find full -type f)" ] || fail "a failed fsync left a file: $(find full -type f)"

# 5. A failed report says in one line what failed and leaves nothing.
expect_fail "report into" faulty 5000 "$pneuma" report c.jsonl --out full/rep
[ "$(grep -c . err.txt)" -eq 1 ] || fail "a failed report printed more than one line"
grep -qF "No space left on device" err.txt || fail "the failed report does not say why"
[ ! -e full/rep ] || fail "a failed report left $(ls -A full/rep)"

# 6. compare --out resumes only into result files: a text file is refused untouched.
printf 'my notes\nline two without newline' >notes.txt
before=$(md5sum <notes.txt)
expect_fail "refusing to resume" "$pneuma" compare --problems chamber-sine --solvers boxddp --repeat 1 --quiet --out notes.txt
[ "$(md5sum <notes.txt)" = "$before" ] || fail "compare changed a non-result file"

cat >slow.yaml <<'YAML'
name: lock-study
problems: [chamber-sine]
solvers: [boxddp, ilqg]
repeat: 20
YAML
# 7. Two runs on one --out: the second refuses at once naming the holder's pid,
#    or waits with --wait. The holder is flock(1) on the same file (the same
#    flock pneuma takes), so the overlap is certain.
printf '' >locked.jsonl
flock locked.jsonl sleep 60 &
holder=$!
pids+=("$holder")
for _ in $(seq 200); do grep -q "FLOCK.* $holder " /proc/locks && break; sleep 0.01; done
expect_fail "locked.jsonl is in use by pid $holder" "$pneuma" compare --problems chamber-sine --solvers boxddp --repeat 1 \
  --quiet --out locked.jsonl
grep -qF -- "--wait" err.txt || fail "the refusal does not mention --wait"
[ ! -s locked.jsonl ] || fail "a refused compare wrote to the locked file"
"$pneuma" compare --problems chamber-sine --solvers boxddp --repeat 1 --quiet --out locked.jsonl --wait >wait.out 2>wait.err &
waiter=$!
pids+=("$waiter")
for _ in $(seq 400); do grep -q "waiting for pid $holder" wait.err && break; sleep 0.01; done
grep -q "waiting for pid $holder" wait.err || fail "compare --wait did not say it waits for pid $holder"
[ ! -s locked.jsonl ] || fail "compare --wait wrote before the holder let go"
kill "$holder"
wait "$waiter" || { cat wait.err; fail "compare --wait failed after the holder ended"; }
pids=()
[ "$(wc -l <locked.jsonl)" -eq 1 ] || fail "compare --wait: expected 1 line, got $(wc -l <locked.jsonl)"
ok
# Two real runs at once: every entry once (the second refuses or resumes).
"$pneuma" compare slow.yaml --quiet --out both.jsonl >/dev/null 2>first.err &
first=$!
pids+=("$first")
"$pneuma" compare slow.yaml --quiet --out both.jsonl >/dev/null 2>second.err || grep -q "in use by pid $first" second.err ||
  fail "the second compare failed for another reason: $(cat second.err)"
# Either may take the lock first: the one that did not is refused naming the holder.
wait "$first" || grep -q "is in use by pid [0-9]" first.err || fail "the first compare failed for another reason: $(cat first.err)"
pids=()
[ "$(wc -l <both.jsonl)" -eq 40 ] || fail "two compares: expected 40 lines (2 solvers x 20 repeats), got $(wc -l <both.jsonl)"
ok

# 8. A file created at the path while the command runs is not overwritten
#    (the guard passed at start; the move into place refuses).
"$pneuma" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --sync --duration 2 --summary late.json >mpc.out 2>mpc.err &
mpc=$!
pids+=($mpc)
for _ in $(seq 200); do grep -q "listening on" mpc.err && break; sleep 0.05; done
echo "created meanwhile" >late.json
port=$(grep -m1 "listening on" mpc.err | grep -o "127\.0\.0\.1:[0-9]*" | grep -o "[0-9]*$")
"$pneuma" rig --controller "udp://127.0.0.1:$port" --n-act 1 --mode chamber --lockstep --ticks 40 --quiet >/dev/null 2>&1 || true
rc=0
wait "$mpc" || rc=$?
pids=()
[ "$rc" -ne 0 ] || fail "mpc exited 0 although it could not write its summary"
grep -qF "late.json appeared while the command ran" mpc.err || { cat mpc.err; fail "mpc did not say why"; }
[ "$(cat late.json)" = "created meanwhile" ] || fail "mpc overwrote a file created while it ran"
ok

# 9. Children die with their parent: experiment hand's rig on SIGKILL / SIGTERM.
rig_children() { pgrep -P "$1" -f "rig --controller udp://127.0.0.1:[0-9]* --n-act 40 --mode hand" || true; }
for sig in KILL TERM; do
  "$pneuma" experiment hand --out "exp_$sig" --duration 60 >"hand_$sig.out" 2>&1 &
  hand=$!
  pids+=("$hand")
  rig=""
  for _ in $(seq 400); do rig=$(rig_children "$hand"); [ -n "$rig" ] && break; sleep 0.025; done
  [ -n "$rig" ] || { cat "hand_$sig.out"; fail "experiment hand started no rig child"; }
  kill -"$sig" "$hand"
  wait "$hand" 2>/dev/null || true
  gone=0
  for _ in $(seq 100); do  # 1 s
    state=$(awk '{print $3}' "/proc/$rig/stat" 2>/dev/null || echo gone)
    if [ "$state" = gone ] || [ "$state" = Z ]; then gone=1; break; fi
    sleep 0.01
  done
  [ "$gone" = 1 ] || { kill -9 "$rig" 2>/dev/null; fail "SIG$sig to experiment hand: its rig child $rig still runs after 1 s"; }
  pids=()
  ok
done

# 10. SIGTERM / SIGINT to report: the Python child goes too, and pneuma ends by that signal.
for sig in TERM INT; do
  rm -rf "rep_$sig"
  "$pneuma" report c.jsonl --out "rep_$sig" >/dev/null 2>&1 &
  rep=$!
  py=""
  for _ in $(seq 400); do py=$(pgrep -P "$rep" python3 || true); [ -n "$py" ] && break; sleep 0.01; done
  if [ -z "$py" ]; then wait "$rep" || true; echo "reliability: report finished before SIG$sig could land"; continue; fi
  kill -"$sig" "$rep"
  rc=0
  wait "$rep" || rc=$?
  [ "$rc" -ne 0 ] || fail "report exited 0 after SIG$sig"
  gone=0
  for _ in $(seq 100); do
    state=$(awk '{print $3}' "/proc/$py/stat" 2>/dev/null || echo gone)
    if [ "$state" = gone ] || [ "$state" = Z ]; then gone=1; break; fi
    sleep 0.01
  done
  [ "$gone" = 1 ] || fail "SIG$sig to report: python child $py still runs"
  [ ! -e "rep_$sig/index.html" ] || fail "an interrupted report left index.html"
  ok
done

echo "reliability: $checks checks passed (character device tests: $([ $have_dev = 1 ] && echo run || echo skipped, not root))"
