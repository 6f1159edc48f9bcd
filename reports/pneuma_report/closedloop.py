"""Closed-loop results (experiments, closed-loop sweep entries): metrics table and figures.

A closed-loop line is a run, not a solve: it has no J and no convergence.
Rows are (problem, controller, plant, experiment, grid point); repeats fold
by their median. The error metric is metrics.rmse_kPa, or for the joint
metrics.angle_rmse_rad; "ratio to best" divides by the problem's lowest.

The winner of a problem is the study's own (its <stem>.winner.json, when it
names a closed-loop entry of this problem), else the rule `tracking`
recomputed: the lowest RMSE among runs without a deadline miss, a tie
(within TIE_FRACTION) going to the lower compute p50. The lowest RMSE of all
runs may differ from it: a run that missed deadlines cannot win.

Figures per problem, for the MAX_DRAWN rows with the lowest error that carry
traces (t, p, pdes, u; theta, theta_des for the joint):
  closed_loop_tracking_<problem>.png  error (p - pdes or theta - theta_des) over time,
                                      and a zoom where the controllers differ most
  closed_loop_commands_<problem>.png  commands u (V) over time
  closed_loop_timing_<problem>.png    policy compute-time histogram (log ms), tick period marked
"""
import json
import math
from dataclasses import dataclass, field

import numpy as np

from .plotting import CHANNEL_STYLES, MARKERS, Figure, plt, safe_name, save
from .trajectories import to_matrix
from .values import finite, fmt_num, get_path, median, num

MAX_DRAWN = 6
TIE_FRACTION = 1e-3  # runners/studies/winner.h kTrackingTieFraction
TRACKING_RULE = "tracking: the lowest RMSE among runs without a deadline miss"

# (column, metrics key or callable, unit; "ERR" stands for the error unit)
COLUMNS = [
    ("RMSE", "rmse", "ERR"),
    ("ratio to best", "ratio", "\u00d7"),
    ("max error", "max_error", "ERR"),
    ("command total variation", "command_total_variation", "V"),
    ("valve range", "valve_range_pct", "%"),
    ("compute p50", "compute_ms_p50", "ms"),
    ("compute p99", "compute_ms_p99", "ms"),
    ("compute max", "compute_ms_max", "ms"),
    ("deadline misses", "deadline_misses", "ticks"),
    ("safe replies", "safe_replies", "ticks"),
    ("ticks", "ticks", ""),
    ("anticipation", "anticipation_ms", "ms"),
]


def is_closed_loop(rec):
    mode = rec.get("mode")
    if isinstance(mode, str) and mode:
        return mode.startswith("closed_loop")
    return isinstance(rec.get("metrics"), dict) or "experiment" in rec


def error_of(rec):
    """(tracking RMSE, max error, unit): pressures in kPa, or the joint's angle in rad."""
    kpa = num(get_path(rec, "metrics", "rmse_kPa"))
    if finite(kpa):
        return kpa, num(get_path(rec, "metrics", "max_error_kPa")), "kPa"
    rad = num(get_path(rec, "metrics", "angle_rmse_rad"))
    if finite(rad):
        return rad, num(get_path(rec, "metrics", "angle_max_error_rad")), "rad"
    rmse = rec.get("rmse_kPa")  # closed_loop_udp lines: one RMSE per actuator
    if isinstance(rmse, list) and rmse:
        vals = [num(v) for v in rmse]
        return float(np.sqrt(np.nanmean(np.square(vals)))), float(np.nanmax(vals)), "kPa"
    return math.nan, math.nan, "kPa"


def metric(rec, key):
    """A closed-loop metric of one line (NaN when absent)."""
    if key == "rmse":
        return error_of(rec)[0]
    if key == "max_error":
        return error_of(rec)[1]
    if key == "valve_range_pct":
        return num(get_path(rec, "metrics", "valve_range_fraction")) * 100.0
    v = num(get_path(rec, "metrics", key))
    if not finite(v):
        v = num(rec.get(key))
    return v


def grid_text(rec):
    grid = rec.get("grid")
    if not isinstance(grid, dict) or not grid:
        return ""
    return ", ".join(f"{k}={v}" for k, v in grid.items())


@dataclass
class ClRow:
    problem: str
    label: str
    plant: str
    lines: list
    rep: dict
    unit: str = "kPa"
    values: dict = field(default_factory=dict)  # metric key -> median over repeats
    outcome: str = "completed"

    @property
    def error(self):
        return self.values.get("rmse", math.nan)


@dataclass
class ClProblem:
    problem: str
    rows: list = field(default_factory=list)
    unit: str = "kPa"
    best: object = None  # lowest RMSE of all runs
    winner: object = None  # ClRow or None
    winner_source: str = ""  # the rule and where it comes from


def _label(rec):
    parts = [str(rec.get("solver"))]
    if rec.get("experiment"):
        parts.append(f"[{rec['experiment']}]")
    g = grid_text(rec)
    if g:
        parts.append(g)
    return " ".join(parts)


def summarize(records):
    groups = {}
    for r in records:
        key = (r["problem"], r["solver"], str(r.get("plant") or ""), str(r.get("experiment") or ""),
               json.dumps(r.get("grid"), sort_keys=True), json.dumps(r.get("settings"), sort_keys=True))
        groups.setdefault(key, []).append(r)
    problems = {}
    for key, lines in groups.items():
        rep = next((x for x in lines if x.get("repeat") == 0), lines[0])
        row = ClRow(key[0], _label(rep), key[2], lines, rep, unit=error_of(rep)[2])
        for _, k, _ in COLUMNS:
            if k != "ratio":
                row.values[k] = median(metric(x, k) for x in lines)
        status = str(rep.get("status") or "")
        if status in ("error", "diverged", "infeasible") or not finite(row.error):
            msg = str(rep.get("message") or rep.get("status_detail") or status or "no metrics")
            row.outcome = f"failed: {msg[:80]}"
        problems.setdefault(key[0], ClProblem(key[0])).rows.append(row)
    out = []
    for cp in problems.values():
        ok = [r for r in cp.rows if finite(r.error)]
        cp.unit = ok[0].unit if ok else "kPa"
        if ok:
            cp.best = min(ok, key=lambda r: (r.error, r.values.get("compute_ms_p50", math.inf)))
            for r in cp.rows:
                r.values["ratio"] = r.error / cp.best.error if cp.best.error > 0 else math.nan
        cp.rows.sort(key=lambda r: (not finite(r.error), r.error if finite(r.error) else 0))
        out.append(cp)
    return out


def pick_winner(cp):
    """The rule tracking over a problem's completed runs (None when no run qualifies)."""
    ok = [r for r in cp.rows if finite(r.error) and r.outcome == "completed"
          and not (num(r.values.get("deadline_misses")) > 0)]
    if not ok:
        return None
    lowest = min(r.error for r in ok)
    tied = [r for r in ok if r.error <= lowest * (1 + TIE_FRACTION)]
    return min(tied, key=lambda r: (r.values.get("compute_ms_p50", math.inf)
                                    if finite(r.values.get("compute_ms_p50", math.nan)) else math.inf, r.error))


def _matches(row, entry):
    """A winner file's entry names this row: same solver, and same grid point when it has one."""
    if str(entry.get("solver")) != str(row.rep.get("solver")):
        return False
    grid = entry.get("grid")
    return not grid or grid == row.rep.get("grid")


def choose_winners(problems, winner_file):
    """Sets cp.winner: the study's closed-loop winner when its file names one, else the rule tracking."""
    for cp in problems:
        entry = winner_file.entries.get(cp.problem) if winner_file else None
        if isinstance(entry, dict) and str(entry.get("mode", "")).startswith("closed_loop"):
            named = [r for r in cp.rows if _matches(r, entry)]
            if named:
                cp.winner = named[0]
                cp.winner_source = f"rule {winner_file.rule}, from {winner_file.path}"
                continue
        cp.winner = pick_winner(cp)
        cp.winner_source = f"rule {TRACKING_RULE}, recomputed from the lines"
        if cp.winner is None:
            cp.winner_source = "no run completed without a deadline miss"


def headers(cp):
    out = ["problem", "controller / solver", "plant"]
    for name, _, unit in COLUMNS:
        u = cp.unit if unit == "ERR" else unit
        out.append(f"{name} ({u})" if u else name)
    return out + ["run"]


def _fmt(key, v):
    if not finite(v):
        return "\u2014"
    if key in ("deadline_misses", "safe_replies", "ticks"):
        return f"{v:.0f}"
    if key == "ratio":
        return f"{v:.3f}"
    return fmt_num(v, ".4g")


def cells(row, winner=None):
    outcome = row.outcome + (", winner" if row is winner else "")
    return [row.problem, row.label, row.plant or "\u2014"] + [_fmt(k, row.values.get(k, math.nan))
                                                              for _, k, _ in COLUMNS] + [outcome]


# ---------------------------------------------------------------- traces

@dataclass
class Traces:
    row: object
    t: np.ndarray
    y: np.ndarray  # tracked quantity (K, C)
    ref: np.ndarray  # its reference (K, C)
    u: np.ndarray  # commands (K, C) or None
    unit: str
    name: str  # "p" or "theta"


def _traces(row):
    rec = row.rep
    P, D = to_matrix(rec.get("theta")), to_matrix(rec.get("theta_des"))
    unit, name = "rad", "\u03b8"
    if P is None or not np.isfinite(P).any():
        P, D, unit, name = to_matrix(rec.get("p")), to_matrix(rec.get("pdes")), "kPa", "p"
    if P is None or D is None or not np.isfinite(D).any():
        return None
    t = to_matrix(rec.get("t"))
    if t is not None:
        t = t[:, 0]
    else:
        dt = num(rec.get("dt"))
        every = num(rec.get("trace_every"))
        step = (dt if finite(dt) else 1.0) * (every if finite(every) else 1.0)
        t = np.arange(P.shape[0]) * step
    n = min(len(t), P.shape[0], D.shape[0])
    U = to_matrix(rec.get("u"))
    if U is not None:
        U = U[:min(len(U), len(t))]
    return Traces(row, t[:n], P[:n], D[:n], U, unit, name)


def settle_of(rec, t):
    """The metrics' settling time: the line's settle_s, else the first 10 % of the run."""
    s = num(rec.get("settle_s"))
    return s if finite(s) else float(t[0] + 0.1 * (t[-1] - t[0]))


def _zoom_window(series):
    """(t0, t1) around the instant after settling where the tracked quantity differs most between rows."""
    t_ref = series[0].t
    if len(series) < 2 or len(t_ref) < 4:
        return float(t_ref[0]), float(t_ref[-1])
    ys = [np.interp(t_ref, s.t, s.y[:, 0]) for s in series]
    spread = np.nanmax(ys, axis=0) - np.nanmin(ys, axis=0)
    spread[t_ref < settle_of(series[0].row.rep, t_ref)] = 0.0  # the start-up transient is not in the metrics
    width = max(8, len(t_ref) // 25)
    smooth = np.convolve(np.nan_to_num(spread), np.ones(width) / width, mode="same")
    k = int(np.argmax(smooth))
    span = max((t_ref[-1] - t_ref[0]) * 0.03, 6 * (t_ref[1] - t_ref[0]))
    return float(max(t_ref[0], t_ref[k] - span)), float(min(t_ref[-1], t_ref[k] + span))


def plot_problem(cp, colours, out_dir):
    """Figures for one problem; returns ([Figure], [skipped reasons]).

    Colours are per problem, in rank order (lowest error first): the runs drawn
    together get the first, most distinct colours of the cycle."""
    cycle = list(plt.get_cmap("tab10").colors)
    ranked = [r for r in cp.rows if finite(r.error)] + [r for r in cp.rows if not finite(r.error)]
    colours = {r.label: cycle[i % len(cycle)] for i, r in enumerate(ranked)}
    drawn = [tr for tr in (_traces(r) for r in cp.rows if finite(r.error)) if tr is not None][:MAX_DRAWN]
    figures, skipped = [], []
    n_rows = sum(1 for r in cp.rows if finite(r.error))
    more = f" (the {len(drawn)} lowest-error of {n_rows} runs)" if n_rows > len(drawn) else ""
    pname = safe_name(cp.problem)
    if drawn:
        unit, name = drawn[0].unit, drawn[0].name
        fig, (ax_e, ax_z) = plt.subplots(2, 1, figsize=(10.5, 7.8), layout="constrained")
        for i, tr in enumerate(drawn):
            colour = colours.get(tr.row.label)
            for c in range(min(tr.y.shape[1], 4)):
                ax_e.plot(tr.t, tr.y[:, c] - tr.ref[:, c], color=colour, linewidth=1.0 + 0.5 * (len(drawn) - 1 - i),
                          linestyle=CHANNEL_STYLES[c % len(CHANNEL_STYLES)],
                          label=f"{tr.row.label} (RMSE {fmt_num(tr.row.error, '.4g')} {unit})" if c == 0 else None)
        ax_e.axhline(0, color="black", linewidth=0.8)
        settle = settle_of(drawn[0].row.rep, drawn[0].t)
        # The y range of the settled part: the start-up transient would flatten everything else.
        settled = np.concatenate([(tr.y - tr.ref)[tr.t >= settle].ravel() for tr in drawn])
        settled = settled[np.isfinite(settled)]
        if settled.size:
            lo, hi = float(settled.min()), float(settled.max())
            pad = 0.08 * (hi - lo) if hi > lo else 1.0
            ax_e.set_ylim(lo - pad, hi + pad)
        ax_e.axvspan(drawn[0].t[0], settle, color="0.9", zorder=0, label=f"settling (< {settle:g} s, not in the metrics)")
        ax_e.set_ylabel(f"tracking error {name} \u2212 {name}_des ({unit})")
        ax_e.set_xlabel("time t (s)")
        ax_e.set_title(f"{cp.problem}: tracking error over time{more} (y range: after settling)")
        ax_e.legend(loc="best", fontsize=7.5)
        t0, t1 = _zoom_window(drawn)
        for i, tr in enumerate(drawn):
            sel = (tr.t >= t0) & (tr.t <= t1)
            ax_z.plot(tr.t[sel], tr.y[sel, 0], color=colours.get(tr.row.label), linewidth=1.4,
                      marker=MARKERS[i % len(MARKERS)], markersize=3.5, label=tr.row.label)
        ref = drawn[0]
        sel = (ref.t >= t0) & (ref.t <= t1)
        ax_z.plot(ref.t[sel], ref.ref[sel, 0], color="black", linewidth=1.2, linestyle="--",
                  label=f"{ref.name}_des (reference)")
        ax_z.set_xlabel("time t (s)")
        ax_z.set_ylabel(f"{name} ({unit}), channel 0")
        ax_z.set_title(f"zoom {t0:.3g}\u2013{t1:.3g} s: where the runs differ most (colours as above)")
        ax_z.legend(handles=ax_z.get_lines()[-1:], loc="best", fontsize=7.5)
        figures.append(Figure(save(fig, out_dir, f"closed_loop_tracking_{pname}.png"),
                              f"{cp.problem}: closed-loop tracking error {name} \u2212 {name}_des ({unit}) over time"
                              f", and a zoom where the runs differ most{more}."))
        with_u = [tr for tr in drawn if tr.u is not None and np.isfinite(tr.u).any()]
        if with_u:
            fig, (ax, ax_uz) = plt.subplots(2, 1, figsize=(10.5, 6.8), layout="constrained")
            for i, tr in enumerate(with_u):
                n = min(len(tr.t), tr.u.shape[0])
                width = 1.0 + 0.7 * (len(with_u) - 1 - i)  # near-equal commands: earlier runs wider, not hidden
                sel = (tr.t[:n] >= t0) & (tr.t[:n] <= t1)
                for c in range(min(tr.u.shape[1], 4)):
                    style = dict(where="post", color=colours.get(tr.row.label),
                                 linestyle=CHANNEL_STYLES[c % len(CHANNEL_STYLES)])
                    ax.step(tr.t[:n], tr.u[:n, c], linewidth=width, label=tr.row.label if c == 0 else None, **style)
                    ax_uz.step(tr.t[:n][sel], tr.u[:n, c][sel], linewidth=1.4, marker=MARKERS[i % len(MARKERS)],
                               markersize=3, **style)
            ax.set_xlabel("time t (s)")
            ax.set_ylabel("command u (V)")
            ax.set_title(f"{cp.problem}: commands (held over each tick){more}")
            ax.legend(loc="best", fontsize=7.5)
            ax_uz.set_xlabel("time t (s)")
            ax_uz.set_ylabel("command u (V)")
            ax_uz.set_title(f"zoom {t0:.3g}\u2013{t1:.3g} s, as the tracking zoom (colours as above)")
            figures.append(Figure(save(fig, out_dir, f"closed_loop_commands_{pname}.png"),
                                  f"{cp.problem}: closed-loop commands u (V){more}, and the same zoom."))
        else:
            skipped.append(f"closed-loop commands for {cp.problem}: no u in the lines")
    else:
        skipped.append(f"closed-loop tracking for {cp.problem}: no run carries traces (t, p/pdes or theta)")
    fig = _timing(cp, colours)
    if fig is not None:
        figures.append(Figure(save(fig, out_dir, f"closed_loop_timing_{pname}.png"),
                              f"{cp.problem}: policy compute time per plan (histogram, log ms); dashed: the tick "
                              "period (a plan longer than it misses its deadline)."))
    else:
        skipped.append(f"closed-loop timing for {cp.problem}: no compute_ms_histogram in the lines")
    return figures, skipped


def _timing(cp, colours):
    rows = [r for r in cp.rows if isinstance(r.rep.get("compute_ms_histogram"), dict)
            and r.rep["compute_ms_histogram"].get("counts")][:MAX_DRAWN]
    if not rows:
        return None
    fig, ax = plt.subplots(figsize=(10.5, 4.2), layout="constrained")
    periods = set()
    for i, r in enumerate(rows):
        h = r.rep["compute_ms_histogram"]
        edges, counts = np.array([num(e) for e in h["edges_ms"]]), np.array([num(c) for c in h["counts"]])
        if len(edges) != len(counts) + 1:
            continue
        ax.stairs(counts, edges, color=colours.get(r.label), linewidth=1.5,
                  label=f"{r.label} (p50 {fmt_num(r.values.get('compute_ms_p50'), '.3g')} ms, "
                        f"p99 {fmt_num(r.values.get('compute_ms_p99'), '.3g')} ms)")
        dt = num(r.rep.get("dt"))
        if finite(dt) and dt > 0:
            periods.add(dt * 1e3)
    # Log counts: the few slow plans (the ones that miss deadlines) stay visible beside the bulk.
    ax.set_yscale("log")
    ax.set_ylim(bottom=0.7)
    for p in sorted(periods):
        ax.axvline(p, color="#c62828", linestyle="--", linewidth=1)
        ax.text(p, 0.75, f" tick {p:g} ms", color="#c62828", fontsize=8, va="bottom")
    ax.set_xscale("log")
    ax.set_xlabel("policy compute time per plan (ms, log)")
    ax.set_ylabel("plans (count, log)")
    ax.set_title(f"{cp.problem}: policy timing")
    ax.legend(loc="upper right", fontsize=7.5)
    return fig
