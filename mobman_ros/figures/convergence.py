"""Cost against generation, best and mean of each population (the paper's Figures 6-9, left).

Costs are eq 21's ``f`` (lower is better), in the scenario's units (``eps`` times
N^2 m^2 s plus ``lam`` times s).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from numpy.typing import ArrayLike

from mobman_ros.figures.axes import label_axes

# Log scale when the positive costs drawn span more than this factor.
LOG_SCALE_SPAN = 20.0


def history_arrays(history: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """The plan file's ``history`` as arrays: generation (G,) int; best_cost, mean_cost,
    best_so_far (G,) float, nan where the file has null (no valid individual) or no key."""

    def column(key: str) -> np.ndarray:
        values = [record.get(key) for record in history]
        return np.array([np.nan if v is None else v for v in values], dtype=float)

    generation = np.array([int(record["generation"]) for record in history], dtype=int)
    return {
        "generation": generation,
        "best_cost": column("best_cost"),
        "mean_cost": column("mean_cost"),
        "best_so_far": column("best_so_far"),
    }


def draw_convergence(
    ax: Axes,
    generation: ArrayLike,
    best_cost: ArrayLike,
    mean_cost: ArrayLike,
    best_so_far: ArrayLike | None = None,
    title: str | None = "Cost against generation",
) -> None:
    """Draw the best and mean cost of each generation, and optionally the run's best so far.

    generation: (G,) int; best_cost, mean_cost, best_so_far: (G,) float, nan where a
    generation had no valid individual (drawn as a gap). The y axis turns logarithmic when
    the positive costs span more than ``LOG_SCALE_SPAN``.
    """
    generation = np.asarray(generation)
    best_cost = np.asarray(best_cost, dtype=float)
    mean_cost = np.asarray(mean_cost, dtype=float)
    ax.plot(generation, mean_cost, color="C1", marker=".", label="mean of generation")
    ax.plot(generation, best_cost, color="C0", marker=".", label="best of generation")
    drawn = [best_cost, mean_cost]
    if best_so_far is not None:
        best_so_far = np.asarray(best_so_far, dtype=float)
        ax.plot(generation, best_so_far, color="k", linestyle="--", label="best so far")
        drawn.append(best_so_far)
    values = np.concatenate(drawn)
    positive = values[np.isfinite(values) & (values > 0)]
    if positive.size and positive.size == np.isfinite(values).sum():
        if positive.max() > LOG_SCALE_SPAN * positive.min():
            ax.set_yscale("log")
    label_axes(ax, "generation", "cost f (eq 21)", title, "upper right")
