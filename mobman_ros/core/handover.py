"""Starting a new plan from the robot's current state, at rest or in motion.

A plan normally starts at rest (MODEL.md). When a new path arrives while the robot is
executing, the new plan starts at a *handover* time in the near future, from the state the
running plan will have then: its ``q``, ``qd`` and ``qdd``. The encoded joints start with
those rates and accelerations (``StartState.heading_rate`` ... ``shoulder_acceleration``;
the general method's base quintics take all three), and the end-effector path starts with
the current end-effector velocity and acceleration (``Scenario.start_ee_velocity``,
``start_ee_acceleration``), so positions, velocities, accelerations and hence torques are
continuous across the switch.
"""

from __future__ import annotations

import numpy as np

from mobman_ros.core.kinematics import ee_velocity, forward_kinematics
from mobman_ros.core.plan import Plan
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.scenario import Scenario, StartState
from mobman_ros.core.trajectories import interpolate_quintic

# A path whose first point is farther than this from the current end-effector is joined to
# it by prefixing the current end-effector position, m.
JOIN_TOLERANCE = 0.01


def state_at(plan: Plan, elapsed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q, qd, qdd`` (6,) of a plan ``elapsed`` seconds after its start (clamped to its end)."""
    q, qd, qdd = interpolate_quintic(plan.t, plan.q, plan.qd, plan.qdd, np.array([elapsed]))
    return q[0], qd[0], qdd[0]


def ee_acceleration(
    robot: RobotParams, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> np.ndarray:
    """End-effector acceleration (..., 3) in ``map`` (m/s^2) from ``q, qd, qdd`` (..., 6).

    The time derivative of :func:`~mobman_ros.core.kinematics.ee_velocity` (eqs 43-45):
    with ``phi = theta3 + theta4`` and ``rho`` the arm's horizontal reach,
    ``x_e = x + cos(phi) rho``, ``y_e = y + sin(phi) rho``, ``z_e = l4 + l5 sin(theta5) +
    l6 sin(theta5 + theta6)``.
    """
    l5, l6 = robot.upper_arm_length, robot.forearm_length
    phi, phi_d = q[..., 2] + q[..., 3], qd[..., 2] + qd[..., 3]
    phi_dd = qdd[..., 2] + qdd[..., 3]
    th5, th5_d, th5_dd = q[..., 4], qd[..., 4], qdd[..., 4]
    th56, th56_d = q[..., 4] + q[..., 5], qd[..., 4] + qd[..., 5]
    th56_dd = qdd[..., 4] + qdd[..., 5]
    c5, s5, c56, s56 = np.cos(th5), np.sin(th5), np.cos(th56), np.sin(th56)
    rho = l5 * c5 + l6 * c56
    rho_d = -l5 * s5 * th5_d - l6 * s56 * th56_d
    rho_dd = -l5 * (c5 * th5_d**2 + s5 * th5_dd) - l6 * (c56 * th56_d**2 + s56 * th56_dd)
    c, s = np.cos(phi), np.sin(phi)
    radial = rho_dd - rho * phi_d**2
    tangential = 2 * rho_d * phi_d + rho * phi_dd
    return np.stack(
        (
            qdd[..., 0] + c * radial - s * tangential,
            qdd[..., 1] + s * radial + c * tangential,
            l5 * (c5 * th5_dd - s5 * th5_d**2) + l6 * (c56 * th56_dd - s56 * th56_d**2),
        ),
        axis=-1,
    )


def scenario_from_state(
    template: Scenario,
    q: np.ndarray,
    waypoints: np.ndarray,
    times: np.ndarray | None = None,
    qd: np.ndarray | None = None,
    duration: float | None = None,
    qdd: np.ndarray | None = None,
) -> Scenario:
    """A scenario that starts at robot state ``q`` (6,), rates ``qd`` and accelerations
    ``qdd`` (6,) (both default at rest: zeros).

    The path is ``waypoints`` (K, 3), with the current end-effector position prefixed when it
    is more than JOIN_TOLERANCE from the first waypoint (stamps, when given, are then shifted
    so the join takes the time of one average segment). The elbow branch is the current one.
    In motion the start state carries the heading's and shoulder's rates and accelerations,
    and the scenario the end-effector velocity and acceleration, so the new plan continues
    the running one in ``q``, ``qd`` and ``qdd``.
    """
    q = np.asarray(q, dtype=float)
    qd = np.zeros(6) if qd is None else np.asarray(qd, dtype=float)
    qdd = np.zeros(6) if qdd is None else np.asarray(qdd, dtype=float)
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
    moving = bool(np.any(np.abs(qd) > 1e-9) or np.any(np.abs(qdd) > 1e-9))
    start = StartState(
        x=float(q[0]),
        y=float(q[1]),
        heading=float(q[2]),
        elbow="up" if q[5] <= 0 else "down",
        heading_rate=float(qd[2]) if moving else 0.0,
        shoulder_rate=float(qd[4]) if moving else 0.0,
        heading_acceleration=float(qdd[2]) if moving else 0.0,
        shoulder_acceleration=float(qdd[4]) if moving else 0.0,
    )
    robot = template.robot
    rest = (0.0, 0.0, 0.0)
    velocity = tuple(ee_velocity(robot, q, qd).tolist()) if moving else rest
    acceleration = tuple(ee_acceleration(robot, q, qd, qdd).tolist()) if moving else rest
    return template.with_changes(
        waypoints=points,
        times=times,
        duration=template.duration if duration is None else duration,
        start=start,
        start_ee_velocity=velocity,
        start_ee_acceleration=acceleration,
    )
