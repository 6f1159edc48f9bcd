#!/usr/bin/env bash
# The command line's conventions: --version, help [COMMAND], did-you-mean for a
# mistyped command or option, usage errors exit 2, solve's exit status and
# stderr summary, --out refused before solving when it cannot be written.
set -uo pipefail
pneuma=$1
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
expect_rc() {  # expect_rc CODE CMD...: run, keep stderr in $dir/err
  local want=$1; shift
  "$@" >"$dir/out" 2>"$dir/err"; local rc=$?
  [ "$rc" -eq "$want" ] || fail "exit $rc (want $want): $* :: $(cat "$dir/err")"
}
expect_rc 0 "$pneuma" --version
grep -Eq '^pneuma [0-9]+\.[0-9]+\.[0-9]+ \(git [0-9a-f]+|unknown\)' "$dir/out" || fail "version: $(cat "$dir/out")"
expect_rc 0 "$pneuma" help
grep -q "solve" "$dir/out" || fail "help lists the commands"
expect_rc 0 "$pneuma" help solve
grep -q -- "--solver" "$dir/out" || fail "help solve lists its options"
grep -q "default boxddp" "$dir/out" || fail "solve's help names the default solver"
expect_rc 2 "$pneuma" help slove
grep -q "did you mean 'solve'" "$dir/err" || fail "help did-you-mean: $(cat "$dir/err")"
expect_rc 2 "$pneuma" slove chamber-sine
grep -q "did you mean 'solve'" "$dir/err" || fail "command did-you-mean: $(cat "$dir/err")"
expect_rc 2 "$pneuma" solve chamber-sine --solvr boxddp
grep -q "did you mean '--solver'" "$dir/err" || fail "option did-you-mean: $(cat "$dir/err")"
expect_rc 2 "$pneuma"                                   # no command (was 106)
expect_rc 2 "$pneuma" solve                             # a required argument missing (was 106)
expect_rc 2 "$pneuma" mpc --listen udp://127.0.0.1:0 --problem chamber-sine --rt-priority 500  # out of range (was 105)
expect_rc 2 "$pneuma" problems extra                    # unexpected argument (was 109)
# solve: a converged solve exits 0 with a summary on stderr beside the JSON line.
expect_rc 0 "$pneuma" solve chamber-sine --set max_iterations=50
grep -q "^solve: converged boxddp on chamber-sine: J " "$dir/err" || fail "summary: $(cat "$dir/err")"
/usr/bin/python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["problem_config"]["horizon"]["N"] == 100, d.keys(); assert "description" in d; assert isinstance(d["settings"]["max_iterations"], int)' "$dir/out" \
  || fail "result line carries problem_config, description, typed settings"
# An unsupported pair (boxddp has no path constraints) is an error: exit 1, said on stderr.
printf 'problem: chamber-sine\nconstraints: {p_max_kPa: 480}\n' >"$dir/constrained.yaml"
expect_rc 1 "$pneuma" solve "$dir/constrained.yaml" --solver boxddp
grep -q "^solve: backend_failure" "$dir/err" || fail "failure summary: $(cat "$dir/err")"
# --out: its folder is created; an unwritable path is refused before solving.
expect_rc 0 "$pneuma" solve chamber-sine --set max_iterations=5 --out "$dir/new/sub/r.jsonl"
test -s "$dir/new/sub/r.jsonl" || fail "solve --out creates its folder"
mkdir "$dir/ro"; chmod 555 "$dir/ro"
if [ "$(id -u)" -ne 0 ]; then
  expect_rc 2 "$pneuma" solve chamber-sine --out "$dir/ro/r.jsonl"
  grep -q "cannot be written" "$dir/err" || fail "unwritable --out: $(cat "$dir/err")"
  grep -q "^solve:" "$dir/err" && fail "refused before solving"
fi
expect_rc 2 "$pneuma" solve chamber-sine --out "$dir"      # a directory
grep -q "cannot be written (a directory)" "$dir/err" || fail "directory --out: $(cat "$dir/err")"
# sysid: --out's folder is created (and the path checked) before the logs are read and the fit runs.
expect_rc 2 "$pneuma" sysid "$dir/missing.csv" --model parametric --out "$dir/fit/sub/p.yaml"
test -d "$dir/fit/sub" || fail "sysid creates --out's folder: $(cat "$dir/err")"
# Progress only on a terminal: a pipe gets the summary, no progress lines (and never "shard 0/1").
expect_rc 0 "$pneuma" compare --problems chamber-sine --solvers boxddp --repeat 2 --out "$dir/c.jsonl"
grep -q "ETA" "$dir/err" && fail "progress lines off a terminal: $(cat "$dir/err")"
grep -q "shard" "$dir/err" && fail "an unsharded run names no shard: $(cat "$dir/err")"
test -f "$dir/c.winner.json" || fail "compare writes <out stem>.winner.json"
echo "cli conventions: ok"
