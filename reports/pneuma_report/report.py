"""The pipeline: load -> summarize -> draw -> write report.md and index.html."""
import json
import os
import sys
from dataclasses import dataclass, field

from . import closedloop, convergence, html, markdown, sweeps, table, trajectories
from .load import LoadError, is_sweep, load_results
from .plotting import colour_map
from .plotting import Figure

MANIFEST = ".pneuma_report_figures"


@dataclass
class Report:
    loaded: object
    summaries: list
    winner_file: object  # table.WinnerFile or None
    problem_figures: dict = field(default_factory=dict)  # problem -> [Figure]
    sweep_figures: list = field(default_factory=list)
    closed_loop: list = field(default_factory=list)  # [closedloop.ClProblem]
    closed_loop_figures: dict = field(default_factory=dict)  # problem -> [Figure]
    skipped: list = field(default_factory=list)
    n_sweep_lines: int = 0
    study: list = field(default_factory=list)  # [(label, value)]


def _study_info(records):
    info = []
    first = next((r for r in records if isinstance(r.get("study"), dict)), None)
    if first:
        s = first["study"]
        info.append(("study", f"{s.get('name', '?')} (hash {s.get('hash', '?')}, {s.get('n_entries', '?')} entries)"))
    for key, label in (("git_revision", "git revision"), ("date", "date")):
        vals = sorted({str(r[key]) for r in records if r.get(key) is not None})
        if vals:
            info.append((label, ", ".join(vals[:3]) + (" ..." if len(vals) > 3 else "")))
    machines = sorted({f"{r['machine'].get('cpu', '?')} ({r['machine'].get('cores', '?')} cores)"
                       for r in records if isinstance(r.get("machine"), dict)})
    if machines:
        info.append(("machine", "; ".join(machines[:3])))
    return info


def _remove_previous_figures(out_dir):
    """Delete the figures this tool wrote last time into out_dir (and only those)."""
    path = os.path.join(out_dir, MANIFEST)
    try:
        with open(path, encoding="utf-8") as f:
            names = json.load(f)
    except (OSError, ValueError):
        return
    for name in names if isinstance(names, list) else []:
        if isinstance(name, str) and name.endswith(".png") and os.path.basename(name) == name:
            try:
                os.remove(os.path.join(out_dir, name))
            except OSError:
                pass


def winner_candidates(paths, out_dir):
    """Winner files: <stem>.winner.json beside each results file, then winner.json there and in out_dir."""
    out = []
    for p in paths:
        stem = os.path.splitext(os.path.abspath(p))[0]
        out.append(stem + ".winner.json")
    out.append(os.path.join(os.path.dirname(os.path.abspath(paths[0])), "winner.json"))
    out.append(os.path.join(out_dir, "winner.json"))
    return out


def build_report(paths, out_dir, stream=sys.stderr, pareto=None):
    """Writes out_dir/report.md, out_dir/index.html and the figures; returns the index.html path.

    Raises sweeps.ParetoError before writing anything when `pareto` ('X,Y') names an unknown metric."""
    loaded = load_results(paths, stream)
    if not loaded.records:
        raise LoadError("no result line could be read from " + ", ".join(paths))
    sweep_lines = [r for r in loaded.records if is_sweep(r)]
    if pareto:
        sweeps.check_pareto(pareto, sweep_lines)
    os.makedirs(out_dir, exist_ok=True)
    _remove_previous_figures(out_dir)

    # A closed-loop line is a run (no J, no convergence): its own section, never a solve row.
    compare = [r for r in loaded.records if not is_sweep(r) and not closedloop.is_closed_loop(r)]
    closed = [r for r in loaded.records if closedloop.is_closed_loop(r)]
    summaries = table.summarize(compare)
    winner_file = table.load_winner_file(winner_candidates(paths, out_dir), stream)
    if winner_file:
        names = {}
        for problem, text, _cost, _ms in winner_file.winners:
            names.setdefault(problem, set()).add(table.winner_solver_name(text))
        for ps in summaries:
            for row in ps.rows:
                row.is_winner = row.label in names.get(ps.problem, set()) or row.solver in names.get(ps.problem, set())
                if row.note == "winner" and not row.is_winner:
                    row.note = ""
                elif row.is_winner and not row.note:
                    row.note = "winner"

    rep = Report(loaded, summaries, winner_file, n_sweep_lines=len(sweep_lines), study=_study_info(loaded.records))
    rep.closed_loop = closedloop.summarize(closed)
    closedloop.choose_winners(rep.closed_loop, winner_file)
    colours = colour_map([row.label for ps in summaries for row in ps.rows] + [r["solver"] for r in sweep_lines] +
                         [row.label for cp in rep.closed_loop for row in cp.rows])
    for ps in summaries:
        figs = rep.problem_figures.setdefault(ps.problem, [])
        name, why = convergence.plot_convergence(ps, colours, out_dir)
        if name:
            figs.append(Figure(name, f"{ps.problem}: J \u2212 J_best and the max constraint violation against "
                                     "iteration and wall time (log scales); infeasible iterates marked x."))
        else:
            rep.skipped.append(f"convergence for {ps.problem}: {why}")
        name, why = trajectories.plot_trajectories(ps, colours, out_dir)
        if name:
            figs.append(Figure(name, f"{ps.problem}: pressure p and reference p_des (kPa), command u (V); "
                                     "a joint's angle and target (rad) on top."))
        else:
            rep.skipped.append(f"trajectories for {ps.problem}: {why}")
    for cp in rep.closed_loop:
        figs, skipped = closedloop.plot_problem(cp, colours, out_dir)
        rep.closed_loop_figures[cp.problem] = figs
        rep.skipped += skipped
    rep.sweep_figures, skipped = sweeps.plot_sweeps(sweep_lines, colours, out_dir, pareto)
    rep.skipped += skipped

    written = [f.name for figs in rep.problem_figures.values() for f in figs] + [f.name for f in rep.sweep_figures]
    written += [f.name for figs in rep.closed_loop_figures.values() for f in figs]
    with open(os.path.join(out_dir, MANIFEST), "w", encoding="utf-8") as f:
        json.dump(written, f)
    with open(os.path.join(out_dir, "report.md"), "w", encoding="utf-8") as f:
        f.write(markdown.render(rep))
    index = os.path.join(out_dir, "index.html")
    with open(index, "w", encoding="utf-8") as f:
        f.write(html.render(rep))
    return index
