"""Read JSONL result files (runners/result_io.cc writes one object per line).

A crash can leave a torn last line: unparsable lines are skipped with a
warning naming the file and the line number. Lines carrying the same `key`
(study runs) are duplicates across or within files: the first one wins.
"""
import json
import os
import sys
from dataclasses import dataclass, field


class LoadError(Exception):
    """An input file is missing or unreadable, or no result line was read."""


@dataclass
class Loaded:
    files: list
    records: list = field(default_factory=list)  # dicts; each gains "_source": "file:line"
    warnings: list = field(default_factory=list)
    n_skipped: int = 0
    n_duplicates: int = 0


def _warn(loaded, text, stream):
    loaded.warnings.append(text)
    print(f"make_report: warning: {text}", file=stream)


def load_results(paths, stream=sys.stderr):
    missing = [p for p in paths if not os.path.isfile(p)]
    if missing:
        raise LoadError("results file not found: " + ", ".join(missing))
    loaded = Loaded(files=list(paths))
    seen_keys = set()
    for path in paths:
        try:
            with open(path, "r", encoding="utf-8", errors="replace") as f:
                lines = f.read().split("\n")
        except OSError as e:
            raise LoadError(f"{path}: cannot read: {e}") from e
        for number, text in enumerate(lines, start=1):
            if not text.strip():
                continue
            try:
                rec = json.loads(text)
            except ValueError as e:
                loaded.n_skipped += 1
                _warn(loaded, f"{path}:{number}: skipping unparsable line ({e.__class__.__name__}: {e})", stream)
                continue
            if not isinstance(rec, dict) or "problem" not in rec or "solver" not in rec:
                loaded.n_skipped += 1
                _warn(loaded, f"{path}:{number}: skipping line that is not a result object (no problem/solver)",
                      stream)
                continue
            key = rec.get("key")
            if key is not None:
                k = json.dumps(key, sort_keys=True)
                if k in seen_keys:
                    loaded.n_duplicates += 1
                    continue
                seen_keys.add(k)
            rec["problem"] = str(rec.get("problem"))
            rec["solver"] = str(rec.get("solver"))
            rec["_source"] = f"{path}:{number}"
            loaded.records.append(rec)
    return loaded


def is_sweep(rec):
    """Sweep lines carry the swept parameter values in `grid`."""
    return isinstance(rec.get("grid"), dict)
