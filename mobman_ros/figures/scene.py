"""The motion seen from above, in the ``map`` ground plane (the paper's Figures 6-9, right).

Everything is in ``map`` metres, x right and y up on the page (REP-103 seen from above);
headings are radians from +x. Draws the end-effector path's ground projection, the planned
path of point P (the platform centre), the platform footprint at regular intervals with the
arm's ground projection, the obstacles and, optionally, an executed path to compare.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Polygon
from numpy.typing import ArrayLike

from mobman_ros.core.geometry import footprint_corners
from mobman_ros.figures.axes import label_axes

FOOTPRINT_INTERVAL = 0.5  # s between drawn footprints


def footprint_indices(t: ArrayLike, interval: float = FOOTPRINT_INTERVAL) -> np.ndarray:
    """Indices of the samples to draw a footprint at: the first sample at or after each
    multiple of ``interval`` (s), always including the first and the last sample.

    t: (S,) strictly increasing sample times, s. Returns (K,) sorted distinct int indices.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"t must be a non-empty 1-D array of times, got shape {t.shape}")
    if not interval > 0:
        raise ValueError(f"interval must be > 0 s, got {interval}")
    marks = t[0] + interval * np.arange(int(np.floor((t[-1] - t[0]) / interval + 1e-9)) + 1)
    picked = np.searchsorted(t, marks - 1e-9 * interval)
    return np.unique(np.concatenate(([0], picked[picked < t.size], [t.size - 1])))


def draw_obstacles(ax: Axes, obstacles: Sequence[ArrayLike]) -> None:
    """Fill each obstacle polygon; obstacles: sequence of (K, 2) vertex arrays [m, m]."""
    for i, vertices in enumerate(obstacles):
        ax.add_patch(
            Polygon(
                np.asarray(vertices, dtype=float),
                closed=True,
                facecolor="tab:red",
                edgecolor="darkred",
                alpha=0.35,
                hatch="//",
                label="obstacle" if i == 0 else None,
            )
        )


def draw_footprints(
    ax: Axes,
    centers: ArrayLike,
    headings: ArrayLike,
    length: float,
    width: float,
    color: str = "0.35",
    label: str | None = "platform footprint",
) -> None:
    """Outline the platform rectangle at each pose, its front edge drawn thicker.

    centers: (K, 2) point P [m, m]; headings: (K,) rad; length along the heading and width
    across it, m (RobotParams.platform_length, platform_width).
    """
    corners = footprint_corners(np.asarray(centers, dtype=float), headings, length, width)
    for k, box in enumerate(corners.reshape(-1, 4, 2)):
        ax.add_patch(
            Polygon(
                box,
                closed=True,
                fill=False,
                edgecolor=color,
                linewidth=0.8,
                label=label if k == 0 else None,
            )
        )
        front = box[:2]  # front-right, front-left (footprint_corners order)
        ax.plot(front[:, 0], front[:, 1], color=color, linewidth=2.0)


def draw_scene(
    ax: Axes,
    t: ArrayLike,
    ee_path: ArrayLike,
    base_path: ArrayLike,
    headings: ArrayLike,
    length: float,
    width: float,
    obstacles: Sequence[ArrayLike] = (),
    executed_path: ArrayLike | None = None,
    footprint_interval: float = FOOTPRINT_INTERVAL,
    title: str | None = "Motion seen from above",
) -> None:
    """Draw the whole top view of one plan.

    t: (S,) s; ee_path: (S, 2) or (S, 3) end-effector positions in ``map`` (only x, y are
    drawn: the ground projection); base_path: (S, 2) point P [m, m]; headings: (S,) rad;
    length, width: platform footprint, m; obstacles: (K, 2) polygons [m, m];
    executed_path: optional (E, 2) or wider [x, y, ...] path of P actually driven.
    Footprints and the arm's ground projection (P to the end-effector) are drawn at the
    samples of :func:`footprint_indices`.
    """
    ee = np.asarray(ee_path, dtype=float)[:, :2]
    base = np.asarray(base_path, dtype=float)[:, :2]
    headings = np.asarray(headings, dtype=float)
    draw_obstacles(ax, obstacles)
    picked = footprint_indices(t, footprint_interval)
    draw_footprints(ax, base[picked], headings[picked], length, width)
    for k, i in enumerate(picked):
        ax.plot(
            [base[i, 0], ee[i, 0]],
            [base[i, 1], ee[i, 1]],
            color="C2",
            linewidth=0.8,
            alpha=0.7,
            label="arm (ground projection)" if k == 0 else None,
        )
    ax.plot(ee[:, 0], ee[:, 1], color="C0", linewidth=2.0, label="end-effector path")
    ax.plot(base[:, 0], base[:, 1], color="C1", linewidth=1.5, label="platform path (P)")
    if executed_path is not None:
        executed = np.asarray(executed_path, dtype=float)[:, :2]
        ax.plot(
            executed[:, 0], executed[:, 1], color="C3", linestyle="--", label="executed path (P)"
        )
    ax.plot(*ee[0], marker="o", color="C0", linestyle="none")
    ax.plot(*ee[-1], marker="s", color="C0", linestyle="none")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    label_axes(ax, "x (m, map)", "y (m, map)", title)
