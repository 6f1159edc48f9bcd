"""Sweep figures: heat maps over horizon.N x horizon.dt, and Pareto plots.

Error: metrics.rmse_kPa for closed-loop lines (metrics.angle_rmse_rad for
the joint, which tracks an angle), cost J otherwise.
Compute: metrics.compute_ms_p50 when present, else solve_time_s * 1e3.
Repeats of one grid point are folded by their median. Grid keys other than
horizon.N / horizon.dt split the heat maps (one pair per combination).
"""
import math
from dataclasses import dataclass, field

import numpy as np
from matplotlib.colors import LogNorm, Normalize

from .plotting import MARKERS, plt, safe_name, save
from .values import finite, get_path, median, num

AXIS_KEYS = ("horizon.N", "horizon.dt")


@dataclass
class Figure:
    name: str
    caption: str


@dataclass
class Cell:
    errors: list = field(default_factory=list)
    computes: list = field(default_factory=list)
    p50_used: bool = True
    statuses: list = field(default_factory=list)
    unit: str = "kPa"  # closed loop: the tracking error's unit (rad for the joint)

    @property
    def error(self):
        return median(self.errors)

    @property
    def compute(self):
        return median(self.computes)


def mode_of(rec):
    m = rec.get("mode")
    if isinstance(m, str) and m:
        return m
    return "closed_loop" if finite(closed_loop_error(rec)[0]) else "open_loop"


def closed_loop_error(rec):
    """(tracking RMSE, unit): pressures in kPa, or the joint's angle in rad."""
    kpa = num(get_path(rec, "metrics", "rmse_kPa"))
    if finite(kpa):
        return kpa, "kPa"
    return num(get_path(rec, "metrics", "angle_rmse_rad")), "rad"


def _axis_values(rec):
    grid = rec["grid"]
    n = grid.get("horizon.N", rec.get("N"))
    dt = grid.get("horizon.dt", rec.get("dt"))
    n = int(n) if finite(n) else None
    dt = float(dt) if finite(dt) else None
    return n, dt


def _extra(rec):
    return tuple(sorted((str(k), str(v)) for k, v in rec["grid"].items() if k not in AXIS_KEYS))


def collect(records):
    """{(problem, solver, mode, plant, extra): {(N, dt): Cell}}"""
    groups = {}
    for r in records:
        n, dt = _axis_values(r)
        key = (r["problem"], r["solver"], mode_of(r), str(r.get("plant") or ""), _extra(r))
        cell = groups.setdefault(key, {}).setdefault((n, dt), Cell())
        if key[2] == "closed_loop":
            value, cell.unit = closed_loop_error(r)
            cell.errors.append(value)
        else:
            cell.errors.append(num(r.get("cost")))
        p50 = num(get_path(r, "metrics", "compute_ms_p50"))
        if finite(p50):
            cell.computes.append(p50)
        else:
            cell.computes.append(num(r.get("solve_time_s")) * 1e3)
            cell.p50_used = False
        cell.statuses.append(str(r.get("status") or ""))
    return groups


def _labels(mode, p50_flags, unit="kPa"):
    """Axis labels; p50_flags: per plotted value, whether metrics.compute_ms_p50 gave it."""
    err = f"tracking RMSE ({unit})" if mode == "closed_loop" else "cost J (open loop)"
    if p50_flags and all(p50_flags):
        comp = "compute time p50 (ms)"
    elif not any(p50_flags):
        comp = "solve time (ms)"
    else:
        comp = "compute time (ms; p50, else solve time)"
    return err, comp


def _norm(values):
    v = values[np.isfinite(values)]
    if v.size == 0:
        return Normalize(0, 1)
    lo, hi = float(v.min()), float(v.max())
    if lo > 0 and hi / lo > 30:
        return LogNorm(lo, hi)
    if lo == hi:
        lo, hi = lo - (abs(lo) * 0.05 or 0.5), hi + (abs(hi) * 0.05 or 0.5)
    return Normalize(lo, hi)


def _heat(ax, fig, Z, ns, dts, title, label):
    cmap = plt.get_cmap("viridis").copy()
    cmap.set_bad("0.85")
    norm = _norm(Z)
    im = ax.imshow(np.ma.masked_invalid(Z), origin="lower", aspect="auto", cmap=cmap, norm=norm)
    ax.set_xticks(range(len(dts)))
    ax.set_xticklabels([("?" if d is None else f"{d * 1e3:g}") for d in dts])
    ax.set_yticks(range(len(ns)))
    ax.set_yticklabels([("?" if n is None else str(n)) for n in ns])
    ax.set_xlabel("horizon dt (ms)")
    ax.set_ylabel("horizon N (nodes)")
    ax.set_title(title)
    ax.grid(False)
    for i in range(len(ns)):
        for j in range(len(dts)):
            z = Z[i, j]
            if np.isfinite(z):
                shade = norm(z)
                colour = "white" if (np.ma.is_masked(shade) or shade < 0.55) else "black"
                ax.text(j, i, f"{z:.3g}", ha="center", va="center", fontsize=8, color=colour)
            else:
                ax.text(j, i, "n/a", ha="center", va="center", fontsize=8, color="0.3")
    fig.colorbar(im, ax=ax, label=label)


def _sort_key(x):
    return (x is None, x if x is not None else 0)


def plot_heatmaps(groups, out_dir):
    figures, skipped = [], []
    # Name parts that vary: plant only when a (problem, solver, mode) has several.
    plants = {}
    for (problem, solver, mode, plant, extra) in groups:
        plants.setdefault((problem, solver, mode), set()).add(plant)
    for key in sorted(groups):
        problem, solver, mode, plant, extra = key
        cells = groups[key]
        ns = sorted({n for n, _ in cells}, key=_sort_key)
        dts = sorted({d for _, d in cells}, key=_sort_key)
        E = np.full((len(ns), len(dts)), np.nan)
        C = np.full((len(ns), len(dts)), np.nan)
        for (n, d), cell in cells.items():
            i, j = ns.index(n), dts.index(d)
            E[i, j], C[i, j] = cell.error, cell.compute
        what = " ".join(x for x in (problem, solver, mode.replace("_", "-"), plant) if x)
        if extra:
            what += " [" + ", ".join(f"{k}={v}" for k, v in extra) + "]"
        if not np.isfinite(E).any() and not np.isfinite(C).any():
            skipped.append(f"sweep heat map {what}: no error or compute values")
            continue
        err_label, comp_label = _labels(mode, [c.p50_used for c in cells.values() if finite(c.compute)],
                                        next(iter(cells.values())).unit)
        fig, (ax_e, ax_c) = plt.subplots(1, 2, figsize=(11.5, 4.6))
        _heat(ax_e, fig, E, ns, dts, err_label, err_label)
        _heat(ax_c, fig, C, ns, dts, comp_label, comp_label)
        fig.suptitle(f"sweep: {what} (median over repeats; grey = no value)", fontsize=10.5)
        fig.tight_layout()
        parts = ["sweep", problem, solver, mode]
        if len(plants[(problem, solver, mode)]) > 1 and plant:
            parts.append(plant)
        parts += [f"{k}-{v}" for k, v in extra]
        name = "_".join(safe_name(p) for p in parts) + ".png"
        figures.append(Figure(save(fig, out_dir, name), f"Sweep heat maps, {what}: {err_label} and {comp_label}."))
    return figures, skipped


def pareto_front(points):
    """Indices of the non-dominated points (minimise both x and y)."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best_y = [], math.inf
    for i in order:
        if points[i][1] < best_y:
            front.append(i)
            best_y = points[i][1]
    return front


def plot_pareto(groups, colours, out_dir):
    figures, skipped = [], []
    by_kind = {}
    for key, cells in groups.items():
        problem, solver, mode, plant, extra = key
        by_kind.setdefault((problem, mode, plant), []).append((solver, extra, cells))
    plants = {}
    for problem, mode, plant in by_kind:
        plants.setdefault((problem, mode), set()).add(plant)
    for kind in sorted(by_kind):
        problem, mode, plant = kind
        pts, tags, solvers, p50_flags = [], [], [], []
        unit = "kPa"
        for solver, extra, cells in by_kind[kind]:
            for (n, d), cell in cells.items():
                x, y = cell.compute, cell.error
                unit = cell.unit
                if finite(x) and finite(y):
                    pts.append((x, y))
                    p50_flags.append(cell.p50_used)
                    tag = f"{solver} N={n}, dt={d * 1e3:g} ms" if d is not None else f"{solver} N={n}"
                    if extra:
                        tag += ", " + ", ".join(f"{k}={v}" for k, v in extra)
                    tags.append(tag)
                    solvers.append(solver)
        what = " ".join(x for x in (problem, mode.replace("_", "-"), plant) if x)
        if not pts:
            skipped.append(f"Pareto plot {what}: no entry with both error and compute time")
            continue
        err_label, comp_label = _labels(mode, p50_flags, unit)
        fig, ax = plt.subplots(figsize=(8, 5.6))
        for k, solver in enumerate(sorted(set(solvers))):
            sel = [i for i, s in enumerate(solvers) if s == solver]
            ax.plot([pts[i][0] for i in sel], [pts[i][1] for i in sel], linestyle="none", color=colours.get(solver),
                    marker=MARKERS[k % len(MARKERS)], markersize=7, alpha=0.85, label=solver)
        front = pareto_front(pts)
        fx, fy = [pts[i][0] for i in front], [pts[i][1] for i in front]
        ax.plot(fx, fy, color="black", linestyle="--", linewidth=1.2, drawstyle="steps-post",
                label=f"Pareto front ({len(front)} of {len(pts)})")
        ax.plot(fx, fy, linestyle="none", marker="o", markersize=12, markerfacecolor="none",
                markeredgecolor="black", markeredgewidth=1.0)
        for i in front:
            ax.annotate(tags[i], pts[i], textcoords="offset points", xytext=(6, 6), fontsize=7.5)
        xs, ys = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
        if xs.min() > 0 and xs.max() / xs.min() > 30:
            ax.set_xscale("log")
        if ys.min() > 0 and ys.max() / ys.min() > 30:
            ax.set_yscale("log")
        ax.set_xlabel(comp_label)
        ax.set_ylabel(err_label)
        ax.set_title(f"Pareto: {what} \u2014 error against compute time, {len(pts)} sweep entries")
        ax.legend(loc="best")
        fig.tight_layout()
        parts = ["pareto", problem, mode]
        if len(plants[(problem, mode)]) > 1 and plant:
            parts.append(plant)
        name = "_".join(safe_name(p) for p in parts) + ".png"
        figures.append(Figure(save(fig, out_dir, name),
                              f"Pareto plot, {what}: {err_label} against {comp_label}; front drawn dashed."))
    return figures, skipped


def plot_sweeps(records, colours, out_dir):
    groups = collect(records)
    if not groups:
        return [], []
    f1, s1 = plot_heatmaps(groups, out_dir)
    f2, s2 = plot_pareto(groups, colours, out_dir)
    return f1 + f2, s1 + s2
