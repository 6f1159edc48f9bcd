#!/usr/bin/env bash
# Online adaptation through the CLI (docs/adaptation.md): `mpc --adapt` against
# the simulated rig with a valve unlike the planning model, its summary and
# adapt log; `sysid --from-adapt-log` saving the adapted constants; refusals;
# the adapt log streamed to LOG.partial, which a SIGKILL leaves holding whole rows.
set -euo pipefail
pneuma=$1
dir=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -rf "$dir"
}
trap cleanup EXIT
expect_usage_error() {  # exit 2 and a message naming $1
  local want=$1
  shift
  set +e
  "$pneuma" "$@" >"$dir/out.txt" 2>"$dir/err.txt"
  local rc=$?
  set -e
  if [ "$rc" -ne 2 ] || ! grep -q -- "$want" "$dir/err.txt"; then
    echo "expected exit 2 naming '$want' from: $*; got $rc:"; cat "$dir/err.txt"; exit 1
  fi
}
expect_usage_error "--adapt-log needs --adapt" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --adapt-log "$dir/a.csv"
expect_usage_error "--adapt needs --controller mpc" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --controller pidf --adapt
expect_usage_error "actuator 0 is planned with another model" mpc --listen udp://127.0.0.1:0 --problem joint-1dof --adapt
expect_usage_error "holds the Ipopt lock" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --solver ipopt-ms --adapt
expect_usage_error "--adapt-window must exceed" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --adapt --adapt-window 0.1

cat >"$dir/rig.yaml" <<'YAML'
mode: chamber
n_act: 1
valve: {a_max: 6.0e-7, u0: 0.45}
chamber: {a_seal: 1.0e-8}
YAML
port=$((20000 + RANDOM % 20000))
"$pneuma" mpc --listen "udp://127.0.0.1:$port" --problem chamber-random --duration 9 --rt-priority 0 \
  --adapt --adapt-every 2 --adapt-window 6 --adapt-log "$dir/adapt.csv" --summary "$dir/summary.json" \
  >"$dir/mpc.out" 2>"$dir/mpc.err" &
pids+=($!)
sleep 0.5
"$pneuma" rig --controller "udp://127.0.0.1:$port" --config "$dir/rig.yaml" --n-act 1 --mode chamber \
  --duration 10 --quiet 2>/dev/null || true
wait "${pids[0]}"
cat "$dir/mpc.err"
grep -q "^mpc: adapt: [1-9][0-9]* refits" "$dir/mpc.err"
head -1 "$dir/adapt.csv" | grep -q "^t_s,actuator,outcome,c2,"
test "$(wc -l <"$dir/adapt.csv")" -ge 2
/usr/bin/python3 - "$dir" <<'PY'
import json, sys
a = json.load(open(sys.argv[1] + "/summary.json"))["adaptation"]
assert a["refits"] >= 1 and a["samples"] > 1000 and a["samples_dropped"] == 0, a
assert a["swaps"] + a["rejections"] == a["refits"], a
assert len(a["final_constants"]) == 1, a
PY
# The adapted constants as a params file, which a problem file loads.
if grep -q ",accepted," "$dir/adapt.csv"; then
  "$pneuma" sysid --from-adapt-log "$dir/adapt.csv" --out "$dir/params.yaml" >/dev/null
  grep -q "^c7: " "$dir/params.yaml"
  printf 'problem: chamber-random\nmodel: {kind: parametric, params_file: params.yaml, volume_cm3: 5.0}\n' >"$dir/adapted.yaml"
  "$pneuma" mpc --print-config --problem "$dir/adapted.yaml" >/dev/null
fi
# A log of its own: the last accepted or reverted row wins; rejected and kept rows do not count.
h=$(head -1 "$dir/adapt.csv")
printf '%s\n%s\n%s\n%s\n' "$h" \
  '10,0,accepted,-0.03,15,1700,0,0,50,0.19,3.2,0.08,5,4,nan,nan,40,30,4000,1000,55,""' \
  '15,0,rejected,-0.03,15,1700,0,0,10,0.19,3.2,0.08,5,6,nan,nan,40,30,4000,1000,60,"not better"' \
  '20,0,kept,-0.03,15,1700,0,0,50,0.19,3.2,0.08,5,4,3,4,nan,nan,0,0,nan,"harder targets"' >"$dir/own.csv"
"$pneuma" sysid --from-adapt-log "$dir/own.csv" --out "$dir/own.yaml" --force >/dev/null
grep -q "^c7: 50$" "$dir/own.yaml"
expect_usage_error "actuator 3 has no accepted or reverted row" sysid --from-adapt-log "$dir/own.csv" --actuator 3 --out "$dir/x.yaml"
expect_usage_error "expected the adapt log header" sysid --from-adapt-log "$dir/rig.yaml" --out "$dir/x.yaml"
expect_usage_error "no identification logs" sysid --from-adapt-log "$dir/own.csv" some.csv --out "$dir/x.yaml"

# An existing adapt log is refused before the run (nothing listens, no .partial).
echo "an earlier run's log" >"$dir/old.csv"
expect_usage_error "old.csv exists; not overwriting it" mpc --listen udp://127.0.0.1:0 --problem chamber-random \
  --duration 1 --adapt --adapt-log "$dir/old.csv"
[ "$(cat "$dir/old.csv")" = "an earlier run's log" ] && [ ! -e "$dir/old.csv.partial" ] || { echo "old.csv touched"; exit 1; }
# The log streams while the run goes on: SIGKILL the controller once a row is
# in killed.csv.partial (the first turn comes 4 s into the run); what is left
# is the header and whole rows, each ending with its newline.
port=$((port + 1))
"$pneuma" mpc --listen "udp://127.0.0.1:$port" --problem chamber-random --duration 30 --rt-priority 0 \
  --adapt --adapt-every 1 --adapt-window 4 --adapt-log "$dir/killed.csv" >/dev/null 2>"$dir/killed.err" &
mpc_pid=$!
pids+=("$mpc_pid")
sleep 0.5
"$pneuma" rig --controller "udp://127.0.0.1:$port" --config "$dir/rig.yaml" --n-act 1 --mode chamber \
  --duration 30 --quiet >/dev/null 2>&1 &
rig_pid=$!
pids+=("$rig_pid")
for _ in $(seq 200); do  # up to 20 s; the row comes after about 4.5 s
  [ -f "$dir/killed.csv.partial" ] && [ "$(wc -l <"$dir/killed.csv.partial")" -ge 2 ] && break
  sleep 0.1
done
kill -KILL "$mpc_pid"
wait "$mpc_pid" 2>/dev/null || true
kill "$rig_pid" 2>/dev/null || true
[ ! -e "$dir/killed.csv" ] || { echo "killed.csv committed by a killed run"; exit 1; }
/usr/bin/python3 - "$dir/killed.csv.partial" "$dir/adapt.csv" <<'PY'
import sys
text = open(sys.argv[1]).read()
header = open(sys.argv[2]).readline()
assert text.startswith(header), text[:200]
assert text.endswith("\n"), "last row cut short: " + text[-200:]
rows = text.splitlines()[1:]
assert len(rows) >= 1, "no row in the partial log: " + text
for r in rows:
    fields = r.split(",", 21)
    assert len(fields) == 22 and fields[2] in ("accepted", "rejected", "reverted", "kept"), r
    assert fields[21].startswith('"') and fields[21].endswith('"'), r
print(f"adapt cli: SIGKILL left killed.csv.partial with the header and {len(rows)} whole row(s)")
PY
# sysid reads the partial log like the log; the same text cut short is refused, naming file and line.
lines=$(wc -l <"$dir/killed.csv.partial")
head -c -1 "$dir/killed.csv.partial" >"$dir/cut.csv.partial"
expect_usage_error "cut.csv.partial: line $lines: the last line has no newline" \
  sysid --from-adapt-log "$dir/cut.csv.partial" --out "$dir/x.yaml"
set +e
"$pneuma" sysid --from-adapt-log "$dir/killed.csv.partial" --out "$dir/killed.yaml" >/dev/null 2>"$dir/err.txt"
rc=$?
set -e
# 0 with an accepted or reverted row; else 2 and only "no accepted or reverted row": every row parsed.
[ "$rc" -eq 0 ] || { [ "$rc" -eq 2 ] && grep -q "has no accepted or reverted row" "$dir/err.txt"; } ||
  { echo "sysid on killed.csv.partial: $rc"; cat "$dir/err.txt"; exit 1; }
echo "adapt cli: mpc --adapt ran, logged and summarized; sysid saved the adapted constants; refusals exit 2; a killed run's log.partial holds whole rows"
