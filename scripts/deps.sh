#!/usr/bin/env bash
# Installs the Debian 12 packages Pneuma builds and tests with, when missing.
# Run as root (CI and the project's machines are root); uses sudo otherwise.
# `deps.sh --docs` adds what only the docs' screenshots need (headless
# Chromium, large: kept out of the build and test path).
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev coinor-libipopt-dev libsundials-dev libsuitesparse-dev
  libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libfmt-dev libspdlog-dev
  libgtest-dev libgmock-dev libbenchmark-dev zlib1g-dev libsodium-dev
  python3-matplotlib python3-numpy python3-pandas python3-pytest python3-dev pybind11-dev
)
if [ "${1:-}" = "--docs" ]; then
  packages+=(chromium python3-pil fonts-dejavu-core)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "deps: installing ${missing[*]}" >&2
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
