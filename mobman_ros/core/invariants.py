"""What every published plan must satisfy, at every sample (end of MODEL.md).

:func:`plan_violations` returns one line per broken invariant (empty when the plan is
good); the planner publishes only plans with none, and the tests check the same function.
"""

from __future__ import annotations

import numpy as np

from mobman_ros.core.dynamics import actuator_torques
from mobman_ros.core.geometry import ObstacleSet
from mobman_ros.core.kinematics import ee_velocity, forward_kinematics
from mobman_ros.core.plan import Plan
from mobman_ros.core.robot import RobotParams

EE_TOLERANCE = 1e-3  # m, FK(q) against ee_ref
SLIP_FRACTION = 1e-3  # lateral speed as a fraction of the peak platform speed
REST_TOLERANCE = 1e-9  # qd at both ends
# qd, qdd against central differences of q, qd: |error| <= this x (peak |rate| + 1e-3).
DERIVATIVE_FRACTION = 0.02
TORQUE_TOLERANCE = 1e-6  # N m, tau against inverse dynamics of the same row


def lateral_speed(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Sideways speed of P, ``-xd sin(theta3) + yd cos(theta3)`` (eq 46), m/s, per sample."""
    return -qd[..., 0] * np.sin(q[..., 2]) + qd[..., 1] * np.cos(q[..., 2])


def plan_violations(
    plan: Plan,
    robot: RobotParams,
    start: np.ndarray | None = None,
    obstacles: ObstacleSet | None = None,
    start_ee_velocity: np.ndarray | None = None,
) -> list[str]:
    """Every MODEL.md invariant that ``plan`` breaks, as readable lines.

    start: (6,) the start state the plan must begin at (None: not checked); obstacles: the
    polygons the footprint must not touch (None: taken from the plan file);
    start_ee_velocity: (3,) for a plan handed over in motion, the end-effector velocity it
    must start with (m/s) instead of starting at rest.
    """
    problems: list[str] = []
    t, q, qd, qdd, tau = plan.t, plan.q, plan.qd, plan.qdd, plan.tau
    arrays = {"t": t, "q": q, "qd": qd, "qdd": qdd, "tau": tau, "ee_ref": plan.ee_ref}
    for name, array in arrays.items():
        if not np.all(np.isfinite(array)):
            problems.append(f"{name} has non-finite values")
    if problems:
        return problems
    if t[0] != 0.0 or np.any(np.diff(t) <= 0):
        problems.append("t must start at 0 and increase strictly")
    if start is not None and np.max(np.abs(q[0] - start)) > 1e-9:
        problems.append(
            f"q[0] {q[0].round(6).tolist()} is not the start {np.round(start, 6).tolist()}"
        )
    rests = [("end", qd[-1])]
    if start_ee_velocity is None or not np.any(start_ee_velocity):
        rests.insert(0, ("start", qd[0]))
    else:
        moving = ee_velocity(robot, q[0], qd[0])
        if np.max(np.abs(moving - start_ee_velocity)) > 1e-6:
            problems.append(
                f"start end-effector velocity {moving.round(6).tolist()} is not the handover's "
                f"{np.round(start_ee_velocity, 6).tolist()}"
            )
    for end, row in rests:
        if np.max(np.abs(row)) > REST_TOLERANCE:
            problems.append(f"qd at the {end} is not zero: {row.round(9).tolist()}")
    ee_error = np.linalg.norm(forward_kinematics(robot, q) - plan.ee_ref, axis=-1)
    if ee_error.max() > EE_TOLERANCE:
        k = int(ee_error.argmax())
        problems.append(f"FK(q) is {ee_error[k] * 1e3:.3f} mm from ee_ref at t = {t[k]:.3f} s")
    slip = np.abs(lateral_speed(q, qd))
    peak_speed = np.max(np.hypot(qd[:, 0], qd[:, 1]))
    if slip.max() > SLIP_FRACTION * peak_speed + 1e-12:
        k = int(slip.argmax())
        problems.append(f"lateral speed {slip[k]:.2e} m/s at t = {t[k]:.3f} s (platform slips)")
    for name, value, rate in (("qd", q, qd), ("qdd", qd, qdd)):
        numeric = np.gradient(value, t, axis=0, edge_order=2)
        scale = np.max(np.abs(rate), axis=0) + 1e-3
        error = np.abs(numeric - rate)[1:-1] / scale
        if error.max() > DERIVATIVE_FRACTION:
            k, joint = np.unravel_index(error.argmax(), error.shape)
            problems.append(
                f"{name}[{plan.joint_names[joint]}] disagrees with the numerical derivative by "
                f"{error[k, joint]:.1%} of its peak at t = {t[k + 1]:.3f} s"
            )
    limits = robot.arm_joint_limits
    for i, name in enumerate(plan.joint_names[3:]):
        lo, hi = limits[i]
        if np.any(q[:, 3 + i] < lo) or np.any(q[:, 3 + i] > hi):
            problems.append(f"{name} leaves its bounds [{lo:.3f}, {hi:.3f}]")
    obstacles = obstacles if obstacles is not None else ObstacleSet(plan.obstacles)
    hits = obstacles.collides(q[:, :2], q[:, 2], robot.platform_length, robot.platform_width)
    if np.any(hits):
        problems.append(f"the footprint touches an obstacle at t = {t[int(np.argmax(hits))]:.3f} s")
    expected = actuator_torques(robot, q, qd, qdd)
    if np.max(np.abs(expected - tau)) > TORQUE_TOLERANCE:
        problems.append("tau is not the inverse dynamics of q, qd, qdd")
    return problems
