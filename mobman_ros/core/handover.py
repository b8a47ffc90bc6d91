"""Starting a new plan from the robot's current state, at rest or in motion.

A plan normally starts at rest (MODEL.md). When a new path arrives while the robot is
executing, the new plan starts at a *handover* time in the near future, from the state the
running plan will have then, with that state's velocities: the encoded quintics take the
start rates (eqs 34-35), the end-effector path starts with the current end-effector
velocity, so positions and velocities are continuous across the switch.
"""

from __future__ import annotations

import numpy as np

from mobman_ros.core.kinematics import ee_velocity, forward_kinematics
from mobman_ros.core.plan import Plan
from mobman_ros.core.scenario import Scenario, StartState
from mobman_ros.core.trajectories import interpolate_quintic

# A path whose first point is farther than this from the current end-effector is joined to
# it by prefixing the current end-effector position, m.
JOIN_TOLERANCE = 0.01


def state_at(plan: Plan, elapsed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q, qd, qdd`` (6,) of a plan ``elapsed`` seconds after its start (clamped to its end)."""
    q, qd, qdd = interpolate_quintic(plan.t, plan.q, plan.qd, plan.qdd, np.array([elapsed]))
    return q[0], qd[0], qdd[0]


def scenario_from_state(
    template: Scenario,
    q: np.ndarray,
    waypoints: np.ndarray,
    times: np.ndarray | None = None,
    qd: np.ndarray | None = None,
    duration: float | None = None,
) -> Scenario:
    """A scenario that starts at robot state ``q`` (6,) (and rates ``qd``, default at rest).

    The path is ``waypoints`` (K, 3), with the current end-effector position prefixed when it
    is more than JOIN_TOLERANCE from the first waypoint (stamps, when given, are then shifted
    so the join takes the time of one average segment). The elbow branch is the current one.
    """
    q = np.asarray(q, dtype=float)
    qd = np.zeros(6) if qd is None else np.asarray(qd, dtype=float)
    points = np.atleast_2d(np.asarray(waypoints, dtype=float))
    here = forward_kinematics(template.robot, q)
    if points.size == 0 or np.linalg.norm(points[0] - here) > JOIN_TOLERANCE:
        if times is not None and len(times) > 0:
            times = np.asarray(times, dtype=float)
            step = (times[-1] - times[0]) / max(len(times) - 1, 1) if len(times) > 1 else 1.0
            times = np.concatenate(([times[0] - step], times))
        points = np.vstack((here, points)) if points.size else here[None, :]
    else:
        points = points.copy()
        points[0] = here
    moving = bool(np.any(np.abs(qd) > 1e-9))
    start = StartState(
        x=float(q[0]),
        y=float(q[1]),
        heading=float(q[2]),
        elbow="up" if q[5] <= 0 else "down",
        heading_rate=float(qd[2]) if moving else 0.0,
        shoulder_rate=float(qd[4]) if moving else 0.0,
    )
    velocity = tuple(ee_velocity(template.robot, q, qd).tolist()) if moving else (0.0, 0.0, 0.0)
    return template.with_changes(
        waypoints=points,
        times=times,
        duration=template.duration if duration is None else duration,
        start=start,
        start_ee_velocity=velocity,
    )
