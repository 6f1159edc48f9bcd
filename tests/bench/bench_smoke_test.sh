#!/usr/bin/env bash
# `pneuma bench` runs, writes valid JSON with the headline keys it promises as
# numbers, and its Markdown table; the Google Benchmark binaries start. No
# timing is asserted (figures on a shared machine are for reading, not gating).
set -euo pipefail
pneuma="$1"; bench_dir="$2"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
"$pneuma" bench --quick --filter 'near_limit|vs_ipopt|hand40_update|threads|stiff_model|hand40_thinplate' \
  --json "$tmp/b.json" --markdown "$tmp/b.md" > "$tmp/table.txt" 2> "$tmp/progress.txt"
/usr/bin/python3 - "$tmp/b.json" <<'PY'
import json, math, sys
j = json.load(open(sys.argv[1]))
h = j["headline"]
for k in ["hand40_update_ms", "hand40_block_vs_dense_ratio", "ddp_iteration_over_rollout",
          "boxddp_vs_ipopt_ms_ratio", "threads2_speedup", "hand40_thinplate_update_ms"]:
    assert isinstance(h.get(k), (int, float)) and math.isfinite(h[k]) and h[k] > 0, (k, h.get(k))
f = j["figures"]
assert f["threads"]["bit_identical"] is True, f["threads"]
for p in ["chamber-sine", "joint-1dof"]:  # same optimum, or the ratio means nothing
    assert f["vs_ipopt"][p]["boxddp_ms_gap_rel"] < 1e-6, (p, f["vs_ipopt"][p]["boxddp_ms_gap_rel"])
rows = f["stiff_model"]["rows"]
assert all(r["finite"] for r in rows), rows
errs = [r["max_error_kPa"] for r in rows if r["integrator"].startswith("rk4")]
assert errs[0] > errs[2], errs  # RK4 converges with substeps
t = j["targets"]  # each headline with a target says whether it was met
for k in ["hand40_update_ms", "hand40_block_vs_dense_ratio", "ddp_iteration_over_rollout", "boxddp_vs_ipopt_ms_ratio",
          "threads2_speedup", "hand40_thinplate_update_ms"]:
    assert isinstance(t[k]["target"], str) and isinstance(t[k]["met"], bool), (k, t.get(k))
assert t["hand40_block_vs_dense_ratio"]["met"] == (h["hand40_block_vs_dense_ratio"] >= 20), t
tp = f["hand40_thinplate"]  # the thin-plate update beside its parametric reference
assert tp["parametric_update_ms"] > 0 and tp["mean_iterations"] >= 1, tp
print("bench smoke: headline", json.dumps(h))
PY
grep -q "| headline | value | target | met |" "$tmp/b.md"
grep -q "min-p90-max" "$tmp/b.md"  # repeated figures with their spread
# A bad filter is a clear error, not an empty run.
if "$pneuma" bench --filter 'nothing-matches' 2> "$tmp/err.txt"; then echo "bad filter accepted"; exit 1; fi
grep -q "matches no figure" "$tmp/err.txt"
# An existing output is not overwritten without --force.
if "$pneuma" bench --quick --filter stiff_model --json "$tmp/b.json" 2> "$tmp/err.txt"; then echo "overwrote"; exit 1; fi
grep -q "pass --force" "$tmp/err.txt"
"$bench_dir/bench_models" --benchmark_filter='BM_ThinPlateRk4/4$' --benchmark_min_time=0.01 > /dev/null
echo "bench smoke: ok"
