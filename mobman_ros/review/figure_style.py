"""How the review's figures look: planned (solid) and executed (dashed) lines and the time
axis's label (the labels, grid and legend every single-panel figure ends with are
:func:`mobman_ros.figures.axes.label_axes`)."""

from __future__ import annotations

PLANNED = {"linestyle": "-", "linewidth": 1.6}
EXECUTED = {"linestyle": "--", "linewidth": 1.2, "color": "k", "alpha": 0.8}
TIME_LABEL = "time (s from the bag's start)"
