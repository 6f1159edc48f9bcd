"""report.md: the same content as index.html, in Markdown."""
from . import closedloop
from .table import HEADERS, RULE_NAME, RULE_TEXT
from .values import fmt_ms, fmt_num


def _row(cells):
    return "| " + " | ".join(str(c).replace("|", "\\|").replace("\n", " ") for c in cells) + " |"


def winners_rows(rep):
    """[(problem, winner, J, total ms)] and the rule text, from winner.json or recomputed.

    Closed-loop winners of the file are left to closed_loop_winner_rows."""
    if rep.winner_file:
        wf = rep.winner_file
        closed = {p for p, e in wf.entries.items() if str(e.get("mode", "")).startswith("closed_loop")}
        return wf.rule, f"from {wf.path}", [
            (p, w, fmt_num(c) if isinstance(c, (int, float)) else "\u2014",
             fmt_ms(m) if isinstance(m, (int, float)) else "\u2014") for p, w, c, m in wf.winners if p not in closed]
    rows = []
    for ps in rep.summaries:
        if ps.winner:
            rows.append((ps.problem, ps.winner.label, fmt_num(ps.winner.cost), fmt_ms(ps.winner.total_ms_median)))
        else:
            rows.append((ps.problem, "none (no converged feasible solve)", "\u2014", "\u2014"))
    return f"{RULE_NAME}: {RULE_TEXT}", "recomputed from the open-loop result lines", rows


def _run_text(cp, r):
    return (f"{r.label} ({fmt_num(r.error, '.4g')} {cp.unit}, compute p50 "
            f"{fmt_num(r.values.get('compute_ms_p50'), '.3g')} ms, {fmt_num(r.values.get('deadline_misses'), '.0f')} "
            f"deadline misses)")


def closed_loop_best(cp):
    """Two sentences: the problem's winner (and its rule), and the lowest-error run when that is another."""
    if cp.best is None:
        return "No run completed with a tracking error."
    if cp.winner is None:
        text = f"Winner: none ({cp.winner_source}). Lowest tracking RMSE: {_run_text(cp, cp.best)}."
    else:
        text = f"Winner: {_run_text(cp, cp.winner)} ({cp.winner_source})."
        if cp.best is not cp.winner:
            text += f" Lowest tracking RMSE of all runs: {_run_text(cp, cp.best)}."
    return text + " Sorted by RMSE; ratio = RMSE / lowest RMSE."


def closed_loop_winner_rows(rep):
    """Winners-table rows of the closed-loop problems: (problem, winner, RMSE, compute p50)."""
    rows = []
    for cp in rep.closed_loop:
        if cp.winner is None:
            rows.append((cp.problem + " (closed loop)", f"none ({cp.winner_source})", "\u2014", "\u2014"))
        else:
            w = cp.winner
            rows.append((cp.problem + " (closed loop)", f"{w.label} ({cp.winner_source})",
                         f"RMSE {fmt_num(w.error, '.4g')} {cp.unit}",
                         f"compute p50 {fmt_num(w.values.get('compute_ms_p50'), '.3g')} ms"))
    return rows


def inputs_lines(rep):
    ld = rep.loaded
    out = [f"inputs: {', '.join(ld.files)}",
           f"result lines read: {len(ld.records)} ({rep.n_sweep_lines} sweep lines); "
           f"skipped unparsable: {ld.n_skipped}; duplicates dropped (same key): {ld.n_duplicates}"]
    out += [f"{k}: {v}" for k, v in rep.study]
    return out


def render(rep):
    out = ["# Pneuma report: solver comparison and closed-loop runs", ""]
    out += [f"- {line}" for line in inputs_lines(rep)]
    for w in rep.loaded.warnings:
        out.append(f"- warning: {w}")
    out += ["", "## Winners", ""]
    rule, source, rows = winners_rows(rep)
    if rows:
        out += [f"Rule: {rule} ({source}).", ""]
        out += [_row(["problem", "winner", "J", "total ms (median)"]), _row(["---"] * 4)]
        out += [_row(r) for r in rows]
    elif not rep.closed_loop:
        out += ["No open-loop solves."]
    if rep.closed_loop:
        out += ["", "Closed loop:", "", _row(["problem", "winner", "tracking", "compute"]), _row(["---"] * 4)]
        out += [_row(r) for r in closed_loop_winner_rows(rep)]
    for cp in rep.closed_loop:
        out += ["", f"## Closed loop {cp.problem}", "", closed_loop_best(cp), ""]
        hs = closedloop.headers(cp)
        out += [_row(hs), _row(["---"] * len(hs))]
        out += [_row(closedloop.cells(r, cp.winner)) for r in cp.rows]
        for fig in rep.closed_loop_figures.get(cp.problem, []):
            out += ["", f"![{fig.caption}]({fig.name})"]
    for ps in rep.summaries:
        out += ["", f"## Problem {ps.problem}", "",
                f"Best converged J: {fmt_num(ps.best_cost)}; gap = (J \u2212 J_best) / |J_best| \u00b7 100.", ""]
        out += [_row(HEADERS), _row(["---"] * len(HEADERS))]
        out += [_row(r.cells()) for r in ps.rows]
        for fig in rep.problem_figures.get(ps.problem, []):
            out += ["", f"![{fig.caption}]({fig.name})"]
    if rep.sweep_figures:
        out += ["", "## Sweeps", ""]
        for fig in rep.sweep_figures:
            out += [f"![{fig.caption}]({fig.name})", ""]
    if rep.skipped:
        out += ["", "## Figures not drawn", ""]
        out += [f"- {s}" for s in rep.skipped]
    return "\n".join(out).rstrip() + "\n"
