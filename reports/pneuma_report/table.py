"""Comparison rows per problem and the winner under the rule best-cost.

One row per (problem, solver[, study entry]); repeats of the same entry are
folded into the row: status, J and iterations come from the representative
line (repeat 0, else the first line), times are the median (and min) over
repeats.
"""
import json
import math
import os
from dataclasses import dataclass, field

from .values import finite, fmt_gap, fmt_ms, fmt_num, median, minimum, num

RULE_NAME = "best-cost"
FEASIBILITY_TOL = 1e-6
RULE_TEXT = ("lowest J among converged solves whose max constraint violation is at most "
             f"{FEASIBILITY_TOL:g}; when costs agree within 1e-6 relative, the faster median solve time wins")
TIE_RTOL = 1e-6


@dataclass
class Row:
    problem: str
    solver: str
    label: str  # solver, or "solver #entry" when one problem has several entries of a solver
    entry_index: object
    lines: list
    rep: dict
    status: str = ""
    status_text: str = ""
    detail: str = ""  # the fine status (status_detail): acceptable is not converged
    violation: float = math.nan
    cost: float = math.nan
    gap_pct: float = math.nan
    iterations: object = None
    ms_per_iter: float = math.nan
    total_ms_median: float = math.nan
    total_ms_min: float = math.nan
    note: str = ""
    is_winner: bool = False

    @property
    def converged(self):
        return self.status == "converged" and finite(self.cost)

    @property
    def feasible(self):
        """Within the feasibility tolerance; a line without a violation figure counts as feasible."""
        return not finite(self.violation) or self.violation <= FEASIBILITY_TOL

    def cells(self):
        """The table cells, in the order of HEADERS."""
        it = self.iterations if isinstance(self.iterations, int) and not isinstance(self.iterations, bool) else None
        return [self.problem, self.label, self.status_text, fmt_num(self.violation, ".2g"), fmt_num(self.cost),
                fmt_gap(self.gap_pct),
                "\u2014" if it is None else str(it), fmt_ms(self.ms_per_iter), fmt_ms(self.total_ms_median),
                fmt_ms(self.total_ms_min), str(len(self.lines)), self.note]


HEADERS = ["problem", "solver", "status", "max violation", "J", "gap to best J (%)", "iterations", "ms / iteration",
           "total ms (median)", "total ms (min)", "repeats", "note"]


@dataclass
class ProblemSummary:
    problem: str
    rows: list = field(default_factory=list)
    best_cost: float = math.nan
    winner: object = None  # Row or None


def _representative(lines):
    for r in lines:
        if r.get("repeat") == 0:
            return r
    return lines[0]


def _fill(row):
    rep = row.rep
    row.status = str(rep.get("status") or "unknown")
    row.detail = str(rep.get("status_detail") or row.status)
    row.violation = num(rep.get("max_constraint_violation"))
    statuses = [str(r.get("status_detail") or r.get("status") or "unknown") for r in row.lines]
    same = sum(1 for s in statuses if s == row.detail)
    row.status_text = row.detail if same == len(statuses) else f"{row.detail} ({same}/{len(statuses)})"
    row.cost = num(rep.get("cost"))
    row.iterations = rep.get("iterations")
    times = [num(r.get("solve_time_s")) * 1e3 for r in row.lines]
    per_iter = [num(r.get("time_per_iteration_s")) * 1e3 for r in row.lines]
    if row.status == "error" and all(not (t > 0) for t in times):
        times = per_iter = []  # failed before solving (FailedResultJson writes 0 s): no time to show
    row.ms_per_iter = median(per_iter)
    row.total_ms_median = median(times)
    row.total_ms_min = minimum(times)
    if row.detail != "converged":
        msg = str(rep.get("message") or rep.get("status_detail") or "")
        row.note = msg if len(msg) <= 90 else msg[:87] + "..."


def summarize(records):
    """Comparison summaries, one per problem, in order of first appearance."""
    groups = {}
    for r in records:
        # Repeats of one entry share problem, solver and settings: one row.
        k = (r["problem"], r["solver"], json.dumps(r.get("settings"), sort_keys=True))
        groups.setdefault(k, []).append(r)
    per_problem = {}
    for (problem, solver, entry), lines in groups.items():
        per_problem.setdefault(problem, []).append((solver, entry, lines))
    summaries = []
    for problem, entries in per_problem.items():
        ps = ProblemSummary(problem)
        counts = {}
        for solver, _, _ in entries:
            counts[solver] = counts.get(solver, 0) + 1
        for solver, entry, lines in entries:
            label = solver if counts[solver] == 1 else f"{solver} #{entry}"
            row = Row(problem, solver, label, entry, lines, _representative(lines))
            _fill(row)
            ps.rows.append(row)
        conv = [r for r in ps.rows if r.converged and r.feasible]
        for r in ps.rows:
            if r.converged and not r.feasible:
                r.note = f"excluded: violation {r.violation:.2g} > {FEASIBILITY_TOL:g}"
        if conv:
            ps.best_cost = min(r.cost for r in conv)
            ps.winner = pick_winner(conv)
            ps.winner.is_winner = True
            if not ps.winner.note:
                ps.winner.note = "winner"
        for r in ps.rows:
            if finite(r.cost) and finite(ps.best_cost):
                denom = abs(ps.best_cost)
                r.gap_pct = (r.cost - ps.best_cost) / denom * 100.0 if denom > 0 else (
                    0.0 if r.cost == ps.best_cost else math.nan)
        summaries.append(ps)
    return summaries


def pick_winner(converged_rows):
    """Rule best-cost: lowest J; within TIE_RTOL relative of it, the faster median time."""
    best = min(r.cost for r in converged_rows)
    tol = TIE_RTOL * max(abs(best), 1e-300)
    tied = [r for r in converged_rows if r.cost - best <= tol]
    return min(tied, key=lambda r: (r.total_ms_median if finite(r.total_ms_median) else math.inf, r.cost))


# ---------------------------------------------------------------- winner.json

@dataclass
class WinnerFile:
    path: str
    rule: str
    winners: list  # [(problem, text)]
    entries: dict = field(default_factory=dict)  # problem -> the winner's object, as written


def _describe(value):
    if isinstance(value, str):
        return value
    if isinstance(value, dict):
        head = value.get("solver") or value.get("winner") or value.get("label")
        rest = {k: v for k, v in value.items() if k not in ("solver", "winner", "label", "problem", "cost", "median_ms")
                and isinstance(v, (str, int, float, bool)) and not isinstance(v, bool)}
        extra = ", ".join(f"{k}={v:.8g}" if isinstance(v, float) else f"{k}={v}" for k, v in rest.items())
        if head is None:
            return json.dumps(value, sort_keys=True)
        return f"{head} ({extra})" if extra else str(head)
    if isinstance(value, list):
        return ", ".join(_describe(v) for v in value)
    return json.dumps(value)


def load_winner_file(candidates, stream):
    """The first readable winner.json among candidates, or None.

    Accepted shapes: {"rule": ..., "winners": {problem: solver | {solver: ...}}}
    or {"rule": ..., "winners": [{"problem": ..., "solver": ...}, ...]};
    without "winners", every other top-level key is taken as a problem.
    """
    for path in candidates:
        if not os.path.isfile(path):
            continue
        try:
            with open(path, encoding="utf-8") as f:
                data = json.load(f)
        except (OSError, ValueError) as e:
            print(f"make_report: warning: {path}: unreadable winner file ({e}); recomputing winners", file=stream)
            continue
        if not isinstance(data, dict):
            print(f"make_report: warning: {path}: winner file is not an object; recomputing winners", file=stream)
            continue
        entries = {}
        rule = data.get("rule", "(not stated)")
        rule = rule if isinstance(rule, str) else json.dumps(rule, sort_keys=True)
        w = data.get("winners", data.get("winner"))
        if w is None:
            w = {k: v for k, v in data.items() if k != "rule"}
        winners = []
        if isinstance(w, dict):
            winners = [(str(k), _describe(v), v.get("cost") if isinstance(v, dict) else None,
                        v.get("median_ms") if isinstance(v, dict) else None) for k, v in w.items()]
            entries = {str(k): v for k, v in w.items() if isinstance(v, dict)}
        elif isinstance(w, list):
            for item in w:
                if isinstance(item, dict):
                    winners.append((str(item.get("problem", "?")), _describe(item), item.get("cost"),
                                    item.get("median_ms")))
                else:
                    winners.append(("?", _describe(item), None, None))
        return WinnerFile(path, rule, winners, entries)
    return None


def winner_solver_name(text):
    """The leading solver name of a winner description ('boxddp (J=...)' -> 'boxddp')."""
    return text.split(" (", 1)[0].strip()
