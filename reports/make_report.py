#!/usr/bin/python3
"""Comparison report from Pneuma result files (JSONL, one solve per line).

usage: /usr/bin/python3 reports/make_report.py RESULTS.jsonl [MORE.jsonl ...] --out DIR [--pareto X,Y]

Writes DIR/report.md, DIR/index.html and PNG figures, prints the path of
index.html. Unparsable (e.g. torn) lines are skipped with a warning; lines
with the same `key` are duplicates and only the first is kept. Exits 2 when
an input file is missing or --pareto names an unknown metric, 1 when no result line could be read.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from pneuma_report.load import LoadError  # noqa: E402
from pneuma_report.report import build_report  # noqa: E402
from pneuma_report.sweeps import ParetoError  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(prog="make_report.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("results", nargs="+", help="result files (.jsonl); the first one's folder may hold winner.json")
    ap.add_argument("--out", required=True, help="output folder (created if missing)")
    ap.add_argument("--pareto", metavar="X,Y", help="Pareto plot axes: two metric names, e.g. "
                    "rmse_kPa,command_total_variation (default: error against command effort for weight sweeps, "
                    "else against compute time)")
    args = ap.parse_args(argv)
    missing = [p for p in args.results if not os.path.isfile(p)]
    if missing:
        print(f"make_report: error: results file not found: {', '.join(missing)}", file=sys.stderr)
        return 2
    try:
        index = build_report(args.results, args.out, pareto=args.pareto)
    except ParetoError as e:
        print(f"make_report: error: {e}", file=sys.stderr)
        return 2
    except LoadError as e:
        print(f"make_report: error: {e}", file=sys.stderr)
        return 1
    print(index)
    return 0


if __name__ == "__main__":
    sys.exit(main())
