#!/usr/bin/env bash
# Puts the built Python package (build/python/pneuma) on /usr/bin/python3's
# path from any directory: a pneuma.pth in its site directory naming
# build/python (the user site when the system one is not writable). Run by
# scripts/build.sh; rebuilding updates the package in place.
#   bash scripts/install_python.sh [PACKAGE_PARENT [SITE_DIR]]
set -euo pipefail
cd "$(dirname "$0")/.."
parent=$(realpath "${1:-build/python}")
if [ ! -f "$parent/pneuma/__init__.py" ]; then
  echo "install_python: $parent/pneuma is not a built package (configure with -DPNEUMA_PYTHON=ON and build)" >&2
  exit 1
fi
site=${2:-$(/usr/bin/python3 -c 'import sysconfig; print(sysconfig.get_path("platlib"))')}
if ! mkdir -p "$site" 2>/dev/null || [ ! -w "$site" ]; then
  site=$(/usr/bin/python3 -c 'import site; print(site.getusersitepackages())')
  mkdir -p "$site"
fi
echo "$parent" > "$site/pneuma.pth"
echo "install_python: $site/pneuma.pth -> $parent" >&2
