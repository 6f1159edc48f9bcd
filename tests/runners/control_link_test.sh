#!/usr/bin/env bash
# Security of the control link, end to end through the CLI:
#  - `pneuma mpc` binds loopback unless --bind names another address; a
#    non-loopback --listen without it, or a contradiction, is refused (exit 2)
#  - a stranger flooding the controller with well-formed STATEs, FAULTs and
#    HELLOs while a rig runs gets no COMMAND and no run (the run lease), at
#    most one FAULT 4 and one FAULT 5 per second, and the drops are counted;
#    the rig's run is unaffected
#  - --key-file: a group-readable key file is refused naming its mode; a
#    non-loopback --bind without a key warns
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
def hello(seq):
    return seal(header(3, seq, 1, 10**12, 8) + struct.pack("<d", 200.0))
def fault(seq):
    reason = b"stranger"
    payload = struct.pack("<IH", 3, len(reason)) + reason
    return seal(header(4, seq, 1, 0, len(payload)) + payload)
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
s.setblocking(False)
# Wait until the rig's run is open: a STATE from here is then dropped as
# "other than the run's peer" (before any run: "STATE before HELLO"). A HELLO
# sent before the run opened would legitimately take it.
probes = 0
deadline = time.time() + 20
while time.time() < deadline:
    s.sendto(state(1), ("127.0.0.1", port)); probes += 1
    time.sleep(0.05)
    try:
        d = s.recv(4096)
        if b"other than the run's peer" in d: break
    except BlockingIOError:
        pass
got = {"command": 0, "hello": 0, "fault4": 0, "fault5": 0, "other": 0, "probes": probes}
start = time.time()
for i in range(600):  # 2 s at 300 Hz: newer seqs than the rig's, each a valid datagram
    s.sendto(fault(i) if i % 10 == 0 else hello(i) if i % 10 == 5 else state(100000 + i), ("127.0.0.1", port))
    time.sleep(1 / 300)
    try:
        while True:
            d = s.recv(4096)
            typ = struct.unpack_from("<H", d, 6)[0] if len(d) >= 8 else 0
            kind = "command" if typ == 2 else "hello" if typ == 3 else "other"
            if typ == 4 and len(d) >= 36:
                kind = "fault%d" % struct.unpack_from("<I", d, 32)[0]
            got[kind] = got.get(kind, 0) + 1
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
print(f"stranger: sent 480 STATEs + 60 HELLOs + 60 FAULTs in {s['seconds']:.1f} s; got {s['command']} COMMANDs, "
      f"{s['hello']} HELLO replies, {s['fault4']} FAULT 4, {s['fault5']} FAULT 5")
print(f"mpc: other peer {m['drops']['other_peer']}, FAULTs from strangers {m['drops']['faults_other_peer']}, "
      f"FAULT 4 sent {m['faults']['sent']['4']} (held back {m['faults']['suppressed']}); faults received {m['faults_received']}")
print(f"rig: ticks {r['ticks']}, commands in time {r['commands_in_time']}, watchdog trips {r['watchdog_trips']}")
ok = True
def check(c, what):
    global ok
    print(("ok: " if c else "FAIL: ") + what)
    ok = ok and c
# The run lease protects a live run only: a rig the machine did not
# schedule for longer than the 0.25 s lease lost its run legitimately (a
# loaded CI box); the lease checks then say so instead of failing.
gap_ms = r["jitter_us"]["max"] / 1e3
starved = gap_ms > 200
if starved:
    print(f"note: the rig's STATEs were up to {gap_ms:.0f} ms late (lease 250 ms): the run could lapse; "
          "the takeover and service checks are reported, not asserted")
def lease_check(c, what):
    if starved:
        print(("ok: " if c else "skipped (rig starved): ") + what)
    else:
        check(c, what)
lease_check(s["command"] == 0 and s["hello"] == 0, "no COMMAND and no HELLO reply to the stranger: no takeover")
check(s["fault4"] <= math.ceil(s["seconds"]) + 1, "at most one FAULT 4 per second to the stranger")
check(1 <= s["fault5"] <= math.ceil(s["seconds"]) + 1, "FAULT 5 (busy), at most one per second")
lease_check(m["hellos_busy"] == 60, "every stranger HELLO refused as busy and counted")
lease_check(480 <= m["drops"]["other_peer"] <= 480 + s["probes"], "every stranger STATE dropped and counted")
lease_check(m["drops"]["faults_other_peer"] == 60 and m["faults_received"] == r["watchdog_faults_sent"],
            "stranger FAULTs ignored and counted (only the rig's own count)")
lease_check(m["hellos"] == 1 and m["states"]["newer"] >= r["ticks"], "the run stayed the rig's")
lease_check(r["commands_in_time"] >= 0.97 * r["ticks"] and r["watchdog_trips"] == 0, "the rig was served throughout")
sys.exit(0 if ok else 1)
PY
# --key-file: refused when others may read it; a non-loopback bind without a key warns.
printf '%064d\n' 0 > "$DIR/open.key"
chmod 644 "$DIR/open.key"
expect_refused "is accessible by group or others (mode 0644)" \
  mpc --listen "udp://127.0.0.1:$PORT" --problem chamber-sine --key-file "$DIR/open.key"
printf '%040d' 0 > "$DIR/short.key"
chmod 600 "$DIR/short.key"
expect_refused "hex text of 40 digits" rig --controller "udp://127.0.0.1:$PORT" --key-file "$DIR/short.key"
expect_refused "not a regular file" excite --listen "udp://127.0.0.1:$PORT" --plan steps --out "$DIR/x.csv" \
  --key-file "$DIR"
grep -qF "without --key-file: anyone who can reach this port can forge" "$DIR/any.err" ||
  fail "no warning for a non-loopback bind without a key: $(cat "$DIR/any.err")"
echo "ok: a non-loopback bind without --key-file warns"

echo "control link: all checks hold"
