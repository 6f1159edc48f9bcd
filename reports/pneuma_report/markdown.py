"""report.md: the same content as index.html, in Markdown."""
from . import closedloop
from .table import HEADERS, RULE_NAME, RULE_TEXT
from .values import fmt_ms, fmt_num


def _row(cells):
    return "| " + " | ".join(str(c).replace("|", "\\|").replace("\n", " ") for c in cells) + " |"


def winners_rows(rep):
    """[(problem, winner, J, total ms)] and the rule text, from winner.json or recomputed."""
    if rep.winner_file:
        return rep.winner_file.rule, f"from {rep.winner_file.path}", [
            (p, w, fmt_num(c) if isinstance(c, (int, float)) else "\u2014",
             fmt_ms(m) if isinstance(m, (int, float)) else "\u2014") for p, w, c, m in rep.winner_file.winners]
    rows = []
    for ps in rep.summaries:
        if ps.winner:
            rows.append((ps.problem, ps.winner.label, fmt_num(ps.winner.cost), fmt_ms(ps.winner.total_ms_median)))
        else:
            rows.append((ps.problem, "none (no converged feasible solve)", "\u2014", "\u2014"))
    return f"{RULE_NAME}: {RULE_TEXT}", "recomputed from the open-loop result lines", rows


def closed_loop_best(cp):
    """One sentence: the lowest-error run of a problem."""
    if cp.best is None:
        return "No run completed with a tracking error."
    b = cp.best
    return (f"Lowest tracking RMSE: {b.label} ({fmt_num(b.error, '.4g')} {cp.unit}, compute p50 "
            f"{fmt_num(b.values.get('compute_ms_p50'), '.3g')} ms, {fmt_num(b.values.get('deadline_misses'), '.0f')} "
            f"deadline misses). Sorted by RMSE; ratio = RMSE / lowest RMSE.")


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
    if rows or rep.winner_file:
        out += [f"Rule: {rule} ({source}).", ""]
        out += [_row(["problem", "winner", "J", "total ms (median)"]), _row(["---"] * 4)]
        out += [_row(r) for r in rows]
    else:
        out += ["No open-loop solves; closed-loop runs are ranked by tracking error under Closed loop."]
    for cp in rep.closed_loop:
        out += ["", f"## Closed loop {cp.problem}", "", closed_loop_best(cp), ""]
        hs = closedloop.headers(cp)
        out += [_row(hs), _row(["---"] * len(hs))]
        out += [_row(closedloop.cells(r)) for r in cp.rows]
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
