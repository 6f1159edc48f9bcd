#!/usr/bin/env bash
# Security of the control link, end to end through the CLI:
#  - `pneuma mpc` binds loopback unless --bind names another address; a
#    non-loopback --listen without it, or a contradiction, is refused (exit 2)
#  - a stranger flooding the controller with well-formed STATEs (and FAULTs)
#    while a rig runs gets no COMMAND, at most one FAULT 4 per second, and the
#    drops are counted; the rig's run is unaffected
#  - bad test-only options of mpc and relay are clear errors (exit 2)
# usage: control_link_test.sh PNEUMA
set -euo pipefail
PNEUMA=${1:?usage: control_link_test.sh PNEUMA}
DIR=$(mktemp -d /tmp/pneuma_link_XXXXXX)
trap 'rm -rf "$DIR"' EXIT
# Below the kernel's ephemeral range (32768+), where other tests' port-0 sockets land.
PORT=$((20000 + (RANDOM % 12000)))
fail() { echo "FAIL: $*"; exit 1; }

expect_refused() {  # expect_refused "message part" args...
  local want=$1; shift
  local rc=0
  "$PNEUMA" "$@" >/dev/null 2>"$DIR/err" || rc=$?
  [[ $rc == 2 ]] || fail "expected exit 2 from: $* (got $rc): $(cat "$DIR/err")"
  grep -qF -- "$want" "$DIR/err" || fail "expected '$want' from: $*; got: $(cat "$DIR/err")"
  echo "ok: refused: $*"
}

expect_refused "is not a loopback address; this end binds 127.0.0.1 unless --bind names another address" \
  mpc --listen "udp://0.0.0.0:$PORT" --problem chamber-sine
expect_refused "name different addresses" mpc --listen "udp://127.0.0.1:$PORT" --bind 10.1.2.3 --problem chamber-sine
expect_refused "--bind 'example.com': expected a dotted IPv4 address" \
  mpc --listen "udp://:$PORT" --bind example.com --problem chamber-sine
expect_refused "KIND must be throw or nan" mpc --listen "udp://:$PORT" --problem chamber-sine --inject-planner-faults boom@1+1
expect_refused "needs --controller mpc" \
  mpc --listen "udp://:$PORT" --problem chamber-sine --controller pidf --inject-planner-faults throw@1+1
expect_refused "loss + corrupt + reorder <= 1" relay --listen "udp://:$PORT" --to "udp://127.0.0.1:$((PORT + 1))" \
  --loss 0.6 --corrupt 0.6
expect_refused "a blackout needs faults-until" relay --listen "udp://:$PORT" --to "udp://127.0.0.1:$((PORT + 1))" \
  --blackout 1

# --bind names the address explicitly: accepted, and reported.
"$PNEUMA" mpc --listen "udp://:$PORT" --bind 0.0.0.0 --problem chamber-sine >/dev/null 2>"$DIR/any.err" &
MPC=$!
sleep 1
kill -TERM "$MPC"
wait "$MPC" || fail "mpc --bind 0.0.0.0 exited non-zero: $(cat "$DIR/any.err")"
grep -qF "listening on udp://0.0.0.0:$PORT" "$DIR/any.err" || fail "no 'listening on udp://0.0.0.0:$PORT': $(cat "$DIR/any.err")"
echo "ok: --bind 0.0.0.0 binds udp://0.0.0.0:$PORT"

# A stranger floods the controller during a run.
"$PNEUMA" mpc --listen "udp://127.0.0.1:$PORT" --problem chamber-sine --summary "$DIR/mpc.json" \
  >/dev/null 2>"$DIR/mpc.err" &
MPC=$!
sleep 0.3
"$PNEUMA" rig --controller "udp://127.0.0.1:$PORT" --n-act 1 --mode chamber --duration 3 --summary "$DIR/rig.json" \
  2>"$DIR/rig.err" &
RIG=$!
/usr/bin/python3 - "$PORT" "$DIR/stranger.json" <<'PY'
import json, socket, struct, sys, time, zlib
port, out = int(sys.argv[1]), sys.argv[2]
def seal(b):
    b = bytearray(b)
    struct.pack_into("<I", b, 28, zlib.crc32(bytes(b)) & 0xFFFFFFFF)
    return bytes(b)
def header(typ, seq, n_act, t_ns, payload_len):
    return struct.pack("<IHHIHHQII", 0x314D4E50, 1, typ, seq, n_act, 0, t_ns, payload_len, 0)
def state(seq):
    payload = struct.pack("<dd", 620e3, 101325) + struct.pack("<dddB", 2e5, 5e-6, 0.0, 1)
    return seal(header(1, seq, 1, seq * 5000000, len(payload)) + payload)
def fault(seq):
    reason = b"stranger"
    payload = struct.pack("<IH", 3, len(reason)) + reason
    return seal(header(4, seq, 1, 0, len(payload)) + payload)
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
s.setblocking(False)
time.sleep(0.7)  # the rig's run is open
got = {"command": 0, "fault": 0, "other": 0}
start = time.time()
for i in range(600):  # 2 s at 300 Hz: newer seqs than the rig's, each a valid datagram
    s.sendto(state(100000 + i) if i % 10 else fault(i), ("127.0.0.1", port))
    time.sleep(1 / 300)
    try:
        while True:
            d = s.recv(4096)
            typ = struct.unpack_from("<H", d, 6)[0] if len(d) >= 8 else 0
            got["command" if typ == 2 else "fault" if typ == 4 else "other"] += 1
    except BlockingIOError:
        pass
got["seconds"] = time.time() - start
json.dump(got, open(out, "w"))
PY
wait "$RIG" || fail "rig exited non-zero: $(cat "$DIR/rig.err")"
kill -TERM "$MPC"
wait "$MPC" || fail "mpc exited non-zero: $(cat "$DIR/mpc.err")"
/usr/bin/python3 - "$DIR" <<'PY'
import json, math, sys
d = sys.argv[1]
m, r, s = (json.load(open(f"{d}/{n}.json")) for n in ("mpc", "rig", "stranger"))
print(f"stranger: sent 540 STATEs + 60 FAULTs in {s['seconds']:.1f} s; got {s['command']} COMMANDs, {s['fault']} FAULTs")
print(f"mpc: other peer {m['drops']['other_peer']}, FAULTs from strangers {m['drops']['faults_other_peer']}, "
      f"FAULT 4 sent {m['faults']['sent']['4']} (held back {m['faults']['suppressed']}); faults received {m['faults_received']}")
print(f"rig: ticks {r['ticks']}, commands in time {r['commands_in_time']}, watchdog trips {r['watchdog_trips']}")
ok = True
def check(c, what):
    global ok
    print(("ok: " if c else "FAIL: ") + what)
    ok = ok and c
check(s["command"] == 0, "no COMMAND to the stranger")
check(s["fault"] <= math.ceil(s["seconds"]) + 1, "at most one FAULT 4 per second to the stranger")
check(m["drops"]["other_peer"] == 540, "every stranger STATE dropped and counted")
check(m["drops"]["faults_other_peer"] == 60 and m["faults_received"] == 0, "stranger FAULTs ignored and counted")
check(m["hellos"] == 1 and m["states"]["newer"] >= r["ticks"], "the run stayed the rig's")
check(r["commands_in_time"] >= 0.97 * r["ticks"] and r["watchdog_trips"] == 0, "the rig was served throughout")
sys.exit(0 if ok else 1)
PY
echo "control link: all checks hold"
