"""``scene.png``: the run from above (``map`` ground plane).

The end-effector path planned, requested and executed, the planned platform path (each plan
over its turn; the part a preemption cut off dotted), the executed platform path
(``odom``), footprints at intervals and the obstacles (``mobman_ros.figures.scene``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.figures.axes import label_axes
from mobman_ros.figures.scene import (
    draw_footprints,
    draw_obstacles,
    draw_scene,
    footprint_indices,
)
from mobman_ros.review.assembly import Review
from mobman_ros.review.schedule import plan_time_segments, segment_samples
from mobman_ros.review.stamps import NS
from mobman_ros.review.topics import TOPIC_ARM, TOPIC_BASE, TOPIC_ODOM, TOPIC_PLANNED_PATH


def draw_scene_figure(figure: Figure, r: Review, name: str, skipped: list[str]) -> bool:
    """Draw the scene into ``figure``; False (and a line in ``skipped``) if nothing to draw."""
    ax = figure.add_subplot()
    length, width = r.robot.platform_length, r.robot.platform_width
    pieces = []  # t (s), ee (S, 3), q (S, 6) of the executed turns of each plan
    for execution, first, last in plan_time_segments(r.executions):
        plan = execution.plan
        platform = plan.platform()
        if platform is None or plan.arm is None:
            continue
        t = plan.arm.t[segment_samples(plan.arm.t, first, last)]
        q = plan.reference_at(t).q
        zero = plan.stamp_ns + execution.shift_ns
        pieces.append((r.plan_seconds(zero, t), forward_kinematics(r.robot, q), q))
    executed = r.executed.odom_pose
    drew = False
    if pieces:
        t = np.concatenate([p[0] for p in pieces])
        ee = np.vstack([p[1] for p in pieces])
        q = np.vstack([p[2] for p in pieces])
        draw_scene(
            ax,
            t,
            ee,
            q[:, :2],
            q[:, 2],
            length,
            width,
            r.obstacles,
            executed_path=executed,
            title=None,
        )
        drew = True
    else:
        skipped.append(
            f"{name}: no planned paths (needs {TOPIC_ARM} and {TOPIC_BASE} or {TOPIC_PLANNED_PATH})"
        )
        draw_obstacles(ax, r.obstacles)
        if executed is not None:
            t = (r.executed.odom_t - r.t0_ns) / NS
            picks = footprint_indices(t)
            draw_footprints(ax, executed[picks, :2], executed[picks, 2], length, width)
            _plot_path(ax, executed, color="C3", linestyle="--", label="executed path (P)")
        drew = drew or executed is not None or bool(r.obstacles)
    preempted = (s for s in plan_time_segments(r.executions) if s[0].preempted)
    for k, (execution, _, last) in enumerate(preempted):
        platform = execution.plan.platform()
        if platform is None:
            continue
        rest = platform[0] >= last
        label = "planned, cut by a preemption" if k == 0 else None
        _plot_path(ax, platform[1][rest], color="C1", linestyle=":", label=label)
    for k, (_, waypoints) in enumerate(r.ee_paths):
        label = "requested ee path" if k == 0 else None
        _plot_path(ax, waypoints, color="C0", linestyle=":", marker="x", markersize=4, label=label)
        drew = True
    if r.executed.ee is not None:
        _plot_path(ax, r.executed.ee, color="C4", linewidth=0.8, label="executed end-effector")
        drew = True
    if executed is None:
        skipped.append(f"{name}: no executed platform path ({TOPIC_ODOM} missing)")
    if not drew:
        skipped.append(f"{name}: not drawn: no plan, path, obstacle or odometry in the bag")
        return False
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    label_axes(ax, "x (m, map)", "y (m, map)", "Run seen from above")
    return True


def _plot_path(ax: Axes, points: np.ndarray, **style: Any) -> None:
    """The ground-plane trace of ``points`` (S, 2+) ``[x, y, ...]`` [m, map]."""
    ax.plot(points[:, 0], points[:, 1], **style)
