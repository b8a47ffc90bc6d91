"""The review's PNG figures, drawn from a :class:`mobman_ros.review.assembly.Review`.

- ``scene.png``: the run from above (``map`` ground plane): the end-effector path planned,
  requested and executed, the planned platform path (each plan over its turn; the part a
  preemption cut off dotted), the executed platform path (``odom``), footprints at intervals,
  obstacles (figures.scene);
- ``joints.png``: x, y, heading and theta4..6 against time, planned (solid) vs executed
  (dashed);
- ``torques.png``: wheel and arm actuator torques against time, planned vs executed;
- ``manipulability.png``: w (eq 20) against time, planned vs executed;
- ``convergence_request_<id>.png``: best and mean cost against generation of each planning
  request (the paper's Figures 6a-9a, figures.convergence).

Time axes are seconds from the bag's first message. Sizes are fixed (``FIGURE_SIZES`` in
inches at ``DPI``), so every PNG has a known pixel size. Built with
``matplotlib.figure.Figure`` (Agg, no display).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from mobman_ros.core.kinematics import forward_kinematics, manipulability_of
from mobman_ros.figures.convergence import draw_convergence
from mobman_ros.figures.scene import (
    draw_footprints,
    draw_obstacles,
    draw_scene,
    footprint_indices,
)
from mobman_ros.review.assembly import Review
from mobman_ros.review.plan_metrics import planned_manipulability
from mobman_ros.review.planner_requests import PlanRequest
from mobman_ros.review.reference import reference_at
from mobman_ros.review.schedule import plan_time_segments, segment_samples
from mobman_ros.review.stamps import NS
from mobman_ros.review.topics import (
    TOPIC_ARM,
    TOPIC_BASE,
    TOPIC_DIAGNOSTICS,
    TOPIC_JOINT_STATES,
    TOPIC_ODOM,
    TOPIC_PLANNED_PATH,
    TOPIC_WHEEL,
)

DPI = 100
FIGURE_SIZES = {  # inches; pixels = inches * DPI
    "scene": (9.0, 7.0),
    "joints": (12.0, 8.0),
    "torques": (12.0, 7.0),
    "manipulability": (10.0, 4.5),
    "convergence": (8.0, 5.0),
}
SCENE_FILE = "scene.png"
JOINTS_FILE = "joints.png"
TORQUES_FILE = "torques.png"
MANIPULABILITY_FILE = "manipulability.png"
CONVERGENCE_FILE = "convergence_request_{request}.png"

PLANNED = {"linestyle": "-", "linewidth": 1.6}
EXECUTED = {"linestyle": "--", "linewidth": 1.2, "color": "k", "alpha": 0.8}


def pixel_size(kind: str) -> tuple[int, int]:
    """(width, height) in pixels of a figure kind ('scene', 'joints', ...)."""
    width, height = FIGURE_SIZES[kind]
    return int(round(width * DPI)), int(round(height * DPI))


def write_figures(r: Review, out_dir: Path) -> tuple[list[Path], list[str]]:
    """Draw every figure the bag allows into ``out_dir`` (created); returns the files
    written and one line per figure or part of a figure that was skipped, and why."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    skipped: list[str] = []
    for name, kind, draw in (
        (SCENE_FILE, "scene", _scene),
        (JOINTS_FILE, "joints", _joints),
        (TORQUES_FILE, "torques", _torques),
        (MANIPULABILITY_FILE, "manipulability", _manipulability),
    ):
        _one(out_dir / name, kind, lambda fig, draw=draw, name=name: draw(fig, r, name, skipped),
             written)
    drawn = 0
    for request in r.requests:
        history = request.history()
        if not history["generation"].size:
            continue
        drawn += 1
        path = out_dir / CONVERGENCE_FILE.format(request=request.request)
        _one(path, "convergence",
             lambda fig, request=request, history=history: _convergence(fig, request, history),
             written)
    if not drawn:
        why = f"{TOPIC_DIAGNOSTICS} is missing" if not r.contents.find(TOPIC_DIAGNOSTICS) \
            else f"no planner progress statuses in {TOPIC_DIAGNOSTICS}"
        skipped.append(f"convergence_request_*.png: not drawn: {why}")
    return written, skipped


def _one(path: Path, kind: str, draw: Callable[[Figure], bool], written: list[Path]) -> None:
    figure = Figure(figsize=FIGURE_SIZES[kind], dpi=DPI, layout="constrained")
    if draw(figure):
        figure.savefig(path, dpi=DPI)
        written.append(path)


# -- scene -------------------------------------------------------------------------------------


def _scene(figure: Figure, r: Review, name: str, skipped: list[str]) -> bool:
    ax = figure.add_subplot()
    length, width = r.robot.platform_length, r.robot.platform_width
    pieces = []  # t (s), ee (S, 3), q (S, 6) of the executed turns of each plan
    for execution, first, last in plan_time_segments(r.executions):
        plan = execution.plan
        platform = plan.platform()
        if platform is None or plan.arm is None:
            continue
        t = plan.arm.t[segment_samples(plan.arm.t, first, last)]
        q = reference_at(plan, t).q
        zero = plan.stamp_ns + execution.shift_ns
        pieces.append((r.plan_seconds(zero, t), forward_kinematics(r.robot, q), q))
    executed = r.executed.odom_pose
    drew = False
    if pieces:
        t = np.concatenate([p[0] for p in pieces])
        ee = np.vstack([p[1] for p in pieces])
        q = np.vstack([p[2] for p in pieces])
        draw_scene(ax, t, ee, q[:, :2], q[:, 2], length, width, r.obstacles,
                   executed_path=executed, title=None)
        drew = True
    else:
        skipped.append(f"{name}: no planned paths (needs {TOPIC_ARM} and {TOPIC_BASE} or "
                       f"{TOPIC_PLANNED_PATH})")
        draw_obstacles(ax, r.obstacles)
        if executed is not None:
            t = (r.executed.odom_t - r.t0_ns) / NS
            picks = footprint_indices(t)
            draw_footprints(ax, executed[picks, :2], executed[picks, 2], length, width)
            ax.plot(executed[:, 0], executed[:, 1], color="C3", linestyle="--",
                    label="executed path (P)")
        drew = drew or executed is not None or bool(r.obstacles)
    preempted = (s for s in plan_time_segments(r.executions) if s[0].preempted)
    for k, (execution, _, last) in enumerate(preempted):
        platform = execution.plan.platform()
        if platform is None:
            continue
        rest = platform[0] >= last
        ax.plot(platform[1][rest, 0], platform[1][rest, 1], color="C1", linestyle=":",
                label="planned, cut by a preemption" if k == 0 else None)
    for k, (_, waypoints) in enumerate(r.ee_paths):
        ax.plot(waypoints[:, 0], waypoints[:, 1], color="C0", linestyle=":", marker="x",
                markersize=4, label="requested ee path" if k == 0 else None)
        drew = True
    if r.executed.ee is not None:
        ax.plot(r.executed.ee[:, 0], r.executed.ee[:, 1], color="C4", linewidth=0.8,
                label="executed end-effector")
        drew = True
    if executed is None:
        skipped.append(f"{name}: no executed platform path ({TOPIC_ODOM} missing)")
    if not drew:
        skipped.append(f"{name}: not drawn: no plan, path, obstacle or odometry in the bag")
        return False
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x (m, map)")
    ax.set_ylabel("y (m, map)")
    ax.set_title("Run seen from above")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return True


# -- joints ------------------------------------------------------------------------------------

JOINT_PANELS = (("x", "m"), ("y", "m"), ("heading theta3", "rad"), ("yaw theta4", "rad"),
                ("shoulder theta5", "rad"), ("elbow theta6", "rad"))


def _joints(figure: Figure, r: Review, name: str, skipped: list[str]) -> bool:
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
                axes[3 + j].plot(t, plan.arm.positions[picks, j], color=f"C{k % 10}",
                                 label=label, **PLANNED)
            planned = True
    if not planned:
        skipped.append(f"{name}: no planned curves (no {TOPIC_ARM}, {TOPIC_BASE} or "
                       f"{TOPIC_PLANNED_PATH} of a plan that ran)")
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
            axes[3 + j].plot((ex.joints_t - r.t0_ns) / NS, ex.arm[:, j], label="executed",
                             **EXECUTED)
    else:
        skipped.append(f"{name}: no executed arm joints ({TOPIC_JOINT_STATES} missing)")
    if not planned and ex.odom_pose is None and ex.arm is None:
        skipped.append(f"{name}: not drawn: nothing planned or executed in the bag")
        return False
    for ax, (title, unit) in zip(axes, JOINT_PANELS, strict=True):
        ax.set_ylabel(f"{title} ({unit})")
        ax.grid(True, alpha=0.3)
    for ax in (axes[2], axes[5]):
        ax.set_xlabel("time (s from the bag's start)")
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


# -- torques -----------------------------------------------------------------------------------

ACTUATORS = ("right wheel", "left wheel", "theta4", "theta5", "theta6")


def _torques(figure: Figure, r: Review, name: str, skipped: list[str]) -> bool:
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
                ax.plot(t, trajectory.effort[picks, j], color=f"C{column}",
                        label=f"{ACTUATORS[column]} planned", **PLANNED)
            planned[part] = True
    for part, topic in (("wheels", TOPIC_WHEEL), ("arm", TOPIC_ARM)):
        if not planned[part]:
            skipped.append(f"{name}: no planned {part} torques ({topic} of a plan that ran "
                           "missing)")
    ex = r.executed
    if ex.effort is not None:
        t = (ex.joints_t - r.t0_ns) / NS
        for column in range(5):
            ax = wheels_ax if column < 2 else arm_ax
            ax.plot(t, ex.effort[:, column], label=f"{ACTUATORS[column]} executed",
                    **{**EXECUTED, "color": f"C{column}"})
    else:
        skipped.append(f"{name}: no executed torques ({TOPIC_JOINT_STATES} missing or "
                       "without effort)")
    if not any(planned.values()) and ex.effort is None:
        skipped.append(f"{name}: not drawn: no torque in the bag")
        return False
    for ax, title in ((wheels_ax, "wheel torques"), (arm_ax, "arm torques")):
        ax.set_ylabel(f"{title} (N m)")
        ax.grid(True, alpha=0.3)
        _dedupe_legend(ax)
    arm_ax.set_xlabel("time (s from the bag's start)")
    figure.suptitle("Actuator torques: planned (solid) vs executed (dashed)")
    return True


def _dedupe_legend(ax: Axes) -> None:
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    if unique:
        ax.legend(unique.values(), unique.keys(), loc="best", fontsize="x-small", ncol=2)


# -- manipulability ----------------------------------------------------------------------------


def _manipulability(figure: Figure, r: Review, name: str, skipped: list[str]) -> bool:
    ax = figure.add_subplot()
    planned = False
    for k, (execution, first, last) in enumerate(plan_time_segments(r.executions)):
        samples = planned_manipulability(execution.plan, r.robot)
        if samples is None:
            continue
        picks = segment_samples(samples[0], first, last)
        zero = execution.plan.stamp_ns + execution.shift_ns
        ax.plot(r.plan_seconds(zero, samples[0][picks]), samples[1][picks],
                color=f"C{k % 10}", label=f"planned {execution.plan.name}", **PLANNED)
        planned = True
    if not planned:
        skipped.append(f"{name}: no planned manipulability ({TOPIC_ARM} of a plan that ran "
                       "missing)")
    ex = r.executed
    if ex.arm is not None:
        w = manipulability_of(r.robot, ex.arm[:, 1], ex.arm[:, 2])
        ax.plot((ex.joints_t - r.t0_ns) / NS, w, label="executed", **EXECUTED)
    else:
        skipped.append(f"{name}: no executed manipulability ({TOPIC_JOINT_STATES} missing)")
    if not planned and ex.arm is None:
        skipped.append(f"{name}: not drawn: no arm motion in the bag")
        return False
    ax.set_xlabel("time (s from the bag's start)")
    ax.set_ylabel("w = |l5 l6 sin(theta6) rho| (eq 20)")
    ax.set_title("Manipulability: planned (solid) vs executed (dashed)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return True


# -- convergence -------------------------------------------------------------------------------


def _convergence(figure: Figure, request: PlanRequest, history: dict[str, np.ndarray]) -> bool:
    ax = figure.add_subplot()
    title = f"Request {request.request}"
    if request.plan_name:
        title += f", plan {request.plan_name}"
    draw_convergence(ax, history["generation"], history["best_cost"], history["mean_cost"],
                     history["best_so_far"], title=title)
    if not request.history_complete:
        total = request.generations
        ax.text(0.01, 0.01, f"{history['generation'].size} of {total or '?'} generations "
                "reported (progress statuses are throttled)", transform=ax.transAxes,
                fontsize="small", va="bottom")
    return True
