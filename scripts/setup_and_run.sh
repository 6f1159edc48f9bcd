#!/usr/bin/env bash
# README command one: install what is missing, build (Release), run the main
# job: the default solver comparison (every shipped problem x every solver,
# 3 repeats) with its report. Rerunning resumes: finished entries are kept;
# `rm -r out` (or pass --force) to start over. The report is derived from
# out/results.jsonl, so it is rebuilt on every run (report --force: this
# script owns out/report; elsewhere pneuma refuses to overwrite a report).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
mkdir -p out
./build/pneuma compare --out out/results.jsonl "$@"
./build/pneuma report out/results.jsonl --out out/report --force
