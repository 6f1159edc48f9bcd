#!/usr/bin/env bash
# Configures and builds Pneuma (Release) into build/, then installs the Python
# package (a .pth naming build/python: scripts/install_python.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)"
# The Python package, when built (PNEUMA_PYTHON): importable from any directory.
if [ -f build/python/pneuma/__init__.py ]; then
  bash scripts/install_python.sh build/python
fi
