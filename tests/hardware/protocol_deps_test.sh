#!/usr/bin/env bash
# pneuma_protocol is what a lab links into its own driver: it must need nothing
# numerical (no Pneuma models/problems/sim, no SUNDIALS, no Eigen-heavy libs).
set -euo pipefail
lib=$1
needed=$(readelf -d "$lib" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p')
echo "pneuma_protocol needs: $(echo $needed)"
bad=$(echo "$needed" | grep -E 'sundials|pneuma_(models|problems|solvers|sim|control|sysid|studies)|ipopt|yaml' || true)
if [ -n "$bad" ]; then
  echo "FAIL: pneuma_protocol links numerical code: $bad" >&2
  exit 1
fi
echo "ok: pneuma_protocol links no models, SUNDIALS, Ipopt or yaml-cpp"
