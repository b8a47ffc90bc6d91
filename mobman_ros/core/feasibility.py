"""Up-front checks: requests that no motion can satisfy, refused before any search.

Each check is exact or errs on the side of planning: it refuses only what is provably
infeasible for the model of MODEL.md, and says what to change. The planner runs
:func:`check_request` after building the problem (which itself refuses a start that the arm
cannot reach, a start on an obstacle and a path outside the arm's vertical range).

- :func:`reachable_shoulders`: the shoulder angles from which the arm reaches a height with
  the plan's elbow branch (eq 45), within the joint bounds; a path point that no shoulder
  reaches cannot be on any plan (GoalUnreachableError). Sampled every SHOULDER_STEP rad with
  every inequality relaxed by a Lipschitz margin, so a reachable interval between two
  samples is never missed.
- :func:`blocking_obstacle`: the footprint contains the disc of radius ``min(l3, d3) / 2``
  round P, and P stands at most the arm's horizontal reach from the end effector's ground
  point; an obstacle with the end effector so deep inside it that every such P puts the
  footprint on it blocks every motion (BlockedError).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mobman_ros.core.errors import BlockedError, GoalUnreachableError
from mobman_ros.core.geometry import point_in_polygon
from mobman_ros.core.inverse_kinematics import MIN_FOREARM_COSINE, MIN_REACH, wrap_angle
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.trajectories import sample_times

if TYPE_CHECKING:
    from mobman_ros.core.problem import PlanningProblem

SHOULDER_STEP = 1e-3  # rad between sampled shoulder angles


def lipschitz(robot: RobotParams) -> float:
    """A bound of |d/d theta5| of every quantity the reach conditions bound (sine, forearm
    cosine, elbow, reach / (l5 + l6)) where |cos(forearm)| >= MIN_FOREARM_COSINE."""
    return 2.0 + robot.upper_arm_length / (robot.forearm_length * MIN_FOREARM_COSINE)


def reachable_shoulders(
    robot: RobotParams, height: np.ndarray, branch: float, margin: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """For each end-effector height (S,) (m above ground): the sampled shoulder angles (G,)
    and a mask (S, G) of those that may reach it with the elbow ``branch`` (+1 / -1), every
    inequality relaxed by ``margin`` (default: the Lipschitz margin of the sampling)."""
    margin = lipschitz(robot) * SHOULDER_STEP / 2 if margin is None else margin
    (s_lo, s_hi), (e_lo, e_hi) = robot.shoulder_limits, robot.elbow_limits
    shoulder = np.arange(s_lo, s_hi + SHOULDER_STEP / 2, SHOULDER_STEP)
    l4, l5, l6 = robot.column_length, robot.upper_arm_length, robot.forearm_length
    sine = (np.asarray(height, float)[:, None] - l4 - l5 * np.sin(shoulder)) / l6
    ok = np.abs(sine) <= 1.0 + margin
    clipped = np.clip(sine, -1.0, 1.0)
    cosine = branch * np.sqrt(1.0 - clipped**2)
    ok &= np.abs(cosine) >= MIN_FOREARM_COSINE - margin
    forearm = np.arcsin(clipped) if branch > 0 else np.pi - np.arcsin(clipped)
    elbow = wrap_angle(forearm - shoulder)
    ok &= (elbow >= e_lo - margin) & (elbow <= e_hi + margin)
    ok &= l5 * np.cos(shoulder) + l6 * cosine >= MIN_REACH - margin * (l5 + l6)
    return shoulder, ok


def check_request(problem: PlanningProblem) -> None:
    """Every up-front check of this module on a built problem (raises the first refusal):
    heights at the via-points (the start and the end among them), obstacles at every
    output sample."""
    check_heights(problem.robot, problem.via_times, problem.via_ee[0], problem.branch)
    times = sample_times(problem.scenario.duration, problem.scenario.output_dt)
    blocking_obstacle(problem.robot, times, problem.output_ee[0], problem.scenario.obstacles)


def check_heights(robot: RobotParams, times: np.ndarray, ee: np.ndarray, branch: float) -> None:
    """GoalUnreachableError when some path point (times (S,), ee (S, 3)) is out of reach of
    every shoulder with the elbow branch; the message names the first and the end."""
    _, ok = reachable_shoulders(robot, ee[:, 2], branch)
    bad = ~ok.any(axis=1)
    if np.any(bad):
        k = int(np.argmax(bad))
        side = "up" if branch > 0 else "down (forearm pointing back)"
        raise GoalUnreachableError(
            f"the path point {np.round(ee[k], 3).tolist()} at t = {times[k]:.3f} s is out of "
            f"reach with the elbow {side} for every shoulder angle within "
            f"[{robot.shoulder_limits[0]:.3f}, {robot.shoulder_limits[1]:.3f}] rad: move it "
            "nearer the shoulder's height or start with the other elbow"
        )


def goal_shoulder_hint(robot: RobotParams, height: float, branch: float, goal: float) -> str:
    """A sentence when the goal shoulder cannot reach the path's end height (else empty):
    the range of shoulders that can."""
    shoulder, ok = reachable_shoulders(robot, np.array([height]), branch, margin=0.0)
    ok = ok[0]
    index = int(np.argmin(np.abs(shoulder - goal)))
    if ok[index] or not ok.any():
        return ""
    inside = shoulder[ok]
    return (
        f"the goal shoulder {goal:.3f} rad cannot reach the path's end (z = {height:.3f} m); "
        f"shoulders in [{inside.min():.3f}, {inside.max():.3f}] rad can: set goal.shoulder there"
    )


def horizontal_reach_bound(robot: RobotParams, height: np.ndarray) -> np.ndarray:
    """An upper bound (S,) of the arm's horizontal reach at end-effector heights (S,), m."""
    reach = robot.upper_arm_length + robot.forearm_length
    dz = np.asarray(height, float) - robot.column_length
    return np.sqrt(np.maximum(reach**2 - dz**2, 0.0))


def blocking_obstacle(
    robot: RobotParams, times: np.ndarray, ee: np.ndarray, polygons: tuple[np.ndarray, ...]
) -> None:
    """BlockedError when an obstacle holds the end effector so deep that no platform position
    within the arm's reach keeps the footprint off it (module docstring)."""
    if not polygons:
        return
    radius = 0.5 * min(robot.platform_length, robot.platform_width)
    needed = horizontal_reach_bound(robot, ee[:, 2]) - radius
    for index, polygon in enumerate(polygons):
        depth = _depth(ee[:, :2], np.asarray(polygon, float))
        blocked = depth >= needed
        if np.any(blocked):
            k = int(np.argmax(blocked))
            raise BlockedError(
                f"obstacle {index} blocks every motion: at t = {times[k]:.3f} s the end "
                f"effector {np.round(ee[k], 3).tolist()} is {depth[k]:.3f} m inside it, and "
                f"the platform stands at most {needed[k] + radius:.3f} m from the end "
                f"effector, its footprint {radius:.3f} m round its centre: move the path off "
                "the obstacle"
            )


def _depth(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance (S,) from each point (S, 2) to the polygon's boundary inside it, else -1."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    edge = b - a
    rel = points[:, None, :] - a[None, :, :]
    s = np.clip(np.einsum("sek,ek->se", rel, edge) / np.einsum("ek,ek->e", edge, edge), 0, 1)
    nearest = a[None] + s[..., None] * edge[None]
    distance = np.linalg.norm(points[:, None, :] - nearest, axis=-1).min(axis=1)
    return np.where(point_in_polygon(points, polygon), distance, -1.0)
