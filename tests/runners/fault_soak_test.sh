#!/usr/bin/env bash
# Fault-injection soak of the control loop (issue 8): `pneuma rig` and
# `pneuma mpc` as two processes over UDP on loopback, through `pneuma relay`
# injecting faults, for SOAK_SECONDS (default 60) of wall time:
#
#   0 ......... 2 s      clean start
#   2 s ... 0.7 T        relay faults: 10 % loss each way, 2 % duplicates,
#                        2 % reordering, 2 % corrupted datagrams (flipped byte,
#                        broken magic, truncation), 1 % STATE copies from a
#                        foreign address, a 60 ms delay spike of 30 ms (6 ticks,
#                        past the rig's 3-tick watchdog) every ~5 s, a 100 ms
#                        burst of bad sensor data every ~2 s (NaN, inf, <= 0,
#                        valid = 0, bad supply, out of range, bad valid byte)
#   0.2 T (+20 s ...)    the planner throws for 0.3 s, 6 s later returns NaN
#                        for 1 s (longer than the 0.5 s horizon: the policy
#                        runs out); repeated every 20 s inside the fault phase
#   0.3 T (1.5 s)        a stranger bursts HELLOs and STATEs at the controller
#                        (not through the relay): the run lease refuses the
#                        HELLOs (FAULT 5), the STATEs are dropped; no takeover
#   0.4 T                the rig is killed (SIGKILL) and a new one started
#   0.7 T - 0.3 s        blackout: every datagram lost, the rig vents
#   0.7 T ... T          no faults: tracking must recover
# then, ~5 s: an authenticated run (--key-file on both ends, PIDF) while an
# unauthenticated sender is ignored, and a controller restart on the same
# port that the rig picks up by itself (reconnect). Commanders (`pneuma
# command --key-file`) stream targets on the reference channel meanwhile
# (docs/reference-channel.md): an unauthenticated commander is never
# answered; a commander is killed and a new one, mixing bad REFERENCEs
# (NaN, out of range, dt = 0) into good ones, waits out the lease and is
# served, its bad ones refused (FAULT 4); the restarted controller takes the
# stream up again.
#
# Asserted: the controller never crashes (clean exit on SIGTERM); every valid
# STATE it received answered (relay's view) and <= 2 % later than the tick
# (controller's view); every COMMAND finite and within [-2, 2] V; every STATE
# made bad answered with the safe value on its bad actuators; the rig vents on
# its watchdog; tracking recovers within RECOVERY_BOUND_S after the faults
# stop; every fault injected shows up in the counters of the summaries.
#
# usage: fault_soak_test.sh PNEUMA   (env SOAK_SECONDS=600 for a longer run)
set -euo pipefail
PNEUMA=${1:?usage: fault_soak_test.sh PNEUMA}
T=${SOAK_SECONDS:-55}  # + ~5 s for the authenticated run and the controller restart
RECOVERY_BOUND_S=${RECOVERY_BOUND_S:-2}
SEED=${SOAK_SEED:-7}
DIR=$(mktemp -d /tmp/pneuma_soak_XXXXXX)
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  if [[ "${KEEP_SOAK_DIR:-0}" != 1 ]]; then rm -rf "$DIR"; else echo "soak: kept $DIR"; fi
}
trap cleanup EXIT

awk_t() { awk -v t="$T" "BEGIN { printf \"%.3f\", $1 }"; }
FAULTS_UNTIL=$(awk_t "0.7 * t")
KILL_AT=$(awk_t "0.4 * t")
STRANGER_AT=$(awk_t "0.3 * t")
RIG2_S=$(awk_t "0.6 * t")
# Planner faults: from 0.2 T every 20 s a 0.3 s throw and, 2 s later, a 1 s
# NaN (longer than the 0.5 s horizon), while inside the fault phase, and
# never within 2 s of the rig's kill or its second source: a restarted run
# answers safe until its first plan, which would hide the NaN window's
# past-horizon replies (SOAK_SECONDS=30 put the kill inside it).
PLANNER_FAULTS=$(awk -v t="$T" -v kill="$KILL_AT" -v rig2="$RIG2_S" 'BEGIN { sep = ""
  for (s = 0.2 * t; s + 3 < 0.7 * t - 1; s += 20) {
    if ((kill > s - 2 && kill < s + 5) || (rig2 > s - 2 && rig2 < s + 5)) continue
    printf "%sthrow@%.3f+0.3,nan@%.3f+1", sep, s, s + 2; sep = "," } }')
[ -n "$PLANNER_FAULTS" ] || { echo "soak: SOAK_SECONDS=$T leaves no room for the planner faults (>= 30)"; exit 1; }

# Below the kernel's ephemeral range (32768+), where other tests' port-0 sockets land.
BASE=$((20000 + (RANDOM % 12000)))
MPC_PORT=$BASE
RELAY_PORT=$((BASE + 1))

# Four independent chambers (the hand-40 problem cut to 4 actuators): cheap
# enough for a loaded 2-core machine, and more than one actuator per message.
cat > "$DIR/hand4.yaml" <<EOF
problem: hand-40
hand: {n_act: 4, seed: 4}
EOF

start=$(date +%s.%N)
"$PNEUMA" mpc --listen "udp://127.0.0.1:$MPC_PORT" --problem "$DIR/hand4.yaml" --rate 200 \
  --summary "$DIR/mpc.json" --log "$DIR/mpc.jsonl" \
  --inject-planner-faults "$PLANNER_FAULTS" >/dev/null 2>"$DIR/mpc.err" &
MPC=$!
PIDS+=("$MPC")
"$PNEUMA" relay --listen "udp://127.0.0.1:$RELAY_PORT" --to "udp://127.0.0.1:$MPC_PORT" --rate 200 \
  --loss 0.1 --duplicate 0.02 --reorder 0.02 --corrupt 0.02 --foreign 0.01 \
  --spike-every 5 --spike-length 0.06 --spike-delay 0.03 --sensor-every 2 --sensor-length 0.1 \
  --faults-from 2 --faults-until "$FAULTS_UNTIL" --blackout 0.3 --seed "$SEED" --u-min -2 --u-max 2 --u-safe -1 \
  --summary "$DIR/relay.json" 2>"$DIR/relay.err" &
RELAY=$!
PIDS+=("$RELAY")
sleep 0.3
RIG=(--controller "udp://127.0.0.1:$RELAY_PORT" --n-act 4 --mode chamber --rate 200)
"$PNEUMA" rig "${RIG[@]}" --seed 1 2>"$DIR/rig1.err" &
RIG1=$!
PIDS+=("$RIG1")

# A stranger during the live run: HELLOs and forged STATEs straight at the
# controller. Both must change nothing (no HELLO reply, no COMMAND).
stranger() {  # stranger PORT OUT [KEYED]: 1.5 s at ~300 datagrams/s, every 3rd a HELLO
  /usr/bin/python3 - "$@" <<'PY'
import json, socket, struct, sys, time, zlib
port, out = int(sys.argv[1]), sys.argv[2]
def seal(b):
    b = bytearray(b)
    struct.pack_into("<I", b, 28, zlib.crc32(bytes(b)) & 0xFFFFFFFF)
    return bytes(b)
def header(typ, seq, n_act, t_ns, payload_len):
    return struct.pack("<IHHIHHQII", 0x314D4E50, 1, typ, seq, n_act, 0, t_ns, payload_len, 0)
def hello(seq, n_act):
    return seal(header(3, seq, n_act, 10**15 + seq, 8) + struct.pack("<d", 200.0))
def state(seq, n_act):
    payload = struct.pack("<dd", 620e3, 101325) + struct.pack("<dddB", 4.2e5, 5e-6, 0.0, 1) * n_act
    return seal(header(1, seq, n_act, 10**15 + seq, len(payload)) + payload)
n_act = int(sys.argv[3]) if len(sys.argv) > 3 else 4
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
s.setblocking(False)
got = {"sent_hello": 0, "sent_state": 0, "command": 0, "hello": 0, "fault5": 0, "other": 0}
t_end = time.time() + 1.5  # 1.5 s of wall time, however fast the loop runs
for i in range(450):
    if time.time() > t_end: break
    if i % 3 == 0:
        s.sendto(hello(i, n_act), ("127.0.0.1", port)); got["sent_hello"] += 1
    else:
        s.sendto(state(50000 + i, n_act), ("127.0.0.1", port)); got["sent_state"] += 1
    time.sleep(1 / 300)
    try:
        while True:
            d = s.recv(4096)
            typ = struct.unpack_from("<H", d, 6)[0] if len(d) >= 8 else 0
            code = struct.unpack_from("<I", d, 32)[0] if typ == 4 and len(d) >= 36 else 0
            k = "command" if typ == 2 else "hello" if typ == 3 else "fault5" if code == 5 else "other"
            got[k] += 1
    except BlockingIOError:
        pass
json.dump(got, open(out, "w"))
PY
}
sleep "$STRANGER_AT"
stranger "$MPC_PORT" "$DIR/stranger.json"
echo "soak: stranger burst (HELLOs + STATEs) at $(awk -v s="$start" -v n="$(date +%s.%N)" 'BEGIN{printf "%.1f", n-s}') s"
sleep "$(awk -v a="$KILL_AT" -v b="$STRANGER_AT" 'BEGIN { d = a - b - 1.5; printf "%.3f", (d > 0 ? d : 0) }')"
kill -0 "$MPC" || { echo "FAIL: the controller died"; cat "$DIR/mpc.err"; exit 1; }
{ kill -9 "$RIG1"; wait "$RIG1"; } 2>/dev/null || true
echo "soak: rig killed (SIGKILL) at $(awk -v s="$start" -v n="$(date +%s.%N)" 'BEGIN{printf "%.1f", n-s}') s, restarting"
"$PNEUMA" rig "${RIG[@]}" --seed 2 --duration "$RIG2_S" --summary "$DIR/rig2.json" 2>"$DIR/rig2.err" &
RIG2=$!
PIDS+=("$RIG2")
rc=0
wait "$RIG2" || rc=$?
[[ $rc == 0 ]] || { echo "FAIL: the restarted rig exited $rc"; cat "$DIR/rig2.err"; exit 1; }

# The relay first (it flushes what it holds to a live controller), then the controller.
kill -TERM "$RELAY"
wait "$RELAY" || { echo "FAIL: relay exited non-zero"; cat "$DIR/relay.err"; exit 1; }
sleep 0.2
kill -0 "$MPC" || { echo "FAIL: the controller died"; cat "$DIR/mpc.err"; exit 1; }
kill -TERM "$MPC"
rc=0
wait "$MPC" || rc=$?
[[ $rc == 0 ]] || { echo "FAIL: the controller exited $rc on SIGTERM"; cat "$DIR/mpc.err"; exit 1; }
echo "soak: $(awk -v s="$start" -v n="$(date +%s.%N)" 'BEGIN{printf "%.1f", n-s}') s wall, T = $T s"

# Authenticated run + controller restart (5 s, PIDF: cheap). The rig and
# both controllers share a key file; an unauthenticated stranger (the same
# bursts, no tag) is ignored; the first controller stops (SIGTERM: all-safe
# COMMAND, FAULT 6) and a second starts on the same port: the real-time rig
# reconnects by itself.
AUTH_PORT=$((BASE + 2))
REF_PORT=$((BASE + 3))
SRC=$(cd "$(dirname "$0")/../.." && pwd)
head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n' > "$DIR/link.key"
chmod 600 "$DIR/link.key"
KEYED=(--listen "udp://127.0.0.1:$AUTH_PORT" --problem "$DIR/hand4.yaml" --controller pidf --key-file "$DIR/link.key"
       --reference "udp://127.0.0.1:$REF_PORT")
"$PNEUMA" mpc "${KEYED[@]}" --summary "$DIR/auth1.json" >/dev/null 2>"$DIR/auth1.err" &
AUTH1=$!
PIDS+=("$AUTH1")
sleep 0.3
"$PNEUMA" rig --controller "udp://127.0.0.1:$AUTH_PORT" --n-act 4 --mode chamber --rate 200 --duration 9 \
  --key-file "$DIR/link.key" --summary "$DIR/auth_rig.json" 2>"$DIR/auth_rig.err" &
AUTH_RIG=$!
PIDS+=("$AUTH_RIG")
commander() {  # commander DURATION SUMMARY: the keyed `pneuma command` (exec: $! is its pid), steps on 4 channels
  exec "$PNEUMA" command --to "udp://127.0.0.1:$REF_PORT" --n-act 4 --generator step --low 2e5 --high 5e5 --period 0.5 \
    --rate 20 --duration "$1" --key-file "$DIR/link.key" --summary "$2" >/dev/null 2>"$2.err"
}
commander 30 "$DIR/commander_killed.json" &
COMMANDER=$!
PIDS+=("$COMMANDER")
sleep 0.2
# A commander without the key (runners/python/pneuma/wire.py): never answered.
/usr/bin/python3 - "$SRC/runners/python/pneuma/wire.py" "$REF_PORT" "$DIR/unkeyed_commander.json" <<'PY'
import importlib.util, json, sys
spec = importlib.util.spec_from_file_location("wire", sys.argv[1])
wire = importlib.util.module_from_spec(spec); sys.modules["wire"] = wire; spec.loader.exec_module(wire)
got = {"sent": 0, "answered": 0}
with wire.Commander(f"udp://127.0.0.1:{sys.argv[2]}", n_act=4, timeout=0.02) as c:
    for i in range(20):
        got["sent"] += 1
        try:
            c.send_pressure([3e5] * 4)
            got["answered"] += 1
        except (TimeoutError, wire.CommanderError):
            pass
json.dump(got, open(sys.argv[3], "w"))
PY
stranger "$AUTH_PORT" "$DIR/auth_stranger.json"
# A commander restart: the first one dies (SIGKILL, no goodbye) and a new
# keyed one streams a mix of good and bad REFERENCEs (every third bad: NaN,
# 3 MPa, a negative pressure, dt = 0) for 2.5 s. Until the dead one's lease
# lapses (1 s) everything is FAULT 5; then the good ones are acknowledged
# and the bad ones refused with a FAULT 4 reason, never applied.
kill -KILL "$COMMANDER"
wait "$COMMANDER" 2>/dev/null || true
/usr/bin/python3 - "$SRC/runners/python/pneuma/wire.py" "$REF_PORT" "$DIR/link.key" "$DIR/bad_commander.json" <<'PY'
import importlib.util, json, math, sys, time
spec = importlib.util.spec_from_file_location("wire", sys.argv[1])
wire = importlib.util.module_from_spec(spec); sys.modules["wire"] = wire; spec.loader.exec_module(wire)
bad = [([math.nan] * 4, 0.01), ([3e6] * 4, 0.01), ([-1e5] * 4, 0.01), ([3e5] * 8, 0.0)]
got = {"busy": 0, "good_sent": 0, "good_acked": 0, "bad_sent_after_lease": 0, "bad_refused": 0, "bad_acked": 0,
       "other": 0, "reasons": []}
leased = False
t_end = time.time() + 2.5
with wire.Commander(f"udp://127.0.0.1:{sys.argv[2]}", n_act=4, key_file=sys.argv[3], timeout=0.5) as c:
    i = 0
    while time.time() < t_end:
        is_bad = leased and i % 3 == 2
        values, dt = bad[(i // 3) % len(bad)] if is_bad else ([3e5 + 1e4 * (i % 5)] * 4, 0.01)
        got["bad_sent_after_lease" if is_bad else "good_sent"] += 1
        try:
            c.send_pressure(values, dt=dt)
            got["bad_acked" if is_bad else "good_acked"] += 1
            leased = True
        except wire.CommanderError as e:
            if e.fault.code == 5:
                got["busy"] += 1
            elif e.fault.code == 4 and is_bad:
                got["bad_refused"] += 1
                if e.fault.reason not in got["reasons"]: got["reasons"].append(e.fault.reason)
            else:
                got["other"] += 1
        except TimeoutError:
            got["other"] += 1
        i += 1
        time.sleep(0.05)
json.dump(got, open(sys.argv[4], "w"))
PY
sleep 1.2  # the bad commander's lease lapses
commander 3 "$DIR/commander.json" &
COMMANDER=$!
PIDS+=("$COMMANDER")
sleep 0.8
kill -TERM "$AUTH1"
wait "$AUTH1" || { echo "FAIL: the keyed controller exited non-zero"; cat "$DIR/auth1.err"; exit 1; }
"$PNEUMA" mpc "${KEYED[@]}" --summary "$DIR/auth2.json" >/dev/null 2>"$DIR/auth2.err" &
AUTH2=$!
PIDS+=("$AUTH2")
rc=0
wait "$AUTH_RIG" || rc=$?
[[ $rc == 0 ]] || { echo "FAIL: the keyed rig exited $rc"; cat "$DIR/auth_rig.err"; exit 1; }
rc=0
wait "$COMMANDER" || rc=$?
[[ $rc == 0 ]] || { echo "FAIL: the commander exited $rc"; cat "$DIR/commander.json.err"; exit 1; }
kill -TERM "$AUTH2"
wait "$AUTH2" || { echo "FAIL: the restarted keyed controller exited non-zero"; cat "$DIR/auth2.err"; exit 1; }
echo "soak: authenticated run with a controller restart done, $(awk -v s="$start" -v n="$(date +%s.%N)" 'BEGIN{printf "%.1f", n-s}') s wall"

/usr/bin/python3 - "$DIR" "$RECOVERY_BOUND_S" <<'PY'
import json, math, sys
d, recovery_bound = sys.argv[1], float(sys.argv[2])
mpc = json.load(open(f"{d}/mpc.json"))
relay = json.load(open(f"{d}/relay.json"))
rig = json.load(open(f"{d}/rig2.json"))
stranger = json.load(open(f"{d}/stranger.json"))
auth1, auth2 = json.load(open(f"{d}/auth1.json")), json.load(open(f"{d}/auth2.json"))
auth_rig, auth_stranger = json.load(open(f"{d}/auth_rig.json")), json.load(open(f"{d}/auth_stranger.json"))
failures = []
def check(ok, what):
    print(("  ok   " if ok else "  FAIL ") + what)
    if not ok: failures.append(what)

up, down, sensor = relay["up"], relay["down"], relay["sensor"]
corrupt_up = up["flipped"] + up["bad_magic"] + up["truncated"]
corrupt_down = down["flipped"] + down["bad_magic"] + down["truncated"]
print("faults injected by the relay:")
print(f"  up (rig->mpc):   received {up['received']}, lost {up['lost']}, duplicated {up['duplicated']}, "
      f"reordered {up['reordered']}, delayed {up['delayed']}, corrupted {corrupt_up} "
      f"(flipped {up['flipped']}, bad magic {up['bad_magic']}, truncated {up['truncated']})")
print(f"  down (mpc->rig): received {down['received']}, lost {down['lost']}, duplicated {down['duplicated']}, "
      f"reordered {down['reordered']}, delayed {down['delayed']}, corrupted {corrupt_down}")
print(f"  delay spikes {relay['spikes']}, sensor bursts {relay['sensor_bursts']}: "
      + ", ".join(f"{k} {v}" for k, v in sensor.items()))
print(f"  foreign STATE copies {relay['foreign_sent']}; rig sources {relay['driver_sources']} (1 kill + restart)")
pf = mpc.get("planner_faults_injected", [])
print(f"  planner faults: " + ", ".join(f"{w['kind']} {w['length_s']} s" for w in pf))

drops = mpc["drops"]
malformed = sum(drops["malformed"].values())
print("counted by the controller:")
print(f"  states answered {mpc['states_answered']} (newer {mpc['states']['newer']}, duplicate "
      f"{mpc['states']['duplicate']}, older {mpc['states']['older']}), late {mpc['late_replies']}, "
      f"reply latency p50/p99/max {mpc['reply_us_p50']:.0f}/{mpc['reply_us_p99']:.0f}/{mpc['reply_us_max']:.0f} us")
print(f"  dropped {mpc['dropped']}: malformed {malformed} {dict((k, v) for k, v in drops['malformed'].items() if v)}, "
      f"other peer {drops['other_peer']}, no run {drops['no_run']}, wrong n_act {drops['wrong_n_act']}, "
      f"FAULTs from strangers {drops['faults_other_peer']}")
print(f"  hellos {mpc['hellos']}, bad-sensor episodes {mpc['bad_sensor_episodes']} ({mpc['bad_sensor_replies']} "
      f"replies vented), planner failures {mpc['planner_failures']} in {mpc['planner_failure_episodes']} episodes, "
      f"past-horizon replies {mpc['past_horizon_replies']}, safe replies {mpc['safe_replies']}")
print(f"  FAULTs sent {mpc['faults']['sent']} (rate limit held back {mpc['faults']['suppressed']}), "
      f"received {mpc['faults']['received']}")
print("counted by the restarted rig:")
print(f"  ticks {rig['ticks']}, commands in time {rig['commands_in_time']}, missed {rig['missed_ticks']}, "
      f"late {rig['late_commands']}, duplicate {rig['duplicate_commands']}, decode errors {rig['decode_errors']}, "
      f"watchdog trips {rig['watchdog_trips']} (FAULT 3 sent {rig['watchdog_faults_sent']}, rate limit held back "
      f"{rig['watchdog_faults_suppressed']}), vented ticks {rig['vented_ticks']}")
print("the relay's view of the controller:")
print(f"  valid STATEs forwarded {relay['states_tracked']}, answered {relay['states_answered']}, unanswered "
      f"{relay['states_unanswered']}, pending at the end {relay['states_pending']}, of the old run after the restart "
      f"{relay['states_orphaned']}; relay round trip p50/p99/max {relay['reply_us']['p50']:.0f}/"
      f"{relay['reply_us']['p99']:.0f}/{relay['reply_us']['max']:.0f} us, later than a tick {relay['replies_late']}")
print(f"  commands checked {relay['commands_checked']}, out of [-2, 2] V {relay['commands_out_of_bounds']}, "
      f"u seen {relay['u_seen']}; bad-sensor replies checked {relay['sensor_replies_checked']}, safe "
      f"{relay['sensor_replies_safe']}")

print("assertions:")
# Never crashed (the shell checked the exits); answered every valid STATE in time.
check(relay["states_unanswered"] == 0, "every valid STATE the controller received was answered")
check(relay["states_answered"] >= 0.9 * relay["states_tracked"] and relay["states_tracked"] > 1000,
      "the relay tracked the run")
# In time: the controller's reply (receipt to send) within the tick, 5 ms, the
# protocol's deadline. Loose bound: the 2-core CI machine runs other tests
# beside this one and may not schedule the controller in time; the strict
# latency figures are the benchmark's.
late_frac = mpc["late_replies"] / max(1, mpc["states_answered"])
check(late_frac <= 0.02, f"replies later than a tick {100 * late_frac:.2f} % <= 2 %")
check(relay["malformed_from_controller"] == 0, "every controller datagram well formed (every u finite)")
check(relay["commands_out_of_bounds"] == 0 and relay["commands_checked"] > 1000, "every command within [-2, 2] V")
check(relay["foreign_commands"] == 0, "no COMMAND to the foreign address")
check(relay["sensor_replies_checked"] > 0 and relay["sensor_replies_safe"] == relay["sensor_replies_checked"],
      "every STATE made bad answered with the safe value on its bad actuators")
# The rig vents on its watchdog.
check(rig["watchdog_trips"] >= 1 and rig["vented_ticks"] >= rig["watchdog_trips"], "the rig vents on watchdog")
check(rig["watchdog_faults_sent"] + rig["watchdog_faults_suppressed"] == rig["watchdog_trips"],
      "every watchdog trip counted (FAULT 3 sent or rate-limited)")
# Every fault counted.
check(malformed == corrupt_up + sensor["valid_byte"], f"corrupted datagrams: controller counted {malformed} = "
      f"relay corrupted {corrupt_up} + sealed bad valid bytes {sensor['valid_byte']}")
check(0 < rig["decode_errors"] <= corrupt_down, "corrupted COMMANDs counted by the rig")
check(relay["foreign_sent"] + stranger["sent_state"] <= drops["other_peer"]
      <= relay["foreign_sent"] + stranger["sent_state"] + relay["states_orphaned"],
      "foreign and stranger STATEs dropped and counted as other peer")
# The run lease: the stranger's burst changed nothing.
print(f"stranger during the live run: sent {stranger['sent_hello']} HELLOs + {stranger['sent_state']} STATEs; got "
      f"{stranger['command']} COMMANDs, {stranger['hello']} HELLO replies, {stranger['fault5']} FAULT 5; "
      f"controller hellos_busy {mpc['hellos_busy']}")
check(stranger["command"] == 0 and stranger["hello"] == 0, "no takeover: no COMMAND, no HELLO reply to the stranger")
# >=: every stranger HELLO is refused; under load one more HELLO from another
# source than the run's peer was seen refused as busy as well (2026-12-20,
# 145 for 144), which is the rule working, not a takeover.
check(mpc["hellos_busy"] >= stranger["sent_hello"] and stranger["fault5"] >= 1,
      "every stranger HELLO refused as busy (FAULT 5, rate-limited)")
check(mpc["faults"]["sent"]["5"] <= 3, "FAULT 5 at most once per second")
check(mpc["states"]["duplicate"] > 0 and mpc["states"]["older"] > 0, "duplicate and older STATEs counted")
check(mpc["hellos"] >= 2, "the restarted rig opened a new run with HELLO")
bad_kinds = sum(v for k, v in sensor.items() if k not in ("out_of_range", "valid_byte"))
check(bad_kinds > 0 and mpc["bad_sensor_episodes"] > 0 and mpc["bad_sensor_replies"] >= relay["sensor_replies_checked"],
      "bad sensor data counted (episodes, vented replies)")
check(mpc["faults"]["sent"]["1"] >= 1, "FAULT 1 sent")
check(len(pf) >= 2 and all(w["began_mono_ns"] > 0 and w["ended_mono_ns"] > 0 for w in pf), "planner faults played")
check(mpc["planner_failure_episodes"] >= len(pf) and mpc["planner_failures"] >= len(pf), "planner failures counted")
check(mpc["faults"]["sent"]["2"] >= 1, "FAULT 2 sent")
check(mpc["past_horizon_replies"] > 0, "the policy ran out during the 1 s NaN window: safe, flagged")
check(up["lost"] > 0 and down["lost"] > 0 and up["reordered"] > 0 and up["delayed"] > 0 and relay["spikes"] > 0,
      "loss, reordering and delay spikes injected")

# Recovery. The fault phase ends with a 0.3 s blackout (every datagram lost:
# the rig's watchdog vents every valve), so recovery starts from a known
# upset. Per tick the RMS over actuators of p_des - p; sliding 0.1 s windows
# (a vented chamber refills in about that long). The yardstick is the 90th
# percentile of the windows in the second half of the clean phase: tracking
# quality itself varies with the references' steps and the compressor's sag
# cycles (0.1 s windows of a settled run span 2-25 kPa), so "recovered" is
# the first window that tracks as well as 9 in 10 settled windows (a window
# ends 0.1 s after it starts: the figure is conservative). The median of
# 0.5 s windows, used before, moved with that variation and put "recovered"
# anywhere from 0.5 to 2.4 s on runs whose chambers had refilled in 0.15 s.
# After that, no reply may be safe-flagged or past its horizon, and the clean
# phase's RMSE must stay below 30 kPa: without any fault the same stretch of
# plant time tracks with 10.8 kPa; the shared compressor's sag cycles (all
# actuators at once, commands at their bounds) and the load make it vary
# between runs (8-20 kPa measured); a controller that had not recovered
# (venting, stale policy) is off by 100-400 kPa.
until = relay["faults_until_mono_ns"]
rows = []
for line in open(f"{d}/mpc.jsonl"):
    r = json.loads(line)
    if r["mono_ns"] < until: continue
    e = [(pd - p) if pd is not None and p is not None else 1e3 for pd, p in zip(r["pdes_kPa"], r["p_kPa"])]
    rows.append(((r["mono_ns"] - until) * 1e-9, sum(x * x for x in e) / len(e), r["flags"]))
check(len(rows) > 1000, f"{len(rows)} ticks after the faults stopped")
if len(rows) > 1000:
    W = 20
    windows = [(rows[i + W - 1][0], math.sqrt(sum(r[1] for r in rows[i:i + W]) / W)) for i in range(len(rows) - W)]
    second_half = sorted(w for t, w in windows if t >= rows[-1][0] / 2)
    bound = second_half[int(0.9 * (len(second_half) - 1))]
    recovered_at = next((t for t, w in windows if w <= bound), float("inf"))
    clean = [r[1] for r in rows if r[0] >= recovered_at]
    clean_rmse = math.sqrt(sum(clean) / max(1, len(clean)))
    flagged = sum(1 for r in rows if r[0] > recovered_at and r[2] & 3)
    print(f"recovery: first 0.1 s after the faults {windows[0][1]:.2f} kPa RMSE (blackout: "
          f"{up['blackout']} + {down['blackout']} datagrams lost), settled 0.1 s windows p50/p90 "
          f"{second_half[len(second_half) // 2]:.2f}/{bound:.2f} kPa; back within p90 {recovered_at:.2f} s after "
          f"the faults stopped; clean-phase RMSE {clean_rmse:.2f} kPa")
    check(up["blackout"] > 0 and down["blackout"] >= 0, "the final blackout happened")
    check(recovered_at <= recovery_bound, f"tracking recovered within {recovery_bound} s ({recovered_at:.2f} s)")
    check(flagged == 0, f"no safe or past-horizon reply after the recovery ({flagged})")
    check(clean_rmse < 30.0, f"tracking after the recovery {clean_rmse:.2f} kPa RMSE < 30 kPa")
# Authenticated run with a controller restart.
print(f"authenticated run: stranger sent {auth_stranger['sent_hello'] + auth_stranger['sent_state']} untagged "
      f"datagrams, got {sum(auth_stranger[k] for k in ('command', 'hello', 'fault5', 'other'))} replies; controller "
      f"unauthenticated {auth1['unauthenticated']}; rig reconnects {auth_rig['reconnects']}, commands in time "
      f"{auth_rig['commands_in_time']} of {auth_rig['ticks']} ticks; restarted controller answered "
      f"{auth2['states_answered']}")
check(auth1["unauthenticated"] + auth2["unauthenticated"] >= auth_stranger["sent_hello"] + auth_stranger["sent_state"]
      and sum(auth_stranger[k] for k in ("command", "hello", "fault5", "other")) == 0,
      "unauthenticated datagrams dropped, counted and never answered")
check(auth1["hellos"] == 1 and auth1["faults"]["sent"]["6"] == 1, "the keyed run opened once; SIGTERM sent FAULT 6")
check(auth_rig["reconnects"] >= 1 and auth2["hellos"] == 1 and auth2["states_answered"] > 100,
      "the rig reconnected by itself to the restarted controller")
check(auth_rig["unauthenticated"] == 0, "every controller datagram authentic")
# The commander on the reference channel, through the controller restart.
commander = json.load(open(f"{d}/commander.json"))
unkeyed = json.load(open(f"{d}/unkeyed_commander.json"))
ref1, ref2 = auth1["reference"], auth2["reference"]
print(f"commander: sent {commander['sent']}, acknowledged {commander['acked']}, FAULT 6 {commander['faults']['6']}; "
      f"controllers accepted {ref1['accepted']} + {ref2['accepted']}, unauthenticated {ref1['unauthenticated']} + "
      f"{ref2['unauthenticated']}; unkeyed commander answered {unkeyed['answered']} of {unkeyed['sent']}")
check(commander["acked"] >= 20 and commander["faults"]["4"] == 0 and commander["faults"]["5"] == 0,
      "the keyed commander's REFERENCEs acknowledged, none refused")
check(ref1["accepted"] > 0 and ref2["accepted"] > 0 and commander["faults"]["6"] >= 1,
      "the restarted controller took the stream up again (FAULT 6 from the first)")
bad_cmd = json.load(open(f"{d}/bad_commander.json"))
print(f"commander restart: the dead commander's lease held {bad_cmd['busy']} REFERENCEs off (FAULT 5); then good "
      f"{bad_cmd['good_acked']} acknowledged, bad {bad_cmd['bad_refused']} of {bad_cmd['bad_sent_after_lease']} refused "
      f"(FAULT 4: {'; '.join(bad_cmd['reasons'])}), bad acknowledged {bad_cmd['bad_acked']}, other {bad_cmd['other']}")
check(bad_cmd["busy"] >= 1 and bad_cmd["good_acked"] >= 10, "after a commander restart the new commander waits out the lease, then is served")
check(bad_cmd["bad_sent_after_lease"] >= 5 and bad_cmd["bad_refused"] == bad_cmd["bad_sent_after_lease"]
      and bad_cmd["bad_acked"] == 0 and bad_cmd["other"] == 0 and len(bad_cmd["reasons"]) >= 3,
      "every bad REFERENCE refused with a FAULT 4 reason, none applied, the good ones between them acknowledged")
check(ref1["refused"] >= bad_cmd["bad_refused"], "the controller counted the refused REFERENCEs")
check(unkeyed["answered"] == 0 and ref1["unauthenticated"] + ref2["unauthenticated"] >= unkeyed["sent"],
      "an unauthenticated commander is dropped, counted and never answered")
if failures:
    print(f"soak: {len(failures)} assertion(s) failed")
    sys.exit(1)
print("soak: all assertions hold")
PY
