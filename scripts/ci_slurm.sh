#!/usr/bin/env bash
# CI stage: a real single-node Slurm runs a 3-shard sweep through the scripts
# `pneuma sweep --emit-slurm` writes (tests/slurm/slurm_sweep_test.sh).
#   bash scripts/ci_slurm.sh [PNEUMA_BINARY]     (default build/pneuma; root)
# Installs Debian's slurm-wlm and munge when missing, builds build/pneuma when
# the binary is missing, runs the test, prints its figures and duration.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
pneuma=${1:-build/pneuma}
if [ "$(id -u)" -ne 0 ]; then
  echo "ci_slurm: needs root (starts munged, slurmctld and slurmd)" >&2
  exit 1
fi

missing=()
for p in slurm-wlm munge; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "ci_slurm: installing ${missing[*]}" >&2
  # The packages' maintainer scripts start munge/slurmd/slurmctld through
  # invoke-rc.d. In a container without systemd that fails the install, and
  # on a real machine it would start daemons on the default ports that the
  # test does not own: a policy-rc.d answering 101 ("action forbidden")
  # makes invoke-rc.d skip every start during the install. An existing
  # policy-rc.d is put back afterwards.
  policy=/usr/sbin/policy-rc.d
  saved=""
  if [ -e "$policy" ]; then saved=$(mktemp); cp -p "$policy" "$saved"; fi
  restore_policy() { if [ -n "$saved" ]; then mv -f "$saved" "$policy"; else rm -f "$policy"; fi; }
  trap restore_policy EXIT
  printf '#!/bin/sh\nexit 101\n' >"$policy"
  chmod 755 "$policy"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  restore_policy
  trap - EXIT
fi

if [ ! -x "$pneuma" ]; then
  echo "ci_slurm: $pneuma not found, building it" >&2
  bash scripts/build.sh
  pneuma=build/pneuma
fi

bash tests/slurm/slurm_sweep_test.sh "$pneuma"
echo "ci_slurm: took $(( $(date +%s) - start )) s"
