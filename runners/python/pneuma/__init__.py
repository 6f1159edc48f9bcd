"""Pneuma from Python: problems, solvers, studies and closed loops.

The compiled module ``pneuma._pneuma`` binds the C++ libraries (the same
loaders, solvers and result lines as the ``pneuma`` CLI); this package adds
the study helpers that return records (lists of dicts) and ``to_dataframe``.

    import pneuma
    p = pneuma.Problem.from_dict({"problem": "chamber-sine", "horizon": {"N": 80}})
    r = pneuma.solve(p, "boxddp")
    r.cost, r.u.shape          # J, (N, nu)

See docs/python.md.
"""
from __future__ import annotations

import os
import tempfile
import warnings
from typing import Any, Dict, Iterable, List, Optional, Union

from ._pneuma import (  # noqa: F401  (re-exported)
    Problem,
    ProblemError,
    Result,
    closed_loop,
    problems,
    solve,
    solvers,
)
from . import _pneuma

try:  # the wire-protocol client, when present (runners/python/pneuma/wire.py)
    from . import wire  # noqa: F401
except ImportError:  # pragma: no cover - only before wire.py exists
    wire = None

__all__ = [
    "Problem",
    "ProblemError",
    "Result",
    "closed_loop",
    "compare",
    "problems",
    "read_results",
    "solve",
    "solvers",
    "sweep",
    "to_dataframe",
]

Record = Dict[str, Any]
StudyLike = Union[str, "os.PathLike[str]", Dict[str, Any]]


def read_results(path: Union[str, "os.PathLike[str]"]) -> List[Record]:
    """The records (one dict per line) of a .jsonl result file.

    Uses the reader of ``pneuma report``: a torn or unreadable line is dropped
    with a ``RuntimeWarning`` naming the file and line; everything else loads.
    FileNotFoundError when the file does not exist.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path}: no such result file")
    records, problems_found = _pneuma._read_results(path)
    for w in problems_found:
        warnings.warn(w, RuntimeWarning, stacklevel=2)
    return records


def _study_records(out: str, study_hash: str) -> List[Record]:
    """The lines of `out` that belong to the study with this hash (a file may hold several)."""
    return [r for r in read_results(out) if isinstance(r.get("study"), dict) and r["study"].get("hash") == study_hash]


def _prepared_study(study: Dict[str, Any], tmp: str) -> Dict[str, Any]:
    """A copy of a study dict whose problems are all names or absolute paths.

    A Problem object is written to `tmp` as its complete problem file; a
    relative path resolves against the current directory.
    """
    if not isinstance(study, dict):
        raise TypeError(f"study: expected a dict or a study file path, got {type(study).__name__}")
    study = dict(study)
    entries = study.get("problems")
    if isinstance(entries, (list, tuple)):
        shipped = set(problems())
        resolved = []
        for i, p in enumerate(entries):
            if isinstance(p, Problem):
                path = os.path.join(tmp, f"problem_{i}.yaml")
                with open(path, "w", encoding="utf-8") as f:
                    f.write(p.to_yaml())
                resolved.append(path)
            elif isinstance(p, (str, os.PathLike)) and os.fspath(p) not in shipped:
                resolved.append(os.path.abspath(os.fspath(p)))
            else:
                resolved.append(p)
        study["problems"] = resolved
    return study


def _run(kind: str, study: StudyLike, jobs: int, out: Optional[str], progress: bool) -> List[Record]:
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs: expected an integer >= 1, got {jobs!r}")
    with tempfile.TemporaryDirectory(prefix=f"pneuma-{kind}-") as tmp:
        out_path = os.path.join(tmp, "results.jsonl") if out is None else os.fspath(out)
        if isinstance(study, (str, os.PathLike)):
            path = os.fspath(study)
            if not os.path.isfile(path):
                raise FileNotFoundError(f"{path}: no such study file")
        else:
            path = None
            study = _prepared_study(study, tmp)
        if kind == "compare":
            summary = (_pneuma._compare_file(path, out_path, jobs, progress) if path is not None
                       else _pneuma._compare_dict(study, os.getcwd(), out_path, jobs, progress))
        else:
            if path is None:  # the sweep loader reads files: the dict goes through one
                if "sweep" not in study:
                    raise ValueError("sweep: expected the key 'sweep' ({key: [values...]})")
                path = os.path.join(tmp, "sweep.yaml")
                with open(path, "w", encoding="utf-8") as f:
                    f.write(_pneuma._to_yaml(study, "study"))
            summary = _pneuma._sweep_file(path, out_path, jobs, progress)
        for w in summary["warnings"]:
            warnings.warn(w, RuntimeWarning, stacklevel=3)
        return _study_records(out_path, summary["study_hash"])


def compare(study: StudyLike, jobs: int = 1, out: Optional[str] = None, progress: bool = False) -> List[Record]:
    """Runs a solver comparison as ``pneuma compare`` does; returns its records.

    study: a study file path, or a dict with the same keys (name, problems,
    solvers, repeat, rule, settings). In a dict, problems may be shipped
    names, problem-file paths (relative to the current directory) or Problem
    objects; no problems means every shipped one, no solvers every solver.
    jobs: entries solved in parallel (threads). out: a .jsonl file to append
    to and resume from (entries already in it are not rerun); default a
    temporary file. Returns one dict per (problem, solver, repeat): the result
    line of ``pneuma solve`` plus key, entry_index, study, machine, date.
    """
    return _run("compare", study, jobs, out, progress)


def sweep(study: StudyLike, jobs: int = 1, out: Optional[str] = None, progress: bool = False) -> List[Record]:
    """Runs a parameter sweep as ``pneuma sweep`` does; returns its records.

    study: a sweep file path, or a dict with its keys: those of a study plus
    ``sweep: {key: [values...]}`` over problem-file keys (``horizon.N``,
    ``cost.alpha_u``...) or ``solver.KEY`` settings, optional ``modes``
    (open_loop, closed_loop) and ``closed_loop: {duration_s, settle_s,
    latency, plant}``. Each record carries ``grid`` ({key: value} of its
    point) and ``mode``. jobs, out: as in ``compare``.
    """
    return _run("sweep", study, jobs, out, progress)


def _flatten(record: Record, prefix: str = "") -> Record:
    flat: Record = {}
    for key, value in record.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            flat.update(_flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def to_dataframe(records: Iterable[Record], arrays: bool = False):
    """A pandas DataFrame of records, one row each; nested dicts become dotted
    columns (``grid.horizon.N``, ``metrics.rmse_kPa``, ``timings.solve_s``).

    The per-node lists (u, p, pdes, trace) are left out unless arrays=True.
    ImportError naming the Debian package when pandas is not installed.
    """
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - pandas is in scripts/deps.sh
        raise ImportError("pneuma.to_dataframe needs pandas (apt-get install python3-pandas)") from e
    skip = () if arrays else ("u", "p", "pdes", "trace")
    rows = []
    for r in records:
        if not isinstance(r, dict):
            raise TypeError(f"records: expected dicts, got {type(r).__name__}")
        rows.append(_flatten({k: v for k, v in r.items() if k not in skip}))
    return pd.DataFrame(rows)
