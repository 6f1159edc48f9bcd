#!/usr/bin/env bash
# Long real-time runs can be followed while they go on:
#  - `pneuma mpc --log F` and `pneuma rig --log DIR` write F.partial and
#    DIR/actuator_XX.csv.partial, flushed every second; at the end they are
#    moved to their names (no .partial left) and hold every row the summaries
#    count. A .partial left by a killed run is kept, and refused, unless --force.
#  - on a terminal (a pty from `script`), mpc, rig and excite print a status
#    line every 2 s (elapsed of total, ticks, misses, mpc's RMSE so far);
#    with stderr in a file, none.
# usage: tail_logs_test.sh PNEUMA
set -euo pipefail
PNEUMA=${1:?usage: tail_logs_test.sh PNEUMA}
DIR=$(mktemp -d /tmp/pneuma_tail_XXXXXX)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$DIR"' EXIT
PORT=$((20000 + (RANDOM % 12000)))
fail() { echo "FAIL: $*"; exit 1; }

"$PNEUMA" mpc --listen "udp://127.0.0.1:$PORT" --problem chamber-sine --duration 4 \
  --log "$DIR/mpc.jsonl" --summary "$DIR/mpc.json" >/dev/null 2>"$DIR/mpc.err" &
MPC=$!
sleep 0.3
"$PNEUMA" rig --controller "udp://127.0.0.1:$PORT" --n-act 1 --mode chamber --duration 4 \
  --log "$DIR/rig" --summary "$DIR/rig.json" >/dev/null 2>"$DIR/rig.err" &
RIG=$!
sleep 2.5  # mid-run: at least one flush (every second) has happened
[ -f "$DIR/mpc.jsonl.partial" ] || fail "no mpc.jsonl.partial while running: $(ls "$DIR")"
[ ! -e "$DIR/mpc.jsonl" ] || fail "mpc.jsonl exists before the run ended"
mid_mpc=$(wc -l <"$DIR/mpc.jsonl.partial")
mid_rig=$(wc -l <"$DIR/rig/actuator_00.csv.partial")
[ "$mid_mpc" -ge 100 ] || fail "mpc.jsonl.partial holds $mid_mpc rows after 2.5 s (expected >= 100 at 200 Hz)"
[ "$mid_rig" -ge 100 ] || fail "actuator_00.csv.partial holds $mid_rig rows after 2.5 s"
head -1 "$DIR/mpc.jsonl.partial" | /usr/bin/python3 -c 'import json, sys; r = json.loads(sys.stdin.readline()); assert "p_kPa" in r and "pdes_kPa" in r, r'
echo "ok: mid-run: mpc.jsonl.partial $mid_mpc rows, actuator_00.csv.partial $mid_rig rows"
wait "$RIG" || fail "rig failed: $(cat "$DIR/rig.err")"
wait "$MPC" || fail "mpc failed: $(cat "$DIR/mpc.err")"
[ ! -e "$DIR/mpc.jsonl.partial" ] && [ ! -e "$DIR/rig/actuator_00.csv.partial" ] || fail ".partial left after the run: $(ls "$DIR" "$DIR/rig")"
/usr/bin/python3 - "$DIR" <<'PY'
import json, sys
d = sys.argv[1]
mpc, rig = json.load(open(d + "/mpc.json")), json.load(open(d + "/rig.json"))
rows = sum(1 for _ in open(d + "/mpc.jsonl"))
assert rows == mpc["log_rows"] == mpc["states_answered"] and mpc["log_rows_dropped"] == 0, (rows, mpc["log_rows"])
csv = sum(1 for _ in open(d + "/rig/actuator_00.csv")) - 1
assert csv == rig["log_rows"], (csv, rig["log_rows"])
print(f"ok: after the run: mpc.jsonl {rows} rows (= log_rows), actuator_00.csv {csv} rows (= log_rows)")
PY

! grep -q "t .* of 4 s" "$DIR/mpc.err" || fail "status lines printed into a file: $(cat "$DIR/mpc.err")"
! grep -q "pneuma rig: t " "$DIR/rig.err" || fail "rig status lines printed into a file"
echo "ok: no status lines when stderr is not a terminal"

# On a terminal: a status line every 2 s.
PORT2=$((PORT + 1))
script -qfec "$PNEUMA mpc --listen udp://127.0.0.1:$PORT2 --problem chamber-sine --duration 4.5" "$DIR/mpc.tty" >/dev/null &
MPC=$!
sleep 0.3
script -qfec "$PNEUMA rig --controller udp://127.0.0.1:$PORT2 --n-act 1 --mode chamber --duration 4.5" "$DIR/rig.tty" >/dev/null
wait "$MPC" || fail "mpc on a pty failed: $(cat "$DIR/mpc.tty")"
grep -aqE "^mpc: t [0-9.]+ of 4.5 s, [0-9]+ states answered, [0-9]+ late, [0-9]+ safe, RMSE [0-9.e+-]+ kPa" "$DIR/mpc.tty" ||
  fail "no mpc status line on a terminal: $(cat -v "$DIR/mpc.tty")"
grep -aqE "^pneuma rig: t [0-9.]+ of 4.5 s, [0-9]+ ticks, [0-9]+ missed" "$DIR/rig.tty" ||
  fail "no rig status line on a terminal: $(cat -v "$DIR/rig.tty")"
PORT3=$((PORT + 2))
script -qfec "$PNEUMA excite --listen udp://127.0.0.1:$PORT3 --plan random --duration 3 --out $DIR/ex.csv" "$DIR/ex.tty" >/dev/null &
EX=$!
sleep 0.3
"$PNEUMA" rig --controller "udp://127.0.0.1:$PORT3" --n-act 1 --mode chamber --duration 5 --quiet >/dev/null 2>&1 || true
wait "$EX" || fail "excite on a pty failed: $(cat -v "$DIR/ex.tty")"
grep -aqE "^excite: t [0-9.]+ of 3.0 s \(plan\), [0-9]+ rows" "$DIR/ex.tty" || fail "no excite status line: $(cat -v "$DIR/ex.tty")"
echo "ok: mpc, rig and excite print status lines on a terminal"

# A killed run's .partial is the user's data: kept and refused without --force.
echo '{"seq": 1}' >"$DIR/killed.jsonl.partial"
rc=0
"$PNEUMA" mpc --listen "udp://127.0.0.1:$PORT" --problem chamber-sine --duration 1 --log "$DIR/killed.jsonl" \
  >/dev/null 2>"$DIR/err" || rc=$?
[ "$rc" -ne 0 ] || fail "a leftover .partial was overwritten"
grep -qF "killed.jsonl.partial exists" "$DIR/err" || fail "unclear refusal: $(cat "$DIR/err")"
grep -qF '{"seq": 1}' "$DIR/killed.jsonl.partial" || fail "the leftover .partial was changed"
echo "ok: a leftover .partial is refused (exit $rc) and kept"
