#!/usr/bin/env bash
# docs.readme_tour: the README's promises hold.
#   1. Every command of the tour (lines starting with "$ " between
#      <!-- tour:begin --> and <!-- tour:end -->) runs as shown, in a temp dir,
#      with `build/pneuma` (or a leading `pneuma`) replaced by the binary under
#      test and each loopback port by a free one. A command ending in `&` runs
#      in the background and must bound itself with --duration; the mpc/rig
#      durations are cut to 2 s. Any non-zero exit fails the test.
#   2. The layout table (the first table under "## Layout") names only folders
#      that exist, and names (or names a subfolder of) every top-level folder;
#      a folder listed only by its subfolders has every subfolder listed.
#   3. Every relative link of the README points to a file that exists, and
#      the set-up commands it opens with name scripts that exist.
#   4. README.md and docs/*.md cite no document a user does not have.
# Usage: readme_tour_test.sh PNEUMA_BINARY SOURCE_DIR
set -uo pipefail
pneuma=$(readlink -f "${1:?usage: $0 PNEUMA_BINARY SOURCE_DIR}")
src=$(readlink -f "${2:?usage: $0 PNEUMA_BINARY SOURCE_DIR}")
readme="$src/README.md"
python=/usr/bin/python3
failures=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }

[[ -x "$pneuma" ]] || { echo "FAIL: $pneuma is not an executable" >&2; exit 1; }
[[ -f "$readme" ]] || { echo "FAIL: $readme: no such file" >&2; exit 1; }

work=$(mktemp -d)
bg_pids=()
cleanup() {
  for pid in "${bg_pids[@]}"; do kill "$pid" 2>/dev/null; done
  rm -rf "$work"
}
trap cleanup EXIT

# --- 1. the tour --------------------------------------------------------------
mapfile -t tour < <(sed -n '/<!-- tour:begin -->/,/<!-- tour:end -->/p' "$readme" | sed -n 's/^\$ //p')
if (( ${#tour[@]} == 0 )); then
  fail "README.md: no '\$ ' command lines between <!-- tour:begin --> and <!-- tour:end -->"
fi

free_udp_port() {
  "$python" -c 'import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
declare -A port_map
i=0
for line in "${tour[@]}"; do
  i=$((i + 1))
  cmd=$line
  background=0
  if [[ $cmd =~ [[:space:]]\&[[:space:]]*$ ]]; then
    background=1
    cmd=${cmd%&*}
  fi
  cmd=${cmd//build\/pneuma/$pneuma}
  [[ $cmd == pneuma\ * ]] && cmd="$pneuma ${cmd#pneuma }"
  for port in $(grep -oE '127\.0\.0\.1:[0-9]+' <<<"$cmd" | cut -d: -f2 | sort -u); do
    [[ -n ${port_map[$port]:-} ]] || port_map[$port]=$(free_udp_port)
    cmd=${cmd//127.0.0.1:$port/127.0.0.1:${port_map[$port]}}
  done
  if [[ $cmd == *" mpc "* || $cmd == *" rig "* ]]; then
    cmd=$(sed -E 's/--duration [0-9.]+/--duration 2/g' <<<"$cmd")
  fi
  printf '%s\n' "$cmd" >"$work/cmd_$i.sh"
  echo "tour $i: $line"
  if (( background )); then
    if [[ $cmd != *--duration* ]]; then
      fail "tour $i: a background command must end by itself (--duration): $line"
      continue
    fi
    (cd "$work" && exec timeout 120 bash -o pipefail "cmd_$i.sh" >"$work/out_$i.txt" 2>&1) &
    bg_pids+=("$!")
    echo "$i" >>"$work/bg_index"
    sleep 0.3  # a server binds before its client starts
  else
    (cd "$work" && timeout 300 bash -o pipefail "cmd_$i.sh" >"$work/out_$i.txt" 2>&1)
    rc=$?
    if (( rc != 0 )); then
      fail "tour $i exited $rc: $line"
      tail -n 20 "$work/out_$i.txt" >&2
    fi
  fi
done
n=0
for pid in "${bg_pids[@]}"; do
  n=$((n + 1))
  idx=$(sed -n "${n}p" "$work/bg_index")
  wait "$pid"
  rc=$?
  if (( rc != 0 )); then
    fail "tour $idx (background) exited $rc: ${tour[$((idx - 1))]}"
    tail -n 20 "$work/out_$idx.txt" >&2
  fi
done
bg_pids=()

# --- 2. the layout table --------------------------------------------------------
mapfile -t table_dirs < <(awk '
  /^## / { in_layout = ($0 == "## Layout"); next }
  in_layout && /^\|/ { seen = 1; print; next }
  in_layout && seen { exit }' "$readme" | sed -n 's/^| `\([^`]*\)`.*/\1/p')
if (( ${#table_dirs[@]} == 0 )); then
  fail "README.md: no layout table under '## Layout'"
fi
for d in "${table_dirs[@]}"; do
  [[ -d "$src/${d%/}" ]] || fail "layout table names $d, which is not a folder of $src"
done
ignored() {  # build dirs and outputs are not source folders
  if git -C "$src" rev-parse --git-dir >/dev/null 2>&1; then
    git -C "$src" check-ignore -q "$1/"
  else
    [[ $1 == build* || $1 == out || $1 == results ]]
  fi
}
for entry in "$src"/*/; do
  top=$(basename "$entry")
  ignored "$top" && continue
  listed=0
  for d in "${table_dirs[@]}"; do
    [[ $d == "$top/"* ]] && listed=1
  done
  (( listed )) || fail "top-level folder $top/ is missing from the README's layout table"
  # A folder the table lists only by its subfolders (hardware/protocol/, ...)
  # must have each of its subfolders listed: no stale or unlisted room.
  row_for_top=0
  for d in "${table_dirs[@]}"; do [[ $d == "$top/" ]] && row_for_top=1; done
  if (( listed && !row_for_top )); then
    for sub in "$src/$top"/*/; do
      [[ -d $sub ]] || continue
      name="$top/$(basename "$sub")/"
      found=0
      for d in "${table_dirs[@]}"; do [[ $d == "$name"* ]] && found=1; done
      (( found )) || fail "folder $name is missing from the README's layout table"
    done
  fi
done

# --- 3. links -------------------------------------------------------------------
for target in $(grep -oE '\]\([^)#[:space:]]+\)' "$readme" | sed -E 's/^\]\((.*)\)$/\1/' | sort -u); do
  [[ $target == *://* ]] && continue
  [[ -e "$src/$target" ]] || fail "README.md links to $target, which does not exist"
done
# The set-up commands the README opens with name scripts that exist.
for script in $(grep -oE '^bash scripts/[A-Za-z0-9_./-]+' "$readme" | cut -d' ' -f2 | sort -u); do
  [[ -f "$src/$script" ]] || fail "README.md runs $script, which does not exist"
done
grep -qE '^bash scripts/test\.sh' "$readme" || fail "README.md no longer opens with the test command (bash scripts/test.sh)"

# --- 4. no citations of documents a user does not have ----------------------------
shopt -s nullglob
for f in "$readme" "$src"/docs/*.md; do
  if hits=$(grep -nEi 'problems\.md|pneumatics\.md|\bthe spec\b|\bthe brief\b|shared/spec' "$f"); then
    fail "${f#$src/} cites a document users do not have: $hits"
  fi
done

if (( failures > 0 )); then
  echo "docs.readme_tour: $failures failure(s)" >&2
  exit 1
fi
echo "docs.readme_tour: ${#tour[@]} tour commands ran, ${#table_dirs[@]} layout rows match the tree"
