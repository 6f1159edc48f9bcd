"""Convergence per problem: J - J_best against iteration and wall time (log y).

One line per solver row, from the representative line's trace (repeat 0 or
the first line). Gaps at or below a floor (1e-12 relative to |J_best|) are
drawn at the floor so the log scale holds converged iterates and iterates
below J_best (e.g. infeasible ones).
"""
from .plotting import MARKERS, plt, safe_name, save
from .values import finite, fmt_num, num

REL_FLOOR = 1e-12


def _trace_points(line):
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
        pts.append((k, cost, num(it.get("wall_time_s"))))
    return pts


def plot_convergence(summary, colours, out_dir):
    """Returns (file name, None) or (None, reason not drawn)."""
    series = [(row, _trace_points(row.rep)) for row in summary.rows]
    series = [(row, pts) for row, pts in series if pts]
    if not series:
        return None, "no iteration trace in any line"
    best = summary.best_cost
    best_src = "best converged J"
    if not finite(best):
        candidates = [c for _, pts in series for _, c, _ in pts] + [r.cost for r in summary.rows if finite(r.cost)]
        best = min(candidates)
        best_src = "lowest J seen (no converged solve)"
    floor = max(abs(best), 1e-300) * REL_FLOOR

    fig, (ax_it, ax_t) = plt.subplots(1, 2, figsize=(11, 4.3))
    any_time = False
    for i, (row, pts) in enumerate(series):
        gaps = [max(c - best, floor) for _, c, _ in pts]
        style = dict(color=colours.get(row.label), marker=MARKERS[i % len(MARKERS)],
                     markersize=7 if len(pts) == 1 else 3, linewidth=1.4,
                     label=f"{row.label} ({row.status}, {len(pts)} it.)")
        ax_it.plot([k for k, _, _ in pts], gaps, **style)
        tpts = [(t * 1e3, g) for (_, _, t), g in zip(pts, gaps) if finite(t)]
        if tpts:
            any_time = True
            ax_t.plot([t for t, _ in tpts], [g for _, g in tpts], **style)
    for ax in (ax_it, ax_t):
        ax.set_yscale("log")
        ax.axhline(floor, color="0.5", linestyle=":", linewidth=1)
        ax.set_ylabel("J \u2212 J_best (cost units)")
    ax_it.set_xlabel("iteration")
    ax_it.set_title("gap against iteration")
    ax_t.set_xlabel("wall time since solve start (ms)")
    ax_t.set_title("gap against wall time")
    if not any_time:
        ax_t.text(0.5, 0.5, "no wall times in the trace", ha="center", va="center", transform=ax_t.transAxes)
    ax_it.legend(loc="best")
    fig.suptitle(f"{summary.problem}: convergence (J_best = {fmt_num(best)}, {best_src}; "
                 f"gaps \u2264 {floor:.1e} drawn at that floor)", fontsize=10.5)
    fig.tight_layout()
    return save(fig, out_dir, f"convergence_{safe_name(summary.problem)}.png"), None

