#!/usr/bin/env bash
# CI stage: the whole CTest suite under AddressSanitizer + UndefinedBehaviorSanitizer
# (build-asan/), then the MPC controller, policy-buffer and other threaded tests
# under ThreadSanitizer (build-tsan/, only the binaries that hold them). Any
# sanitizer report fails the stage: every runtime is set to halt on the first one.
#
#   bash scripts/ci_sanitize.sh          # both stages
#   bash scripts/ci_sanitize.sh asan     # or only one: asan | tsan
#
# Self-contained on a fresh Debian 12: scripts/deps.sh installs the packages;
# the sanitizer runtimes (libasan8, libubsan1, libtsan2) come with g++-12.
# Suppressions (third-party code only, each entry says why): scripts/sanitize/.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
stages=${*:-asan tsan}
jobs=$(nproc)
bash scripts/deps.sh

# -O1 -g1: quick to build, fast enough to run, line numbers in every report.
common=(-G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1")
if command -v ccache >/dev/null; then common+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi

supp="$root/scripts/sanitize"
# Every report is also written to a file under $reports (log_path: one file
# per reporting process, child processes included), and any file there fails
# the stage. So a test that ctest retries (--repeat until-pass:2, for timing
# flakes of the real-time tests on a slowed-down build) cannot hide a report.
reports=$(mktemp -d /tmp/pneuma-sanitizer-reports.XXXXXX)
# abort_on_error: a report kills the test process (never just a log line);
# detect_leaks: LeakSanitizer at exit; the rest are cheap extra checks.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:halt_on_error=1:strict_string_checks=1:check_initialization_order=1:detect_stack_use_after_return=0:print_summary=1:log_path=$reports/asan"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$supp/ubsan.supp:log_path=$reports/ubsan"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:history_size=4:suppressions=$supp/tsan.supp:print_suppressions=0:log_path=$reports/tsan"
# reports_clean STAGE: fails (printing them) when a sanitizer wrote any report.
reports_clean() {
  local f found=0
  for f in "$reports"/*; do
    [ -e "$f" ] || continue
    found=1
    echo "== sanitize: $1: report in $(basename "$f"):"
    head -c 20000 "$f"
  done
  rm -f "$reports"/*
  return $found
}

summary=()
failed=0
cpu=0
cpu_now() {  # sets cpu: CPU seconds used so far by this shell's finished children (ninja, ctest and theirs)
  local f
  f=$(mktemp)
  times >"$f"  # no subshell (not inside $(...)): the counts are this shell's
  cpu=$(awk 'NR == 2 { s = 0; for (i = 1; i <= 2; i++) { split($i, a, "m"); sub("s", "", a[2]); s += a[1] * 60 + a[2] }
                       printf "%.0f", s }' "$f")
  rm -f "$f"
}
stage() {  # stage NAME COMMAND...: runs it, records wall time, CPU time and result
  local name=$1 t0 c0 rc=0
  shift
  t0=$(date +%s)
  cpu_now
  c0=$cpu
  echo "== sanitize: $name"
  "$@" || rc=$?
  cpu_now
  local took=$(( $(date +%s) - t0 )) used=$(( cpu - c0 ))
  # CPU / nproc: about what the stage takes on an idle machine of this size.
  summary+=("$(printf '%-18s %5d s wall %6d s CPU (%4d s per core)  %s' "$name" "$took" "$used" $(( used / jobs )) \
               "$([ $rc -eq 0 ] && echo ok || echo "FAILED ($rc)")")")
  [ $rc -eq 0 ] || failed=1
  return $rc
}

asan_build() {
  cmake -S . -B build-asan "${common[@]}" -DPNEUMA_SANITIZE=ON >/dev/null || return 1
  cmake --build build-asan -j"$jobs"
}
asan_test() {
  # The seeded property test draws 300 problems in the Release run; here a
  # fifth of them (same seed, same code paths) keeps the stage in budget.
  # The fault soak: 30 s instead of 60, the same phases (they scale with it).
  local rc=0
  # The fault-write property test: 1 seeded fault point per command instead of 4.
  # Not here: the identification accuracy suites (SysidRecovery, SysidClosedLoop:
  # long Ipopt fits of the same fit code that SysidHonesty, SysidCli and the
  # other sysid tests run here; 340 s of CPU under ASan). They run in the
  # Release suite (README command two); PNEUMA_ASAN_ALL=1 runs them here too.
  local skip=()
  [ "${PNEUMA_ASAN_ALL:-0}" = 1 ] || skip=(-E '^(SysidRecovery|SysidClosedLoop)\.')
  PNEUMA_RANDOM_PROBLEMS_COUNT=${PNEUMA_RANDOM_PROBLEMS_COUNT:-60} SOAK_SECONDS=${SOAK_SECONDS:-30} \
  PNEUMA_FAULT_TRIALS=${PNEUMA_FAULT_TRIALS:-1} \
  ctest --test-dir build-asan --output-on-failure -j"$jobs" --timeout 1500 --repeat until-pass:2 "${skip[@]}" || rc=$?
  reports_clean asan || rc=1
  return $rc
}

# The threaded code and its tests: the MPC controller (planner thread beside
# the reply path, its triple buffers, the planner-fault player), the policy it
# hands over, the block pool (threads=2, DDP and Ipopt), compare's entry
# workers (--jobs 2), the rig/driver threads of the hardware, relay and
# excitation tests, the in-process UDP controller loop, the mpc log's writer
# (TickLog), the reference stream's hand-over (ReferenceStreamThreads), its
# change records (StreamMetrics) and the planner's replan on a target change
# (StreamedReference.MpcReplansAtOnceOnATargetChange), and online adaptation's
# reply path, planner and adapter threads (AdaptThreads). Only the
# test binaries that hold them are built (no CLI: none of these spawns it).
# Not here: MpcUdp.* (`pneuma mpc` + `pneuma rig` as processes at 200 Hz real
# time): under TSan's 5-15x slowdown its deadline counts measure the
# sanitizer, not the code (922/990 commands in time when tried); the same
# controller threads run in-process in MpcPlannerThread/MpcWire, and MpcUdp
# itself runs in the ASan stage.
tsan_targets=(test_runners_control test_runners_loops test_runners_studies test_runners_adapt test_solvers
              test_hardware_protocol test_hardware_sim test_hardware_rig test_hardware_relay)
tsan_regex='^(AdaptThreads|TickLog|ReferenceStreamThreads|StreamMetrics|MpcClosedLoop|MpcOnRig|MpcPlannerThread|MpcWire|PlannerFaults|TripleBuffer|Policy|CompareJobs|SysidExcite|RigProcess|UdpDriver|RigNoAlloc|RelayTest)\.|^StreamedReference\.MpcReplansAtOnceOnATargetChange$|^Ddp\.BlockPathIsIdenticalOnTwoThreads$|^IpoptMs\.BlockThreadsGiveIdenticalResults$'
tsan_build() {
  cmake -S . -B build-tsan "${common[@]}" -DPNEUMA_TSAN=ON >/dev/null || return 1
  cmake --build build-tsan -j"$jobs" --target "${tsan_targets[@]}"
}
tsan_test() {
  local rc=0
  ctest --test-dir build-tsan --output-on-failure -j"$jobs" --timeout 1500 --repeat until-pass:2 -R "$tsan_regex" || rc=$?
  reports_clean tsan || rc=1
  return $rc
}

start=$(date +%s)
for s in $stages; do
  case $s in  # a failed build skips its tests
    asan) stage "asan build" asan_build && stage "asan+ubsan tests" asan_test || true ;;
    tsan) stage "tsan build" tsan_build && stage "tsan tests" tsan_test || true ;;
    *) echo "ci_sanitize.sh: unknown stage '$s' (expected asan or tsan)" >&2; exit 2 ;;
  esac
done
echo "== sanitize: durations (nproc $jobs, load $(cut -d' ' -f1-3 /proc/loadavg))"
printf '  %s\n' "${summary[@]}"
echo "  total              $(( $(date +%s) - start )) s"
rmdir "$reports" 2>/dev/null || true
exit $failed
