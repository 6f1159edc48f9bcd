"""index.html: one self-contained page (inline CSS and a small inline script that sorts
tables by a clicked header; no external resources)."""
from html import escape

from . import closedloop
from .markdown import closed_loop_best, closed_loop_winner_rows, inputs_lines, winners_rows
from .table import HEADERS
from .values import fmt_num

CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 2em auto; max-width: 1200px;
       padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; border-bottom: 2px solid #444; padding-bottom: .2em; }
h2 { font-size: 1.25em; margin-top: 2em; border-bottom: 1px solid #bbb; }
table { border-collapse: collapse; margin: .8em 0; font-size: .9em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.winner td { background: #e8f5e9; font-weight: 600; }
tr.failed td { color: #a33; }
ul.meta { color: #555; font-size: .9em; }
p.warn, li.warn { color: #a33; }
figure { margin: 1.2em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .85em; color: #555; }
table.sortable th { cursor: pointer; }
div.wide { overflow-x: auto; }
div.wide table { font-size: .82em; }
table.sortable th:after { content: " \\2195"; color: #999; font-size: .8em; }
"""

# Sorts a table.sortable by the clicked column: numbers numerically ("\u2014" last), else as text.
SORT_JS = """
document.querySelectorAll("table.sortable").forEach(function (t) {
  t.querySelectorAll("th").forEach(function (th, col) {
    th.addEventListener("click", function () {
      var rows = Array.prototype.slice.call(t.querySelectorAll("tr")).slice(1);
      var up = th.dataset.dir !== "up"; th.dataset.dir = up ? "up" : "down";
      function key(r) { var s = r.children[col].textContent.trim(), n = parseFloat(s);
                        return isNaN(n) ? (s === "\u2014" ? [2, 0] : [1, s]) : [0, n]; }
      rows.sort(function (a, b) { var x = key(a), y = key(b);
        if (x[0] !== y[0]) return x[0] - y[0];
        return (x[1] < y[1] ? -1 : x[1] > y[1] ? 1 : 0) * (up ? 1 : -1); });
      rows.forEach(function (r) { t.appendChild(r); });
    });
  });
});
"""

NUMERIC = {"max violation", "J", "gap to best J (%)", "iterations", "ms / iteration", "total ms (median)", "total ms (min)", "repeats"}
FAILED = {"error", "diverged", "infeasible"}


def _table(headers, rows, row_classes=None, sortable=False, numeric=None):
    numeric = NUMERIC if numeric is None else numeric
    out = ['<table class="sortable">' if sortable else "<table>", "<tr>" + "".join(f"<th>{escape(h)}</th>" for h in headers) + "</tr>"]
    for i, cells in enumerate(rows):
        cls = (row_classes or [""] * len(rows))[i]
        tds = "".join(f'<td class="num">{escape(str(c))}</td>' if h in numeric else f"<td>{escape(str(c))}</td>"
                      for h, c in zip(headers, cells))
        out.append(f'<tr class="{cls}">{tds}</tr>' if cls else f"<tr>{tds}</tr>")
    out.append("</table>")
    return "\n".join(out)


def _closed_loop_columns(cp):
    """Headers and cells without the problem (the section names it) and without columns no run has."""
    hs = closedloop.headers(cp)
    cells = [closedloop.cells(r, cp.winner) for r in cp.rows]
    keep = [i for i in range(1, len(hs)) if i in (1, len(hs) - 1) or any(c[i] != "\u2014" for c in cells)]
    return [hs[i] for i in keep], [[c[i] for i in keep] for c in cells]


def _figure(fig):
    return (f'<figure><img src="{escape(fig.name)}" alt="{escape(fig.caption)}">'
            f"<figcaption>{escape(fig.caption)}</figcaption></figure>")


def render(rep):
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           "<title>Pneuma report</title>", f"<style>{CSS}</style>", "</head>", "<body>",
           "<h1>Pneuma report: solver comparison and closed-loop runs</h1>", '<ul class="meta">']
    out += [f"<li>{escape(line)}</li>" for line in inputs_lines(rep)]
    out += [f'<li class="warn">warning: {escape(w)}</li>' for w in rep.loaded.warnings]
    out.append("</ul>")
    rule, source, rows = winners_rows(rep)
    out.append('<h2 id="winners">Winners</h2>')
    if rows:
        out += [f"<p>Rule: <b>{escape(rule)}</b> ({escape(source)}).</p>",
                _table(["problem", "winner", "J", "total ms (median)"], rows)]
    elif not rep.closed_loop:
        out.append("<p>No open-loop solves.</p>")
    if rep.closed_loop:
        out += ["<p>Closed loop:</p>",
                _table(["problem", "winner", "tracking", "compute"], closed_loop_winner_rows(rep),
                       ["winner" if cp.winner else "" for cp in rep.closed_loop])]
    links = [f'<a href="#p-{escape(ps.problem)}">{escape(ps.problem)}</a>' for ps in rep.summaries]
    links += [f'<a href="#cl-{escape(cp.problem)}">{escape(cp.problem)} (closed loop)</a>' for cp in rep.closed_loop]
    if links:
        out.append("<p>Sections: " + ", ".join(links) + "</p>")
    for cp in rep.closed_loop:
        hs, rows = _closed_loop_columns(cp)
        out += [f'<h2 id="cl-{escape(cp.problem)}">Closed loop {escape(cp.problem)}</h2>',
                f"<p>{escape(closed_loop_best(cp))} Click a header to sort.</p>",
                '<div class="wide">' + _table(
                    hs, rows,
                    ["winner" if r is cp.winner else ("failed" if r.outcome != "completed" else "") for r in cp.rows],
                    sortable=True, numeric=set(closedloop.headers(cp)[3:-1])) + "</div>"]
        out += [_figure(f) for f in rep.closed_loop_figures.get(cp.problem, [])]
    for ps in rep.summaries:
        out += [f'<h2 id="p-{escape(ps.problem)}">Problem {escape(ps.problem)}</h2>',
                f"<p>Best converged J: {escape(fmt_num(ps.best_cost))}; gap = (J &minus; J_best) / |J_best| &middot; "
                "100. Times: median (and min) over repeats.</p>"]
        classes = ["winner" if r.is_winner else ("failed" if r.status in FAILED else "") for r in ps.rows]
        out.append(_table(HEADERS, [r.cells() for r in ps.rows], classes))
        out += [_figure(f) for f in rep.problem_figures.get(ps.problem, [])]
    if rep.sweep_figures:
        out.append('<h2 id="sweeps">Sweeps</h2>')
        out += [_figure(f) for f in rep.sweep_figures]
    if rep.skipped:
        out += ['<h2 id="not-drawn">Figures not drawn</h2>', "<ul>"]
        out += [f"<li>{escape(s)}</li>" for s in rep.skipped] + ["</ul>"]
    out += [f"<script>{SORT_JS}</script>", "</body>", "</html>"]
    return "\n".join(out) + "\n"
