# Sourced by the fault-write tests: sets $shim, the LD_PRELOAD value that
# loads the fault-write shim into `pneuma` ($1: its path; $2: the shim's).
# A sanitizer build: ASan accepts the shim ahead of its runtime when told not
# to check the link order; so the runtime is not preloaded, and the commands'
# uninstrumented children (report's /usr/bin/python3) get the shim alone, not
# an ASan runtime whose leak check would report the interpreter's own
# allocations (the shim itself is never instrumented: tests/CMakeLists.txt).
# TSan has no such switch: its runtime comes first.
shim=$(realpath "$2")
san_rt=$(ldd "$1" 2>/dev/null | awk '/lib(asan|tsan)\.so/ { print $3; exit }')
case "$san_rt" in
  *asan*) export ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}verify_asan_link_order=0" ;;
  *tsan*) shim="$san_rt $shim" ;;
esac
