#!/usr/bin/env bash
# CI stage (issue 8): libFuzzer with AddressSanitizer + UBSan on the parsers:
# the wire-protocol decoder (and the controller session behind it), the YAML
# problem and study loaders, the identification CSV log reader and the JSONL
# result reader (tests/fuzz/, README "Fuzzing").
#   bash scripts/ci_fuzz.sh                 # every target, 60 s each
#   FUZZ_SECONDS=300 FUZZ_TARGETS="wire log_csv" bash scripts/ci_fuzz.sh
# Installs what is missing (scripts/deps.sh, clang-14, libclang-rt-14-dev),
# configures build-fuzz with clang (PNEUMA_FUZZ=ON, no test suite), builds
# the fuzz_* executables and runs each for FUZZ_SECONDS (default 60) on a
# copy of its seed corpus tests/fuzz/corpus/<target>/ (the repository is
# never written), FUZZ_PARALLEL targets at a time (default: the cores).
# Prints the executions per target and its duration; exits non-zero when a
# target finds a crash, leak, UB, out-of-memory or timeout, after printing
# the input (base64) and where it was saved.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
seconds=${FUZZ_SECONDS:-60}
build=${FUZZ_BUILD_DIR:-build-fuzz}
targets=${FUZZ_TARGETS:-"wire problem_yaml study_yaml log_csv results_jsonl"}
parallel=${FUZZ_PARALLEL:-$(nproc)}

bash scripts/deps.sh
missing=()
for p in clang-14 libclang-rt-14-dev; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "ci_fuzz: installing ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# -O1 -g without NDEBUG: Eigen's and nlohmann's assertions stay on, stacks stay readable.
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
CC=clang-14 CXX=clang++-14 cmake -S . -B "$build" -G Ninja -DPNEUMA_FUZZ=ON -DPNEUMA_BUILD_TESTS=OFF \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" "${launcher[@]}" >/dev/null
build_start=$(date +%s)
execs=()
for t in $targets; do execs+=("fuzz_$t"); done
ninja -C "$build" -j"$(nproc)" "${execs[@]}"
echo "ci_fuzz: build took $(( $(date +%s) - build_start )) s"

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
artifacts="$build/fuzz-artifacts"   # crash inputs are kept here (build dirs are not tracked)
mkdir -p "$artifacts"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

run_target() {
  local t=$1 dir="$work/$1"
  mkdir -p "$dir/corpus" "$dir/artifacts"
  cp tests/fuzz/corpus/"$t"/* "$dir/corpus/"
  # -timeout: one input running 20 s is a hang; -rss_limit_mb also caps any
  # single allocation (malloc_limit_mb defaults to it).
  local dict=()
  [ -f "tests/fuzz/$t.dict" ] && dict=(-dict="tests/fuzz/$t.dict")  # keys and syntax the mutator splices in
  set +e
  "$build/fuzz_$t" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=20 -print_final_stats=1 \
    "${dict[@]}" -artifact_prefix="$dir/artifacts/" "$dir/corpus" >"$dir/log" 2>&1
  echo $? >"$dir/rc"
  set -e
}

running=0
for t in $targets; do
  run_target "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$parallel" ]; then wait -n; running=$((running - 1)); fi
done
wait

failed=0
printf '%-15s %12s %10s %8s %8s  %s\n' target executions exec/s corpus rss_MB result
for t in $targets; do
  dir="$work/$t"
  rc=$(cat "$dir/rc" 2>/dev/null || echo 1)
  n=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$dir/log" | awk '{print $2}' | tail -1 || true)
  rss=$(grep -o 'stat::peak_rss_mb: *[0-9]*' "$dir/log" | awk '{print $2}' | tail -1 || true)
  files=$(find "$dir/corpus" -type f | wc -l)
  result=ok
  [ "$rc" -eq 0 ] || { result="FAILED (exit $rc)"; failed=1; }
  printf '%-15s %12s %10s %8s %8s  %s\n' "$t" "${n:-?}" "$(( ${n:-0} / (seconds > 0 ? seconds : 1) ))" "$files" "${rss:-?}" "$result"
done
for t in $targets; do
  dir="$work/$t"
  [ "$(cat "$dir/rc" 2>/dev/null || echo 1)" -eq 0 ] && continue
  echo "---- fuzz_$t: last lines of its log ----"
  tail -n 60 "$dir/log"
  for a in "$dir"/artifacts/*; do
    [ -e "$a" ] || continue
    cp "$a" "$artifacts/${t}_$(basename "$a")"
    echo "---- input $(basename "$a") ($(stat -c %s "$a") bytes), saved as $artifacts/${t}_$(basename "$a"); base64:"
    head -c 4096 "$a" | base64
    echo "reproduce: $build/fuzz_$t $artifacts/${t}_$(basename "$a")"
    echo "fix it, then add it to tests/fuzz/corpus/$t/regress_<what> (the replay test keeps it fixed)"
  done
done
echo "ci_fuzz: $seconds s per target, took $(( $(date +%s) - start )) s in all"
exit $failed
