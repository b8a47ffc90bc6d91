"""What every single-panel figure's axes end with: the axis labels, the title (if any), a
light grid and the legend."""

from __future__ import annotations

from matplotlib.axes import Axes


def label_axes(
    ax: Axes, xlabel: str, ylabel: str, title: str | None, legend_loc: str = "best"
) -> None:
    """Label ``ax``, title it when ``title`` is given, grid it lightly and place its legend
    at ``legend_loc`` (a matplotlib location) in small type."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc=legend_loc, fontsize="small")
