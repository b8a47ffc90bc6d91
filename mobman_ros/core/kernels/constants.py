"""The kernels' fixed inputs, built once per problem from the robot model and the problem.

:class:`Chain` is :class:`mobman_ros.core.dynamics._Chain` (the per-robot constants of the
Newton-Euler pass) as a tuple numba can take: :func:`constants_for` copies it field by
field, so the inertias are derived in one place, ``dynamics._chain``. :class:`Constants`
adds the arm's lengths and bounds from the robot and what the problem fixes (the path at
the via-points, the start, eq 41's settings, eq 21's weights, the obstacles).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from mobman_ros.core.dynamics import _chain

if TYPE_CHECKING:
    from mobman_ros.core.problem import PlanningProblem
    from mobman_ros.core.robot import RobotParams

# The violation of a sample whose footprint hits an obstacle: this plus the depth of the hit
# (footprint.overlap_depth) per general.BOUND_SCALE, so the search sees how far a motion is
# from clear.
HIT_FLOOR = 0.1

# Columns of the obstacle edge table (one row per polygon edge, polygons in order).
MID_X, MID_Y, HALF_X, HALF_Y, HALF_LEN = 0, 1, 2, 3, 4  # midpoint, half edge, |half| [m]
START_X, START_Y, END_Y, INV_SLOPE, POLYGON = 5, 6, 7, 8, 9  # crossing-number test
EDGE_COLUMNS = 10


class Obstacles(NamedTuple):
    """The edges of the obstacle polygons as one table, as geometry's edge table.

    edges: (E, EDGE_COLUMNS): midpoint x, y, half edge vector x, y and its length [m];
    start x, y, end y [m] and dx/dy (0 for a horizontal edge) for the crossing-number test;
    index of the edge's polygon. scale: largest |vertex coordinate| [m] (sets the touching
    tolerance). One array rather than several: every array an inlined kernel receives is
    reference-counted (atomically) per call.
    """

    edges: np.ndarray
    scale: float


def obstacle_edges(polygons: Sequence[np.ndarray]) -> Obstacles:
    """Edge table of validated polygons (each (k, 2), counter-clockwise), as geometry's."""
    if len(polygons) == 0:
        return Obstacles(np.zeros((0, EDGE_COLUMNS)), 0.0)
    starts = np.concatenate([np.asarray(p, float) for p in polygons])
    ends = np.concatenate([np.roll(np.asarray(p, float), -1, axis=0) for p in polygons])
    rise = ends[:, 1] - starts[:, 1]
    inv_slope = np.divide(
        ends[:, 0] - starts[:, 0], rise, out=np.zeros_like(rise), where=rise != 0.0
    )
    half = 0.5 * (ends - starts)
    table = np.empty((len(starts), EDGE_COLUMNS))
    table[:, [MID_X, MID_Y]] = 0.5 * (starts + ends)
    table[:, [HALF_X, HALF_Y]] = half
    table[:, HALF_LEN] = np.hypot(half[:, 0], half[:, 1])
    table[:, [START_X, START_Y]] = starts
    table[:, END_Y] = ends[:, 1]
    table[:, INV_SLOPE] = inv_slope
    table[:, POLYGON] = np.repeat(np.arange(len(polygons)), [len(p) for p in polygons])
    return Obstacles(table, float(np.max(np.abs(starts))))


class Chain(NamedTuple):
    """``dynamics._Chain``'s fields, in SI units (see there)."""

    platform_inertia: float
    base_mass: float
    column_length: float
    column_com: float
    column_mass: float
    upper_arm_length: float
    upper_arm_com: float
    upper_arm_mass: float
    upper_arm_inertia: float
    forearm_com: float
    forearm_mass: float
    forearm_inertia: float
    gravity: float
    wheel_radius: float
    track: float


def chain_of(robot: RobotParams) -> Chain:
    """The Newton-Euler constants of a robot, from ``dynamics._chain``."""
    chain = _chain(robot)
    return Chain(*(float(getattr(chain, name)) for name in Chain._fields))


class Constants(NamedTuple):
    """Everything the evaluation kernels need that does not change between calls.

    Robot (SI): chain (:class:`Chain`); l4, l5, l6; bounds (3, 2) of [yaw, shoulder, elbow]
    (rad); torque_limits (5,) N m. Problem: via_times (N,) s; ee_pos, ee_vel, ee_acc (N, 3)
    the path at the via-points; start_xy (2,) m; branch +-1 (eq 45's branch); heading_step,
    shoulder_step (rad), max_multiple, attempts: eq 41's regeneration; margin (m) and half
    extents of the footprint (m); eps, lam, max_manipulability: eq 21; obstacles:
    :class:`Obstacles`; duration T (s), start and goal values (rad) and start rates (rad/s)
    of heading and shoulder: the quintics of eqs 29-39; regeneration_seed: mixed into eq 41's
    draws.
    """

    chain: Chain
    l4: float
    l5: float
    l6: float
    bounds: np.ndarray
    torque_limits: np.ndarray
    via_times: np.ndarray
    ee_pos: np.ndarray
    ee_vel: np.ndarray
    ee_acc: np.ndarray
    start_xy: np.ndarray
    branch: float
    heading_step: float
    shoulder_step: float
    max_multiple: int
    attempts: int
    half_length: float
    half_width: float
    margin: float
    eps: float
    lam: float
    max_manipulability: float
    obstacles: Obstacles
    duration: float
    heading_start: float
    heading_goal: float
    heading_rate: float
    shoulder_start: float
    shoulder_goal: float
    shoulder_rate: float
    regeneration_seed: int


def _array(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=float)


def constants_for(problem: PlanningProblem) -> Constants:
    """The kernels' constants of a planning problem (robot, path, start, settings)."""
    r, s = problem.robot, problem.scenario
    ee_pos, ee_vel, ee_acc = (_array(a) for a in problem.via_ee)
    return Constants(
        chain=chain_of(r),
        l4=float(r.column_length),
        l5=float(r.upper_arm_length),
        l6=float(r.forearm_length),
        bounds=_array(r.arm_joint_limits),
        torque_limits=_array(r.torque_limits),
        via_times=_array(problem.via_times),
        ee_pos=ee_pos,
        ee_vel=ee_vel,
        ee_acc=ee_acc,
        start_xy=_array(problem.q0[:2]),
        branch=float(problem.branch),
        heading_step=float(s.regeneration.heading_step),
        shoulder_step=float(s.regeneration.shoulder_step),
        max_multiple=int(s.regeneration.max_multiple),
        attempts=int(s.regeneration.attempts),
        half_length=0.5 * float(r.platform_length),
        half_width=0.5 * float(r.platform_width),
        margin=float(s.safety_margin),
        eps=float(s.eps),
        lam=float(s.lam),
        max_manipulability=float(problem.max_manipulability),
        obstacles=obstacle_edges(problem.obstacles.polygons),
        duration=float(s.duration),
        heading_start=float(problem.q0[2]),
        heading_goal=float(problem.goal_heading),
        heading_rate=float(s.start.heading_rate),
        shoulder_start=float(problem.q0[4]),
        shoulder_goal=float(problem.goal_shoulder),
        shoulder_rate=float(s.start.shoulder_rate),
        regeneration_seed=int(s.regeneration.seed),
    )
