#!/usr/bin/env bash
# README command one: install what is missing, build (Release), run the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
mkdir -p out
echo "== pneuma solve chamber-sine --solver boxddp (result line appended to out/results.jsonl)"
./build/pneuma solve chamber-sine --solver boxddp --out out/results.jsonl --trace | cut -c1-400
echo
echo "== every backend on chamber-sine"
for s in $(./build/pneuma solvers --names); do
  ./build/pneuma solve chamber-sine --solver "$s" --out out/results.jsonl |
    /usr/bin/python3 -c 'import json,sys; r=json.loads(sys.stdin.read()); print(f"{r[\"solver\"]:<13} {r[\"status\"]:<15} J={r[\"cost\"]:.10g}  iterations={r[\"iterations\"]}  {1e3*r[\"solve_time_s\"]:.3f} ms")'
done
echo "results: out/results.jsonl"
