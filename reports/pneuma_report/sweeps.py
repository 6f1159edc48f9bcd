"""Sweep figures that follow the grid's own axes, and Pareto plots.

Lines are grouped by (problem, solver, mode, plant); the group's axes are
its grid keys with more than one value (keys with one value are stated as
fixed). Repeats of one grid point fold by their median.
  one axis   line plots of each metric against it (log axes where values span decades)
  two axes   a heat map per metric: key names and values on the axes, the value in
             each cell, the colour bar labelled with the metric and its unit
  more       per metric (error, compute) one heat map per pair of axes with the
             others at the best point (lowest error), and a parallel-coordinates view
Colour scales: a spread below SMALL_SPREAD of the largest magnitude is drawn on a
scale from 0, so near-equal values look near-equal; the spread is in the title.

Pareto: one plot per (problem, mode, plant) over every solver and grid
point, axes picked by --pareto X,Y (metric names) or by default: error
against command effort when the grid sweeps cost weights, error against
compute time otherwise (open loop: J against solve time). The front's
points are labelled with their grid values in a column beside the plot,
so labels never overlap.
"""
import math
from dataclasses import dataclass

import numpy as np
from matplotlib.colors import LogNorm, Normalize

from .closedloop import is_closed_loop, metric as cl_metric
from .plotting import MARKERS, Figure, plt, safe_name, save
from .values import finite, get_path, median, num

SMALL_SPREAD = 0.10


class ParetoError(ValueError):
    """--pareto names a metric no sweep line has."""


@dataclass
class Metric:
    key: str
    name: str
    unit: str


CLOSED_METRICS = [Metric("rmse", "tracking RMSE", "ERR"), Metric("max_error", "max tracking error", "ERR"),
                  Metric("command_total_variation", "command total variation", "V"),
                  Metric("compute_ms_p50", "compute p50", "ms"), Metric("compute_ms_p99", "compute p99", "ms"),
                  Metric("deadline_misses", "deadline misses", "ticks")]
OPEN_METRICS = [Metric("cost", "cost J", "cost units"), Metric("solve_ms", "solve time", "ms"),
                Metric("iterations", "iterations", "count"),
                Metric("max_constraint_violation", "max constraint violation", "")]
# Names --pareto accepts besides any metrics.* key or numeric top-level field.
ALIASES = {"rmse_kPa": "rmse", "angle_rmse_rad": "rmse", "J": "cost", "solve_time_ms": "solve_ms",
           "max_error_kPa": "max_error"}


def mode_of(rec):
    m = rec.get("mode")
    if isinstance(m, str) and m:
        return m
    return "closed_loop" if is_closed_loop(rec) else "open_loop"


def value(rec, key):
    key = ALIASES.get(key, key)
    if key == "solve_ms":
        return num(rec.get("solve_time_s")) * 1e3
    if key == "cost":
        return num(rec.get("cost"))
    if mode_of(rec).startswith("closed_loop") or isinstance(rec.get("metrics"), dict):
        v = cl_metric(rec, key)
        if finite(v):
            return v
    return num(rec.get(key))


def error_unit(records):
    for r in records:
        if finite(num(get_path(r, "metrics", "angle_rmse_rad"))):
            return "rad"
    return "kPa"


def metrics_for(mode, records):
    unit = error_unit(records)
    base = CLOSED_METRICS if mode.startswith("closed_loop") else OPEN_METRICS
    return [Metric(m.key, m.name, unit if m.unit == "ERR" else m.unit) for m in base]


def label_of(m):
    return f"{m.name} ({m.unit})" if m.unit else m.name


def _sortable(v):
    return (0, float(v), "") if finite(v) else (1, 0.0, str(v))


@dataclass
class Group:
    problem: str
    solver: str
    mode: str
    plant: str
    records: list
    keys: list  # every grid key, in the grid's order
    values: dict  # key -> sorted distinct values

    @property
    def varied(self):
        return [k for k in self.keys if len(self.values[k]) > 1]

    @property
    def fixed(self):
        return [(k, self.values[k][0]) for k in self.keys if len(self.values[k]) == 1]

    def title(self):
        what = " ".join(x for x in (self.problem, self.solver, self.mode.replace("_", "-"), self.plant) if x)
        if self.fixed:
            what += " [" + ", ".join(f"{k}={v}" for k, v in self.fixed) + "]"
        return what

    def points(self):
        """{grid value tuple (over varied keys): [records]}"""
        out = {}
        for r in self.records:
            out.setdefault(tuple(_hashable(r["grid"].get(k)) for k in self.varied), []).append(r)
        return out

    def table(self, key):
        """{point: median of metric key over the point's repeats}"""
        return {p: median(value(r, key) for r in recs) for p, recs in self.points().items()}


def _hashable(v):
    return v if isinstance(v, (int, float, str, bool)) or v is None else str(v)


def collect(records):
    groups = {}
    for r in records:
        k = (r["problem"], r["solver"], mode_of(r), str(r.get("plant") or ""))
        groups.setdefault(k, []).append(r)
    out = []
    for (problem, solver, mode, plant), recs in groups.items():
        keys = []
        for r in recs:
            for k in r["grid"]:
                if k not in keys:
                    keys.append(k)
        values = {k: sorted({_hashable(r["grid"].get(k)) for r in recs}, key=_sortable) for k in keys}
        out.append(Group(problem, solver, mode, plant, recs, keys, values))
    return sorted(out, key=lambda g: (g.problem, g.mode, g.plant, g.solver))


def _fmt(v):
    if not finite(v):
        return "n/a"
    a = abs(v)
    if a != 0 and (a >= 1e5 or a < 1e-3):
        return f"{v:.3g}"
    return f"{v:.4g}" if a < 100 else f"{v:.1f}"


def cell_format(values):
    """A formatter for one map's cells: enough decimals that its spread shows (5.000 vs 5.002)."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return _fmt
    spread, big = float(v.max() - v.min()), float(np.abs(v).max())
    if spread == 0 or big == 0 or big >= 1e5 or spread / big > SMALL_SPREAD:
        return _fmt
    decimals = min(8, max(0, 1 - int(math.floor(math.log10(spread)))))
    return lambda x: f"{x:.{decimals}f}" if finite(x) else "n/a"


def colour_scale(values, unit=""):
    """(norm, note): log when positive values span decades; from 0 when the spread is small."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return Normalize(0, 1), ""
    lo, hi = float(v.min()), float(v.max())
    big = max(abs(lo), abs(hi))
    if lo > 0 and hi / lo > 30:
        return LogNorm(lo, hi), f"log colour scale {_fmt(lo)}\u2013{_fmt(hi)}"
    if big == 0 or hi - lo <= SMALL_SPREAD * big:
        spread = hi - lo
        pct = spread / big * 100 if big > 0 else 0.0
        base_lo, base_hi = (0.0, hi) if lo >= 0 else ((lo, 0.0) if hi <= 0 else (lo, hi))
        if base_lo == base_hi:
            base_lo, base_hi = (0.0, 1.0) if base_lo == 0 else (base_lo - 0.5, base_hi + 0.5)
        u = f" {unit}" if unit else ""
        return Normalize(base_lo, base_hi), f"spread {_fmt(spread)}{u} ({pct:.2g} %): colour from 0"
    return Normalize(lo, hi), f"colour {_fmt(lo)}\u2013{_fmt(hi)}"


def _ticks(vals):
    return [str(v) for v in vals]


def heat(ax, fig, Z, xvals, yvals, xkey, ykey, m):
    cmap = plt.get_cmap("viridis").copy()
    cmap.set_bad("0.85")
    norm, note = colour_scale(Z, m.unit)
    fmt = cell_format(Z)
    im = ax.imshow(np.ma.masked_invalid(Z), origin="lower", aspect="auto", cmap=cmap, norm=norm)
    ax.set_xticks(range(len(xvals)))
    ax.set_xticklabels(_ticks(xvals), rotation=30 if len(xvals) > 5 else 0)
    ax.set_yticks(range(len(yvals)))
    ax.set_yticklabels(_ticks(yvals))
    ax.set_xlabel(xkey)
    ax.set_ylabel(ykey)
    ax.set_title(f"{m.name}\n({note})" if note else m.name, fontsize=9.5)
    ax.grid(False)
    for i in range(len(yvals)):
        for j in range(len(xvals)):
            z = Z[i, j]
            if np.isfinite(z):
                shade = norm(z)
                colour = "white" if (np.ma.is_masked(shade) or shade < 0.55) else "black"
                ax.text(j, i, fmt(z), ha="center", va="center", fontsize=9, color=colour)
            else:
                ax.text(j, i, "n/a", ha="center", va="center", fontsize=8, color="0.3")
    fig.colorbar(im, ax=ax, label=label_of(m))


def _grid_matrix(table, varied, xkey, ykey, xvals, yvals, at):
    """Z[y, x] of table with the other varied keys at the values of point `at`."""
    Z = np.full((len(yvals), len(xvals)), np.nan)
    ix, iy = varied.index(xkey), varied.index(ykey)
    for p, v in table.items():
        if all(p[i] == at[i] for i in range(len(varied)) if i not in (ix, iy)):
            Z[yvals.index(p[iy]), xvals.index(p[ix])] = v
    return Z


def _log_axis(vals):
    v = [float(x) for x in vals if finite(x)]
    return len(v) == len(vals) and v and min(v) > 0 and max(v) / min(v) > 30


def _best_point(group, metrics):
    err = group.table(metrics[0].key)
    ok = {p: v for p, v in err.items() if finite(v)}
    return min(ok, key=ok.get) if ok else next(iter(err), None)


def _name(group, suffix=""):
    parts = ["sweep", group.problem, group.solver, group.mode]
    if group.plant:
        parts.append(group.plant)
    return "_".join(safe_name(p) for p in parts) + suffix + ".png"


def plot_group(group, out_dir):
    varied, metrics = group.varied, metrics_for(group.mode, group.records)
    what = group.title()
    metrics = [m for m in metrics if any(finite(v) for v in group.table(m.key).values())]
    if not varied:
        return [], [f"sweep figure {what}: the grid has one point"]
    if not metrics:
        return [], [f"sweep figure {what}: no metric values"]
    axes_text = " \u00d7 ".join(varied)
    if len(varied) == 1:
        key = varied[0]
        xs = group.values[key]
        numeric = all(finite(x) for x in xs)
        cols = min(3, len(metrics))
        rows = math.ceil(len(metrics) / cols)
        fig, axs = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.6 * rows), layout="constrained", squeeze=False)
        for ax, m in zip(axs.flat, metrics):
            t = group.table(m.key)
            ys = [t.get((x,), math.nan) for x in xs]
            pos = xs if numeric else list(range(len(xs)))
            ax.plot(pos, ys, marker="o", linewidth=1.4)
            for x, y in zip(pos, ys):
                if finite(y):
                    ax.annotate(_fmt(y), (x, y), textcoords="offset points", xytext=(0, 5), ha="center", fontsize=7)
            if numeric and _log_axis(xs):
                ax.set_xscale("log")
            if not numeric:
                ax.set_xticks(pos)
                ax.set_xticklabels(_ticks(xs))
            if _log_axis([y for y in ys if finite(y)]):
                ax.set_yscale("log")
            ax.set_xlabel(key)
            ax.set_ylabel(label_of(m))
            ax.set_title(m.name)
        for ax in list(axs.flat)[len(metrics):]:
            ax.set_visible(False)
        fig.suptitle(f"sweep: {what} \u2014 metrics against {key} (median over repeats)", fontsize=10.5)
        return [Figure(save(fig, out_dir, _name(group)), f"Sweep {what}: each metric against {key}.")], []
    if len(varied) == 2:
        xkey, ykey = varied[1], varied[0]
        xvals, yvals = group.values[xkey], group.values[ykey]
        cols = min(2, len(metrics))  # two per row: cells stay legible when the page scales the figure
        rows = math.ceil(len(metrics) / cols)
        w = max(5.2, 1.1 * len(xvals) + 2.6)
        fig, axs = plt.subplots(rows, cols, figsize=(w * cols, (0.5 * len(yvals) + 2.6) * rows),
                                layout="constrained", squeeze=False)
        for ax, m in zip(axs.flat, metrics):
            heat(ax, fig, _grid_matrix(group.table(m.key), varied, xkey, ykey, xvals, yvals, ()), xvals, yvals,
                 xkey, ykey, m)
        for ax in list(axs.flat)[len(metrics):]:
            ax.set_visible(False)
        fig.suptitle(f"sweep: {what} \u2014 {axes_text}, one heat map per metric (median over repeats; "
                     "grey = no value)", fontsize=10.5)
        return [Figure(save(fig, out_dir, _name(group)),
                       f"Sweep {what}: heat maps over {ykey} \u00d7 {xkey}, one per metric.")], []
    # Three or more axes: each pair with the others at the best point, then parallel coordinates.
    best = _best_point(group, metrics)
    pairs = [(varied[j], varied[i]) for i in range(len(varied)) for j in range(i + 1, len(varied))]
    figures = []
    fixed_text = ", ".join(f"{k}={v}" for k, v in zip(varied, best)) if best else "?"
    for m in [metrics[0]] + [m for m in metrics if m.key in ("compute_ms_p50", "solve_ms")][:1]:
        cols = min(3, len(pairs))
        rows = math.ceil(len(pairs) / cols)
        fig, axs = plt.subplots(rows, cols, figsize=(5.4 * cols, 4.2 * rows), layout="constrained", squeeze=False)
        table = group.table(m.key)
        for ax, (xkey, ykey) in zip(axs.flat, pairs):
            xvals, yvals = group.values[xkey], group.values[ykey]
            heat(ax, fig, _grid_matrix(table, varied, xkey, ykey, xvals, yvals, best), xvals, yvals, xkey, ykey, m)
        for ax in list(axs.flat)[len(pairs):]:
            ax.set_visible(False)
        fig.suptitle(f"sweep: {what} \u2014 {m.name} per pair of axes, the others at the best point "
                     f"({fixed_text})", fontsize=10.5)
        figures.append(Figure(save(fig, out_dir, _name(group, f"_{safe_name(m.key)}_pairs")),
                              f"Sweep {what}: {m.name} over each pair of {axes_text}, others at the best point."))
    figures.append(Figure(save(_parallel(group, varied, metrics[0], what), out_dir, _name(group, "_parallel")),
                          f"Sweep {what}: parallel coordinates over {axes_text}, coloured by {metrics[0].name}."))
    return figures, []


def _parallel(group, varied, m, what):
    table = group.table(m.key)
    cols = varied + [label_of(m)]
    fig, ax = plt.subplots(figsize=(2.2 * len(cols) + 2, 4.8), layout="constrained")
    vals = np.array([v for v in table.values() if finite(v)])
    norm, note = colour_scale(vals) if vals.size else (Normalize(0, 1), "")
    cmap = plt.get_cmap("viridis")
    lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 1.0)
    for p, v in sorted(table.items(), key=lambda kv: -kv[1] if finite(kv[1]) else math.inf):
        ys = [group.values[k].index(x) / max(1, len(group.values[k]) - 1) for k, x in zip(varied, p)]
        ys.append((v - lo) / (hi - lo) if finite(v) and hi > lo else 0.5)
        ax.plot(range(len(cols)), ys, color=cmap(norm(v)) if finite(v) else "0.7", linewidth=1.3, alpha=0.85)
    for i, k in enumerate(varied):
        n = len(group.values[k])
        for j, x in enumerate(group.values[k]):
            ax.text(i, j / max(1, n - 1), f" {x}", fontsize=7.5, va="center")
    ax.text(len(cols) - 1, 0, f" {_fmt(lo)}", fontsize=7.5, va="center")
    ax.text(len(cols) - 1, 1, f" {_fmt(hi)}", fontsize=7.5, va="center")
    ax.set_xticks(range(len(cols)))
    ax.set_xticklabels(cols)
    ax.set_yticks([])
    ax.set_title(f"parallel coordinates: {what}\n(colour: {m.name}; {note})", fontsize=9.5)
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, label=label_of(m))
    return fig


# ---------------------------------------------------------------- Pareto

def pareto_front(points):
    """Indices of the non-dominated points (minimise both x and y)."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best_y = [], math.inf
    for i in order:
        if points[i][1] < best_y:
            front.append(i)
            best_y = points[i][1]
    return front


def default_axes(mode, records):
    """(x, y) metric keys: error against command effort for weight sweeps, else against compute."""
    if not mode.startswith("closed_loop"):
        return "solve_ms", "cost"
    keys = {k for r in records for k in r["grid"]}
    if keys and all(k.startswith("cost.") for k in keys if not k.startswith("solver.")) and \
            any(k.startswith("cost.") for k in keys):
        return "command_total_variation", "rmse"
    return "compute_ms_p50", "rmse"


def _metric_label(key, mode, records):
    key = ALIASES.get(key, key)
    for m in metrics_for(mode, records) + metrics_for("open_loop", records):
        if m.key == key:
            return label_of(m)
    return key


def check_pareto(spec, records):
    """(x, y) from 'X,Y'; raises ParetoError unless both are metrics some sweep line has."""
    if not records:
        raise ParetoError("--pareto: there are no sweep lines (lines with `grid`) to plot")
    parts = [p.strip() for p in spec.split(",")]
    if len(parts) != 2 or not all(parts):
        raise ParetoError(f"--pareto: expected two metric names X,Y, got '{spec}'")
    known = sorted({k for r in records for k in (r.get("metrics") or {})} | set(ALIASES) |
                   {"solve_ms", "cost", "rmse", "max_error", "valve_range_pct"})
    for p in parts:
        if not any(finite(value(r, p)) for r in records):
            raise ParetoError(f"--pareto: '{p}' is not a metric of these sweep lines; known: {', '.join(known)}")
    return parts[0], parts[1]


def plot_pareto(groups, colours, out_dir, axes=None):
    figures, skipped = [], []
    kinds = {}
    for g in groups:
        kinds.setdefault((g.problem, g.mode, g.plant), []).append(g)
    for (problem, mode, plant), gs in sorted(kinds.items()):
        records = [r for g in gs for r in g.records]
        xkey, ykey = axes or default_axes(mode, records)
        pts, tags, solvers = [], [], []
        for g in gs:
            for p, recs in g.points().items():
                x, y = median(value(r, xkey) for r in recs), median(value(r, ykey) for r in recs)
                if finite(x) and finite(y):
                    pts.append((x, y))
                    tags.append(", ".join([g.solver] + [f"{k}={v}" for k, v in zip(g.varied, p)]))
                    solvers.append(g.solver)
        what = " ".join(x for x in (problem, mode.replace("_", "-"), plant) if x)
        if not pts:
            skipped.append(f"Pareto plot {what}: no entry with both {xkey} and {ykey}")
            continue
        xl, yl = _metric_label(xkey, mode, records), _metric_label(ykey, mode, records)
        fig, (ax, ax_l) = plt.subplots(1, 2, figsize=(12, 6), gridspec_kw={"width_ratios": [2.3, 1]},
                                       layout="constrained")
        for k, solver in enumerate(sorted(set(solvers))):
            sel = [i for i, s in enumerate(solvers) if s == solver]
            ax.plot([pts[i][0] for i in sel], [pts[i][1] for i in sel], linestyle="none", color=colours.get(solver),
                    marker=MARKERS[k % len(MARKERS)], markersize=7, alpha=0.85, label=solver)
        front = pareto_front(pts)
        fx, fy = [pts[i][0] for i in front], [pts[i][1] for i in front]
        ax.plot(fx, fy, color="black", linestyle="--", linewidth=1.2, drawstyle="steps-post",
                label=f"Pareto front ({len(front)} of {len(pts)})")
        xs, ys = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
        if xs.min() > 0 and xs.max() / xs.min() > 30:
            ax.set_xscale("log")
        if ys.min() > 0 and ys.max() / ys.min() > 30:
            ax.set_yscale("log")
        # Front points numbered on the plot; their grid values listed beside it (no overlap).
        for n, i in enumerate(front, start=1):
            ax.plot(*pts[i], linestyle="none", marker="o", markersize=13, markerfacecolor="none",
                    markeredgecolor="black", markeredgewidth=1.0)
            ax.annotate(str(n), pts[i], textcoords="offset points", xytext=(7, 5), fontsize=8, fontweight="bold")
        ax_l.axis("off")
        shown = front[:24]
        lines = [f"{n}. {tags[i]}\n     {xl.split(' (')[0]} {_fmt(pts[i][0])}, {yl.split(' (')[0]} {_fmt(pts[i][1])}"
                 for n, i in enumerate(shown, start=1)]
        if len(front) > len(shown):
            lines.append(f"... {len(front) - len(shown)} more")
        ax_l.text(0, 1, "Pareto front:\n" + "\n".join(lines), va="top", ha="left", fontsize=7.5,
                  family="monospace", transform=ax_l.transAxes)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(f"Pareto: {what}\n{yl} against {xl}, {len(pts)} grid points", fontsize=10)
        ax.legend(loc="best")
        parts = ["pareto", problem, mode] + ([plant] if plant else [])
        name = "_".join(safe_name(p) for p in parts) + ".png"
        figures.append(Figure(save(fig, out_dir, name),
                              f"Pareto plot, {what}: {yl} against {xl}; front dashed, its points numbered and "
                              "listed with their grid values."))
    return figures, skipped


def plot_sweeps(records, colours, out_dir, pareto=None):
    """Returns ([Figure], [skipped reasons]); pareto: 'X,Y' or None (raises ParetoError when bad)."""
    if not records:
        return [], []
    axes = check_pareto(pareto, records) if pareto else None
    groups = collect(records)
    figures, skipped = [], []
    for g in groups:
        f, s = plot_group(g, out_dir)
        figures += f
        skipped += s
    f, s = plot_pareto(groups, colours, out_dir, axes)
    return figures + f, skipped + s
