"""Shared matplotlib setup (Agg backend, no display), colours and file names."""
import os
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DPI = 110
MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*", "<", ">"]
CHANNEL_STYLES = ["-", "--", "-.", ":"]
MAX_CHANNELS = 4

plt.rcParams.update({
    "font.size": 10,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "legend.fontsize": 8.5,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
})


def safe_name(text):
    s = re.sub(r"[^A-Za-z0-9._-]+", "_", str(text)).strip("._")
    return s or "x"


def colour_map(labels):
    """A stable colour per label (sorted, tab10 then tab20)."""
    cycle = list(plt.get_cmap("tab10").colors) + list(plt.get_cmap("tab20").colors[1::2])
    return {lab: cycle[i % len(cycle)] for i, lab in enumerate(sorted(set(labels)))}


def save(fig, out_dir, name):
    fig.savefig(os.path.join(out_dir, name), dpi=DPI)
    plt.close(fig)
    return name
