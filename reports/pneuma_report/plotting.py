"""Shared matplotlib setup (Agg backend, no display), colours and file names."""
import os
import re
from dataclasses import dataclass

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


@dataclass
class Figure:
    name: str
    caption: str


def safe_name(text):
    s = re.sub(r"[^A-Za-z0-9._-]+", "_", str(text)).strip("._")
    return s or "x"


def colour_map(labels):
    """A stable colour per label (sorted, tab10 then tab20)."""
    cycle = list(plt.get_cmap("tab10").colors) + list(plt.get_cmap("tab20").colors[1::2])
    return {lab: cycle[i % len(cycle)] for i, lab in enumerate(sorted(set(labels)))}


def figure_texts(fig):
    """Every title, axis label, tick label, legend entry and colour-bar label of a drawn figure."""
    fig.canvas.draw()
    texts = [fig._suptitle.get_text()] if fig._suptitle is not None else []
    for ax in fig.axes:
        texts += [ax.get_title(), ax.get_title("left"), ax.get_title("right"), ax.get_xlabel(), ax.get_ylabel()]
        texts += [t.get_text() for t in ax.get_xticklabels() + ax.get_yticklabels()]
        legend = ax.get_legend()
        if legend is not None:
            texts += [t.get_text() for t in legend.get_texts()]
    return [t for t in texts if t]


def save(fig, out_dir, name):
    """Writes the PNG with its texts in the Description chunk, so a test can read what a figure is labelled."""
    meta = {"Title": name, "Description": " | ".join(figure_texts(fig))}
    fig.savefig(os.path.join(out_dir, name), dpi=DPI, metadata=meta)
    plt.close(fig)
    return name
