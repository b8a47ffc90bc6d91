"""How the review's figures look: planned (solid) and executed (dashed) lines, and the
labels, grid and legend every single-panel figure ends with."""

from __future__ import annotations

from matplotlib.axes import Axes

PLANNED = {"linestyle": "-", "linewidth": 1.6}
EXECUTED = {"linestyle": "--", "linewidth": 1.2, "color": "k", "alpha": 0.8}
TIME_LABEL = "time (s from the bag's start)"


def label_axes(ax: Axes, xlabel: str, ylabel: str, title: str) -> None:
    """Axis labels, title, a light grid and the legend (small, best place)."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
