"""Convergence per problem: J - J_best and the constraint violation against iteration and wall time.

One line per solver row, from the representative line's trace (repeat 0 or
the first line). An iterate whose violation exceeds the feasibility
tolerance is infeasible: its J may lie below J_best, so it is marked (red x)
and the gap line does not pass through it; it is never drawn as a converged
point at the floor. A feasible iterate below J_best is marked (v) at
|J - J_best|. Gaps of feasible iterates in [0, floor] (floor 1e-12 relative
to |J_best|) sit on that floor. Wall time is on a log axis so the
fast backends do not collapse onto t = 0. The legend's iteration count is
the table's (the line's `iterations`).
"""
import numpy as np

from .plotting import MARKERS, plt, safe_name, save
from .table import FEASIBILITY_TOL
from .values import finite, fmt_num, num

REL_FLOOR = 1e-12
VIOLATION_FLOOR = 1e-16  # zero violations sit here on the log axis


def _trace_points(line):
    """[(iteration, cost, wall time s, violation)] of the finite-cost trace entries."""
    pts = []
    trace = line.get("trace")
    if not isinstance(trace, list):
        return pts
    for i, it in enumerate(trace):
        if not isinstance(it, dict):
            continue
        cost = num(it.get("cost"))
        if not finite(cost):
            continue
        k = it.get("iteration")
        k = float(k) if finite(k) else float(i + 1)
        pts.append((k, cost, num(it.get("wall_time_s")), num(it.get("max_violation"))))
    return pts


def _legend_label(row, pts):
    it = row.iterations if isinstance(row.iterations, int) and not isinstance(row.iterations, bool) else None
    text = f"{row.label} ({row.status_text}, {it if it is not None else len(pts)} it."
    if it is not None and it != len(pts):
        text += f"; trace {len(pts)} pts"
    return text + ")"


def plot_convergence(summary, colours, out_dir):
    """Returns (file name, None) or (None, reason not drawn)."""
    series = [(row, _trace_points(row.rep)) for row in summary.rows]
    series = [(row, pts) for row, pts in series if pts]
    if not series:
        return None, "no iteration trace in any line"
    best = summary.best_cost
    best_src = "best feasible converged J"
    if not finite(best):
        feasible = [c for _, pts in series for _, c, _, v in pts if not (finite(v) and v > FEASIBILITY_TOL)]
        best = min(feasible or [c for _, pts in series for _, c, _, _ in pts])
        best_src = "lowest feasible J seen (no converged solve)"
    floor = max(abs(best), 1e-300) * REL_FLOOR

    fig, axes = plt.subplots(2, 2, figsize=(12, 7.6), sharex="col", gridspec_kw={"height_ratios": [3, 2]},
                             layout="constrained")
    (ax_it, ax_t), (ax_vit, ax_vt) = axes
    any_time = any_violation = any_infeasible = any_below = False
    for i, (row, pts) in enumerate(series):
        colour = colours.get(row.label)
        marker = MARKERS[i % len(MARKERS)]
        k = np.array([p[0] for p in pts])
        t = np.array([p[2] for p in pts]) * 1e3
        v = np.array([p[3] for p in pts])
        infeasible = np.isfinite(v) & (v > FEASIBILITY_TOL)
        gap = np.array([p[1] for p in pts]) - best
        shown = np.maximum(np.abs(gap), floor)
        below = gap < -floor  # J under J_best: not "converged", shown by its distance
        line_gap = np.where(infeasible | below, np.nan, shown)  # the line joins feasible iterates at or above J_best
        style = dict(color=colour, marker=marker, markersize=7 if len(pts) == 1 else 3, linewidth=1.4)
        timed = np.isfinite(t) & (t > 0)
        ax_it.plot(k, line_gap, label=_legend_label(row, pts), **style)
        if timed.any():
            any_time = True
            ax_t.plot(t[timed], line_gap[timed], **style)
        if infeasible.any():
            any_infeasible = True
            ax_it.plot(k[infeasible], shown[infeasible], linestyle="none", marker="x", color="#c62828",
                       markersize=6, zorder=4)
            sel = infeasible & timed
            ax_t.plot(t[sel], shown[sel], linestyle="none", marker="x", color="#c62828", markersize=6, zorder=4)
        under = below & ~infeasible
        if under.any():
            any_below = True
            ax_it.plot(k[under], shown[under], linestyle="none", marker="v", color=colour, markersize=5)
            sel = under & timed
            ax_t.plot(t[sel], shown[sel], linestyle="none", marker="v", color=colour, markersize=5)
        if np.isfinite(v).any():
            any_violation = True
            vv = np.maximum(np.nan_to_num(v, nan=np.nan), VIOLATION_FLOOR)
            ax_vit.plot(k, vv, **style)
            if timed.any():
                ax_vt.plot(t[timed], vv[timed], **style)
    if any_infeasible:
        ax_it.plot([], [], linestyle="none", marker="x", color="#c62828",
                   label=f"infeasible iterate (violation > {FEASIBILITY_TOL:g}): |J \u2212 J_best|")
    if any_below:
        ax_it.plot([], [], linestyle="none", marker="v", color="0.3",
                   label="feasible iterate below J_best: |J \u2212 J_best|")
    for ax in (ax_it, ax_t):
        ax.set_yscale("log")
        ax.axhline(floor, color="0.5", linestyle=":", linewidth=1)
        ax.set_ylabel("J \u2212 J_best (cost units)")
    for ax in (ax_vit, ax_vt):
        ax.set_yscale("log")
        ax.axhline(FEASIBILITY_TOL, color="#c62828", linestyle="--", linewidth=1)
        ax.set_ylabel("max constraint violation")
        if not any_violation:
            ax.text(0.5, 0.5, "no violation in the traces", ha="center", va="center", transform=ax.transAxes)
    ax_vit.set_xlabel("iteration")
    ax_it.set_title("gap against iteration")
    ax_vt.set_xlabel("wall time since solve start (ms, log)")
    ax_t.set_title("gap against wall time")
    ax_vit.set_title(f"constraint violation (dashed: tolerance {FEASIBILITY_TOL:g}; zero drawn at "
                     f"{VIOLATION_FLOOR:g})", fontsize=9)
    if any_time:
        ax_t.set_xscale("log")
    else:
        ax_t.text(0.5, 0.5, "no wall times in the trace", ha="center", va="center", transform=ax_t.transAxes)
    ax_it.legend(loc="best", fontsize=8)
    fig.suptitle(f"{summary.problem}: convergence (J_best = {fmt_num(best)}, {best_src}; feasible gaps "
                 f"\u2264 {floor:.1e} drawn at that floor)", fontsize=10.5)
    return save(fig, out_dir, f"convergence_{safe_name(summary.problem)}.png"), None
