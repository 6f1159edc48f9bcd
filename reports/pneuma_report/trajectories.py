"""Trajectories per problem: p and pdes (kPa) on top, u (V) as stairs below.

The joint problem tracks an angle: when a line carries theta / theta_des
(rad), they are drawn in a panel above the pressures. Time of node k is
t = k * dt (s). At most MAX_CHANNELS pressure / command channels are drawn;
the title says so when there are more.
"""
import numpy as np
from matplotlib.lines import Line2D

from .plotting import CHANNEL_STYLES, MAX_CHANNELS, plt, safe_name, save
from .values import finite, num


def to_matrix(seq):
    """(K, C) float array from a list over nodes of numbers or lists (null -> NaN); None if empty."""
    if not isinstance(seq, list) or not seq:
        return None
    rows = [[num(v) for v in e] if isinstance(e, list) else [num(e)] for e in seq]
    width = max(len(r) for r in rows)
    if width == 0:
        return None
    out = np.full((len(rows), width), np.nan)
    for i, r in enumerate(rows):
        out[i, :len(r)] = r
    return out


def plot_trajectories(summary, colours, out_dir):
    """Returns (file name, None) or (None, reason not drawn)."""
    drawn = []
    for row in summary.rows:
        P, U = to_matrix(row.rep.get("p")), to_matrix(row.rep.get("u"))
        if (P is None or not np.isfinite(P).any()) and (U is None or not np.isfinite(U).any()):
            continue
        drawn.append((row, P, U))
    if not drawn:
        return None, "no trajectories (u, p) in any line"

    # Seconds when every drawn line has its dt, else node indices for all (one axis, one unit).
    seconds = all(finite(num(row.rep.get("dt"))) and num(row.rep.get("dt")) > 0 for row, _, _ in drawn)

    def time_axis(row, n):
        return np.arange(n) * num(row.rep.get("dt")) if seconds else np.arange(n, dtype=float)

    angles = [(row, to_matrix(row.rep.get("theta")), to_matrix(row.rep.get("theta_des"))) for row, _, _ in drawn]
    angles = [(row, A, D) for row, A, D in angles if A is not None and np.isfinite(A).any()]
    if angles:
        fig, (ax_a, ax_p, ax_u) = plt.subplots(3, 1, figsize=(10, 9.5), sharex=True,
                                               gridspec_kw={"height_ratios": [3, 2, 2]})
        _draw_angles(ax_a, angles, colours, time_axis, summary.problem)
    else:
        fig, (ax_p, ax_u) = plt.subplots(2, 1, figsize=(10, 7), sharex=True,
                                         gridspec_kw={"height_ratios": [3, 2]})
    n_p = max((P.shape[1] for _, P, _ in drawn if P is not None), default=0)
    n_u = max((U.shape[1] for _, _, U in drawn if U is not None), default=0)
    # Reference: from the first line that has a finite one (the same for every solver), drawn on top.
    ref_drawn = False
    for row, _, _ in drawn:
        D = to_matrix(row.rep.get("pdes"))
        if D is None or not np.isfinite(D).any():
            continue
        t = time_axis(row, D.shape[0])
        for c in range(min(D.shape[1], MAX_CHANNELS)):
            if np.isfinite(D[:, c]).any():
                ax_p.plot(t, D[:, c], color="black", alpha=0.85, linewidth=1.0,
                          linestyle=CHANNEL_STYLES[c % len(CHANNEL_STYLES)], zorder=3)
        ref_drawn = True
        break
    # Solutions often coincide: earlier solvers are drawn wider so later ones do not hide them.
    for i, (row, P, U) in enumerate(drawn):
        colour = colours.get(row.label)
        width = min(1.2 + 0.9 * (len(drawn) - 1 - i), 4.0)
        if P is not None:
            t = time_axis(row, P.shape[0])
            for c in range(min(P.shape[1], MAX_CHANNELS)):
                ax_p.plot(t, P[:, c], color=colour, linewidth=width, zorder=2,
                          linestyle=CHANNEL_STYLES[c % len(CHANNEL_STYLES)])
        if U is not None:
            edges = time_axis(row, U.shape[0] + 1)
            for c in range(min(U.shape[1], MAX_CHANNELS)):
                ax_u.stairs(U[:, c], edges, baseline=None, color=colour, linewidth=width,
                            linestyle=CHANNEL_STYLES[c % len(CHANNEL_STYLES)])

    handles = [Line2D([], [], color=colours.get(row.label), linewidth=2, label=f"{row.label} ({row.status})")
               for row, _, _ in drawn]
    if ref_drawn:
        handles.append(Line2D([], [], color="black", alpha=0.85, linewidth=1.0, label="p_des (reference)"))
    n_ch = max(n_p, n_u)
    if n_ch > 1:
        handles += [Line2D([], [], color="0.4", linestyle=CHANNEL_STYLES[c], label=f"channel {c}")
                    for c in range(min(n_ch, MAX_CHANNELS))]
    ax_p.legend(handles=handles, loc="best", ncol=2 if len(handles) > 5 else 1)
    ax_p.set_ylabel("pressure p (kPa)")
    ax_u.set_ylabel("command u (V)")
    ax_u.set_xlabel("time t = k\u00b7dt (s)" if seconds else "node index k")
    p_note = f" \u2014 first {MAX_CHANNELS} of {n_p} pressure channels shown" if n_p > MAX_CHANNELS else ""
    u_note = f" \u2014 first {MAX_CHANNELS} of {n_u} command channels shown" if n_u > MAX_CHANNELS else ""
    ref_note = "" if ref_drawn else (" (the joint tracks its angle, above)" if angles else " (no pressure reference)")
    ax_p.set_title(f"{summary.problem}: pressure" + (" and reference" if ref_drawn else "") + f"{ref_note}{p_note}")
    ax_u.set_title(f"commands (held over each step){u_note}")
    if n_u == 0:
        ax_u.text(0.5, 0.5, "no commands recorded", ha="center", va="center", transform=ax_u.transAxes)
    fig.tight_layout()
    return save(fig, out_dir, f"trajectories_{safe_name(summary.problem)}.png"), None


def _draw_angles(ax, angles, colours, time_axis, problem):
    """The joint's angle per solver and its target (black), rad."""
    for i, (row, A, _) in enumerate(angles):
        t = time_axis(row, A.shape[0])
        width = min(1.2 + 0.9 * (len(angles) - 1 - i), 4.0)
        for c in range(min(A.shape[1], MAX_CHANNELS)):
            ax.plot(t, A[:, c], color=colours.get(row.label), linewidth=width,
                    linestyle=CHANNEL_STYLES[c % len(CHANNEL_STYLES)], label=row.label if c == 0 else None)
    target = next((D for _, _, D in angles if D is not None and np.isfinite(D).any()), None)
    if target is not None:
        t = time_axis(angles[0][0], target.shape[0])
        for c in range(min(target.shape[1], MAX_CHANNELS)):
            ax.plot(t, target[:, c], color="black", linewidth=1.0, alpha=0.85, zorder=3,
                    label="θ_des (target)" if c == 0 else None)
    ax.set_ylabel("joint angle θ (rad)")
    ax.set_title(f"{problem}: joint angle and its target")
    ax.legend(loc="best")
