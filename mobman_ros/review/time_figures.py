"""The figures against time, planned (solid, each plan over its turn) vs executed (dashed):

- ``joints.png``: x, y, heading and theta4..6;
- ``torques.png``: wheel and arm actuator torques;
- ``manipulability.png``: w (eq 20).

Time axes are seconds from the bag's first message.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from mobman_ros.core.kinematics import manipulability_of
from mobman_ros.figures.axes import label_axes
from mobman_ros.review.assembly import Review
from mobman_ros.review.figure_style import EXECUTED, PLANNED, TIME_LABEL
from mobman_ros.review.plan_metrics import planned_manipulability
from mobman_ros.review.schedule import plan_time_segments, segment_samples
from mobman_ros.review.stamps import NS
from mobman_ros.review.topics import (
    TOPIC_ARM,
    TOPIC_BASE,
    TOPIC_JOINT_STATES,
    TOPIC_ODOM,
    TOPIC_PLANNED_PATH,
    TOPIC_WHEEL,
)

JOINT_PANELS = (
    ("x", "m"),
    ("y", "m"),
    ("heading theta3", "rad"),
    ("yaw theta4", "rad"),
    ("shoulder theta5", "rad"),
    ("elbow theta6", "rad"),
)
ACTUATORS = ("right wheel", "left wheel", "theta4", "theta5", "theta6")
# Each function below draws into a figure and returns False (with a line in ``skipped``)
# when there was nothing to draw; ``name`` is the file name used in those lines.


def draw_joints(figure: Figure, r: Review, name: str, skipped: list[str]) -> bool:
    axes = figure.subplots(3, 2, sharex=True).T.ravel()
    planned = False
    for k, (execution, first, last) in enumerate(plan_time_segments(r.executions)):
        plan = execution.plan
        label = f"planned {plan.name}"
        platform = plan.platform()
        if platform is not None:
            picks = segment_samples(platform[0], first, last)
            t = r.plan_seconds(plan.stamp_ns + execution.shift_ns, platform[0][picks])
            for j in range(3):
                axes[j].plot(t, platform[1][picks, j], color=f"C{k % 10}", label=label, **PLANNED)
            planned = True
        if plan.arm is not None:
            picks = segment_samples(plan.arm.t, first, last)
            t = r.plan_seconds(plan.stamp_ns + execution.shift_ns, plan.arm.t[picks])
            for j in range(3):
                axes[3 + j].plot(
                    t, plan.arm.positions[picks, j], color=f"C{k % 10}", label=label, **PLANNED
                )
            planned = True
    if not planned:
        skipped.append(
            f"{name}: no planned curves (no {TOPIC_ARM}, {TOPIC_BASE} or "
            f"{TOPIC_PLANNED_PATH} of a plan that ran)"
        )
    ex = r.executed
    if ex.odom_pose is not None:
        pose = ex.odom_pose.copy()
        pose[:, 2] += _heading_shift(r)
        for j in range(3):
            axes[j].plot((ex.odom_t - r.t0_ns) / NS, pose[:, j], label="executed", **EXECUTED)
    else:
        skipped.append(f"{name}: no executed x, y, heading ({TOPIC_ODOM} missing)")
    if ex.arm is not None:
        for j in range(3):
            axes[3 + j].plot(
                (ex.joints_t - r.t0_ns) / NS, ex.arm[:, j], label="executed", **EXECUTED
            )
    else:
        skipped.append(f"{name}: no executed arm joints ({TOPIC_JOINT_STATES} missing)")
    if not planned and ex.odom_pose is None and ex.arm is None:
        skipped.append(f"{name}: not drawn: nothing planned or executed in the bag")
        return False
    for ax, (title, unit) in zip(axes, JOINT_PANELS, strict=True):
        ax.set_ylabel(f"{title} ({unit})")
        ax.grid(True, alpha=0.3)
    for ax in (axes[2], axes[5]):
        ax.set_xlabel(TIME_LABEL)
    axes[0].legend(loc="best", fontsize="x-small")
    figure.suptitle("Joint angles: planned (solid) vs executed (dashed)")
    return True


def _heading_shift(r: Review) -> float:
    """A multiple of 2 pi that brings the executed heading next to the planned one."""
    ex = r.executed
    for execution, first, _ in plan_time_segments(r.executions):
        platform = execution.plan.platform()
        if platform is None or ex.odom_t is None:
            continue
        planned = float(np.interp(first, platform[0], platform[1][:, 2]))
        executed = float(np.interp(execution.start_ns, ex.odom_t, ex.odom_pose[:, 2]))
        return 2 * math.pi * round((planned - executed) / (2 * math.pi))
    return 0.0


def draw_torques(figure: Figure, r: Review, name: str, skipped: list[str]) -> bool:
    wheels_ax, arm_ax = figure.subplots(2, 1, sharex=True)
    planned = {"wheels": False, "arm": False}
    for execution, first, last in plan_time_segments(r.executions):
        plan = execution.plan
        for part, ax, columns in (("wheels", wheels_ax, (0, 1)), ("arm", arm_ax, (2, 3, 4))):
            trajectory = plan.wheels if part == "wheels" else plan.arm
            if trajectory is None:
                continue
            picks = segment_samples(trajectory.t, first, last)
            t = r.plan_seconds(plan.stamp_ns + execution.shift_ns, trajectory.t[picks])
            for j, column in enumerate(columns):
                ax.plot(
                    t,
                    trajectory.effort[picks, j],
                    color=f"C{column}",
                    label=f"{ACTUATORS[column]} planned",
                    **PLANNED,
                )
            planned[part] = True
    for part, topic in (("wheels", TOPIC_WHEEL), ("arm", TOPIC_ARM)):
        if not planned[part]:
            skipped.append(
                f"{name}: no planned {part} torques ({topic} of a plan that ran missing)"
            )
    ex = r.executed
    if ex.effort is not None:
        t = (ex.joints_t - r.t0_ns) / NS
        for column in range(5):
            ax = wheels_ax if column < 2 else arm_ax
            ax.plot(
                t,
                ex.effort[:, column],
                label=f"{ACTUATORS[column]} executed",
                **{**EXECUTED, "color": f"C{column}"},
            )
    else:
        skipped.append(
            f"{name}: no executed torques ({TOPIC_JOINT_STATES} missing or without effort)"
        )
    if not any(planned.values()) and ex.effort is None:
        skipped.append(f"{name}: not drawn: no torque in the bag")
        return False
    for ax, title in ((wheels_ax, "wheel torques"), (arm_ax, "arm torques")):
        ax.set_ylabel(f"{title} (N m)")
        ax.grid(True, alpha=0.3)
        _dedupe_legend(ax)
    arm_ax.set_xlabel(TIME_LABEL)
    figure.suptitle("Actuator torques: planned (solid) vs executed (dashed)")
    return True


def _dedupe_legend(ax: Axes) -> None:
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    if unique:
        ax.legend(unique.values(), unique.keys(), loc="best", fontsize="x-small", ncol=2)


def draw_manipulability(figure: Figure, r: Review, name: str, skipped: list[str]) -> bool:
    ax = figure.add_subplot()
    planned = False
    for k, (execution, first, last) in enumerate(plan_time_segments(r.executions)):
        samples = planned_manipulability(execution.plan, r.robot)
        if samples is None:
            continue
        picks = segment_samples(samples[0], first, last)
        zero = execution.plan.stamp_ns + execution.shift_ns
        ax.plot(
            r.plan_seconds(zero, samples[0][picks]),
            samples[1][picks],
            color=f"C{k % 10}",
            label=f"planned {execution.plan.name}",
            **PLANNED,
        )
        planned = True
    if not planned:
        skipped.append(
            f"{name}: no planned manipulability ({TOPIC_ARM} of a plan that ran missing)"
        )
    ex = r.executed
    if ex.arm is not None:
        w = manipulability_of(r.robot, ex.arm[:, 1], ex.arm[:, 2])
        ax.plot((ex.joints_t - r.t0_ns) / NS, w, label="executed", **EXECUTED)
    else:
        skipped.append(f"{name}: no executed manipulability ({TOPIC_JOINT_STATES} missing)")
    if not planned and ex.arm is None:
        skipped.append(f"{name}: not drawn: no arm motion in the bag")
        return False
    label_axes(
        ax,
        TIME_LABEL,
        "w = |l5 l6 sin(theta6) rho| (eq 20)",
        "Manipulability: planned (solid) vs executed (dashed)",
    )
    return True
