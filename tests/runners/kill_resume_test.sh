#!/usr/bin/env bash
# Results survive crashes (issue 8): `compare` and `sweep` are killed with
# SIGKILL at seeded random points, several times, and rerun with the same
# --out; the final file must hold exactly the entries of an uninterrupted run
# (same keys, no duplicates, nothing lost) with the same deterministic fields
# (status, J, iterations, closed-loop metrics; timings aside). Then a result
# file truncated mid-line: the reader drops the torn line and says so, and the
# resume completes the study without fusing a new line onto the fragment.
#   PNEUMA_KILL_SEED (default 8) seeds the kill delays; PNEUMA_KILL_CYCLES (5).
set -euo pipefail
pneuma=$1
seed=${PNEUMA_KILL_SEED:-8}
cycles=${PNEUMA_KILL_CYCLES:-5}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
echo "kill_resume: seed $seed, $cycles kill/resume cycles per study (PNEUMA_KILL_SEED, PNEUMA_KILL_CYCLES)"

# --- the studies: many cheap entries, so a kill lands between and inside writes
# (189 compare entries: ~0.6 s uninterrupted on a fast idle machine, room for
# every kill to land before the end).
mkdir -p "$dir/problems"
i=0
for base in chamber-sine chamber-steps chamber-random; do
  for n in 30 45 60 80 100 120 150; do
    for s in 0 1 2; do
      printf 'problem: %s\nhorizon: {N: %d}\nreference: {seed: %d}\n' "$base" "$n" "$((i + 3))" \
        >"$dir/problems/p$i.yaml"
      i=$((i + 1))
    done
  done
done
problems=$(cd "$dir/problems" && ls p*.yaml | sort -V | sed 's|^|problems/|' | paste -sd, -)
cat >"$dir/compare.yaml" <<YAML
name: kill-compare
problems: [${problems}]
solvers: [ilqg, boxddp, alddp]
repeat: 1
settings: {ilqg: {max_iterations: 3}}   # some entries end at max_iterations: not only one status
YAML
cat >"$dir/sweep.yaml" <<'YAML'
name: kill-sweep
problems: [chamber-sine]
solvers: [boxddp]
repeat: 1
modes: [open_loop, closed_loop]
sweep:
  horizon.N: [10, 20, 30, 40]
  cost.alpha_u: [1.0e-4, 1.0e-3, 1.0e-2]
  solver.max_iterations: [3, 20]
closed_loop: {duration_s: 0.3, settle_s: 0.05, latency: "0", plant: model}
YAML

# run STUDY-KIND OUT [extra args]: one run, exit code in $rc.
run() {
  local kind=$1 out=$2
  shift 2
  local study="$dir/$kind.yaml"
  "$pneuma" "$kind" "$study" --out "$out" --quiet "$@"
}

# Compares two result files on keys and deterministic fields; asserts no duplicates.
check_same() {
  /usr/bin/python3 - "$1" "$2" <<'PY'
import json, sys
def load(path):
    seen, out = set(), {}
    for n, line in enumerate(open(path), 1):
        d = json.loads(line)  # every line must be whole: a fused or torn line fails here
        k = d["key"]
        assert k not in seen, f"{path}:{n}: duplicate key {k}"
        seen.add(k)
        m = d.get("metrics") or {}
        out[k] = (d["entry_index"], d["problem"], d["solver"], d.get("mode"), d["status"], d.get("status_detail"),
                  d.get("cost"), d.get("iterations"),
                  json.dumps(d.get("grid"), sort_keys=True),
                  tuple(m.get(f) for f in ("rmse_kPa", "max_error_kPa", "command_total_variation",
                                            "valve_range_fraction", "ticks")))
    return out
a, b = load(sys.argv[1]), load(sys.argv[2])
lost, extra = sorted(set(a) - set(b)), sorted(set(b) - set(a))
assert not lost, f"{len(lost)} entries lost, e.g. {a[lost[0]][:3]}"
assert not extra, f"{len(extra)} entries that the uninterrupted run does not have"
diff = [k for k in a if a[k] != b[k]]
assert not diff, f"{len(diff)} entries differ, e.g. {a[diff[0]]} vs {b[diff[0]]}"
statuses = sorted({v[4] for v in a.values()})
print(f"{len(a)} entries, statuses {statuses}")
PY
}

# The kill driver: KIND runs killed at seeded random points. A kill point is
# "once the file has grown by G more lines, then D more seconds" (G, D
# seeded): progress-based, so the kills land mid-run however fast or loaded
# the machine is, and D puts some of them inside a write. G is drawn from a
# share of the entries still missing (with 2 jobs, lines arrive in bursts: the
# writer keeps entry order), so late cycles still have a run to interrupt. It polls the file every
# millisecond (python, no forks: a shell loop reacts too late).
cat >"$dir/kill.py" <<'PY'
import os, random, signal, subprocess, sys, time
pneuma, kind, study, out, total, cycles, seed, errdir = sys.argv[1:]
total, cycles, seed = int(total), int(cycles), int(seed)
r = random.Random(seed * 1000 + len(kind))
def lines():
    try:
        with open(out, "rb") as f:
            return f.read().count(b"\n")
    except FileNotFoundError:
        return 0
landed = finished = torn = 0
for c in range(1, cycles + 1):
    start = lines()
    share = max(1, (total - start) // (3 * (cycles - c + 1)))
    grow, delay, jobs = r.randint(1, share), r.uniform(0, 0.003), c % 2 + 1  # alternate 1 and 2 parallel jobs
    with open(f"{errdir}/err_{c}.txt", "w") as err:
        p = subprocess.Popen([pneuma, kind, study, "--out", out, "--quiet", "--jobs", str(jobs)],
                             stdout=subprocess.DEVNULL, stderr=err)
        while p.poll() is None and lines() < start + grow:
            time.sleep(0.001)
        time.sleep(delay)
        if p.poll() is None:
            p.send_signal(signal.SIGKILL)
        rc = p.wait()
    if rc == -signal.SIGKILL:
        landed += 1
    elif rc == 0:
        finished += 1
    else:
        sys.exit(f"kill_resume: {kind} run {c} exited {rc}: " + open(f"{errdir}/err_{c}.txt").read())
    data = open(out, "rb").read() if os.path.exists(out) else b""
    if data and not data.endswith(b"\n"):
        torn += 1
    now = data.count(b"\n")
    state = "killed" if rc else "had finished"
    print(f"kill_resume: {kind} cycle {c}: jobs {jobs}, SIGKILL {delay * 1e3:.1f} ms after +{grow} lines"
          f" ({state}): {start} -> {now} of {total} lines", flush=True)
print(f"RESULT {landed} {finished} {torn}")
PY

# kill_cycles KIND N_ENTRIES: the killed runs, then one run to the end.
kill_cycles() {
  local kind=$1 total=$2 out="$dir/$kind.killed.jsonl"
  /usr/bin/python3 "$dir/kill.py" "$pneuma" "$kind" "$dir/$kind.yaml" "$out" "$total" "$cycles" "$seed" "$dir" \
    >"$dir/kill_out.txt"
  grep -v '^RESULT' "$dir/kill_out.txt"
  local landed finished torn recovered
  read -r _ landed finished torn < <(grep '^RESULT' "$dir/kill_out.txt")
  recovered=$(cat "$dir"/err_*.txt | grep -c "dropped an unreadable line" || true)
  rm -f "$dir"/err_*.txt
  run "$kind" "$out" >"$dir/final.txt" 2>"$dir/err_final.txt"
  recovered=$((recovered + $(grep -c "dropped an unreadable line" "$dir/err_final.txt" || true)))
  echo "kill_resume: $kind: $cycles kill/resume cycles, $landed kills landed mid-run, $finished runs had finished," \
    "$torn torn last lines left by kills, $recovered torn lines recovered"
  # A kill that lands after the run ended tests nothing: most must land.
  [ "$landed" -ge $((cycles - 1)) ] || { echo "kill_resume: only $landed of $cycles kills landed mid-run"; exit 1; }
  echo -n "kill_resume: $kind killed+resumed == uninterrupted: "
  check_same "$dir/$kind.ref.jsonl" "$out"
}

ms() { date +%s%3N; }
for kind in compare sweep; do
  t0=$(ms)
  run "$kind" "$dir/$kind.ref.jsonl" >/dev/null
  t_ms=$(($(ms) - t0))
  total=$(wc -l <"$dir/$kind.ref.jsonl")
  echo "kill_resume: $kind uninterrupted: $total entries in $t_ms ms"
  [ "$total" -ge 30 ] || { echo "kill_resume: expected >= 30 entries"; exit 1; }
  kill_cycles "$kind" "$total"
done

# --- a file truncated in the middle of a line (what a crash inside write() leaves).
for kind in compare sweep; do
  out="$dir/$kind.torn.jsonl"
  /usr/bin/python3 - "$dir/$kind.ref.jsonl" "$out" <<'PY'
import sys
data = open(sys.argv[1], "rb").read()
lines = data.split(b"\n")
cut = sum(len(l) + 1 for l in lines[: len(lines) // 2]) + len(lines[len(lines) // 2]) // 2
open(sys.argv[2], "wb").write(data[:cut])  # half the entries, then half a line
PY
  run "$kind" "$out" >/dev/null 2>"$dir/torn_err.txt"
  grep -q "dropped an unreadable line" "$dir/torn_err.txt" || { cat "$dir/torn_err.txt"; exit 1; }
  grep -q "removed a torn last line" "$dir/torn_err.txt" || { cat "$dir/torn_err.txt"; exit 1; }
  echo "kill_resume: $kind torn file: the reader said: $(grep -m1 -o 'dropped an unreadable line.*' "$dir/torn_err.txt")"
  echo -n "kill_resume: $kind torn+resumed == uninterrupted: "
  check_same "$dir/$kind.ref.jsonl" "$out"
  # And the repaired file reads without a warning.
  run "$kind" "$out" >/dev/null 2>"$dir/torn_err2.txt"
  if grep -q "dropped" "$dir/torn_err2.txt"; then cat "$dir/torn_err2.txt"; exit 1; fi
done
echo "kill_resume: all checks passed"
