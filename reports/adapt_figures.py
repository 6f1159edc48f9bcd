#!/usr/bin/env python3
"""Figures of `pneuma experiment adapt` (docs/adaptation.md).

Usage: /usr/bin/python3 reports/adapt_figures.py DIR
Reads DIR/adapt.jsonl; writes DIR/adapt-rmse.png (RMSE per 5 s window, with
and without adaptation, per target), DIR/adapt-constants.png (the adapted
constants over time, relative to the planning model's) and
DIR/adapt-heldout.png (held-out multi-step prediction error of each refit,
current model vs candidate).
"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def num(v):
    return float("nan") if v is None else float(v)


def main(folder):
    lines = [json.loads(line) for line in open(os.path.join(folder, "adapt.jsonl")) if line.strip()]
    # The bound run (the rig's own valve in the planner) is drawn in the jump panel, not as a target of its own.
    bounds = [r for r in lines if r.get("reference_model")]
    runs = [r for r in lines if not r.get("reference_model")]
    targets = []
    for r in runs:
        if r["target"] not in targets:
            targets.append(r["target"])
    fig, axes = plt.subplots(len(targets), 1, figsize=(8, 2.6 * len(targets)), sharex=True, squeeze=False)
    for ax, t in zip(axes[:, 0], targets):
        for r in runs:
            if r["target"] != t:
                continue
            w = [num(v) for v in r["window_rmse_kPa"]]
            x = [r["window_s"] * (i + 0.5) for i in range(len(w))]
            ax.plot(x, w, "o-" if r["adapt"] else "s--", label="--adapt" if r["adapt"] else "no adaptation")
        for b in bounds if t == "jump" else []:
            w = [num(v) for v in b["window_rmse_kPa"]]
            x = [b["window_s"] * (i + 0.5) for i in range(len(w))]
            ax.plot(x, w, ":x", color="gray", label="the rig's own valve model")
        ax.set_ylabel(f"{t}: RMSE [kPa]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
    axes[-1, 0].set_xlabel("plant time [s] (5 s windows)")
    fig.suptitle("Tracking RMSE per 5 s window, rig unlike the planning model")
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "adapt-rmse.png"), dpi=110)

    fig, axes = plt.subplots(1, len(targets), figsize=(4.2 * len(targets), 3.4), squeeze=False)
    for ax, t in zip(axes[0], targets):
        for r in runs:
            if r["target"] != t or not r["adapt"]:
                continue
            kept = [d for d in r["decisions"] if d["outcome"] in ("accepted", "reverted")]
            planning = r["adaptation"]["initial_constants"][0]  # the problem's constants (actuator 0)
            for k in ("c2", "c3", "c4", "c7", "c8", "c9", "cg"):
                xs = [0.0] + [d["t"] for d in kept] + [r["duration_s"]]
                ys = [0.0] + [d[k] - planning[k] if k in ("c2", "c8") else d[k] / planning[k] - 1 for d in kept]
                ys.append(ys[-1])
                ax.step(xs, ys, where="post", label=k + (" (abs.)" if k in ("c2", "c8") else " (rel.)"))
        ax.set_title(t)
        ax.set_xlabel("plant time [s]")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("change from the planning model")
    axes[0, -1].legend(fontsize=7, loc="best")
    fig.suptitle("Adapted constants over time (accepted swaps and reverts)")
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "adapt-constants.png"), dpi=110)

    fig, axes = plt.subplots(1, len(targets), figsize=(4.2 * len(targets), 3.4), squeeze=False)
    for ax, t in zip(axes[0], targets):
        for r in runs:
            if r["target"] != t or not r["adapt"]:
                continue
            ds = [d for d in r["decisions"] if d["outcome"] in ("accepted", "rejected")]
            ax.plot([d["t"] for d in ds], [num(d["heldout_before_kpa"]) for d in ds], "s-", label="current model")
            ax.plot([d["t"] for d in ds], [num(d["heldout_after_kpa"]) for d in ds], "o", label="candidate")
            for d in ds:
                if d["outcome"] == "accepted":
                    ax.axvline(d["t"], color="g", alpha=0.2)
            for d in r["decisions"]:
                if d["outcome"] == "reverted":
                    ax.axvline(d["t"], color="r", alpha=0.4)
        ax.set_title(t)
        ax.set_xlabel("plant time [s]")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("held-out multi-step RMS [kPa]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Held-out prediction error at each refit (green: swap, red: revert)")
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "adapt-heldout.png"), dpi=110)
    print(f"adapt figures: {folder}/adapt-rmse.png, adapt-constants.png, adapt-heldout.png")


if __name__ == "__main__":
    if len(sys.argv) != 2 or not os.path.isdir(sys.argv[1]):
        sys.exit("usage: adapt_figures.py DIR (the --out folder of `pneuma experiment adapt`)")
    main(sys.argv[1])
