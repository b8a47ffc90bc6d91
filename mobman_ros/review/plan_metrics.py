"""A recorded plan's figures computed from its samples, to set beside the planner's own.

``total_torque = integral(tau^T tau dt)`` (eq 21's torque term, trapezoid over the published
samples; tau from the trajectories' effort); the manipulability ``w = |l5 l6 sin(theta6)
rho|`` (eq 20) per sample, its time mean, and its sum over the N via-points
``t_j = j T / (N - 1)``. The planner's figures are over the via-points (MODEL.md), so the two
agree to sampling accuracy. Robot geometry is the caller's ``RobotParams`` (the bag does not
carry it).
"""

from __future__ import annotations

import numpy as np

from mobman_ros.core.kinematics import manipulability_of
from mobman_ros.core.robot import RobotParams
from mobman_ros.review.plans import RecordedPlan


def planned_torques(plan: RecordedPlan) -> tuple[np.ndarray, np.ndarray] | None:
    """t (S,) and actuator torques (S, 5) ``[right, left, theta4, theta5, theta6]`` (N m),
    or None unless arm and wheel trajectories share their time grid."""
    a, w = plan.arm, plan.wheels
    if a is None or w is None or a.t.shape != w.t.shape or np.max(np.abs(a.t - w.t)) > 1e-6:
        return None
    return a.t, np.hstack((w.effort, a.effort))


def total_torque(plan: RecordedPlan) -> float | None:
    """``integral(tau^T tau dt)`` over the samples (trapezoid) [N^2 m^2 s], or None."""
    torques = planned_torques(plan)
    if torques is None:
        return None
    t, tau = torques
    return float(np.trapezoid(np.einsum("sk,sk->s", tau, tau), t))


def planned_manipulability(
    plan: RecordedPlan, robot: RobotParams
) -> tuple[np.ndarray, np.ndarray] | None:
    """t (S,) and w (S,) of the arm samples (eq 20), or None without the arm."""
    if plan.arm is None:
        return None
    pos = plan.arm.positions
    return plan.arm.t, manipulability_of(robot, pos[:, 1], pos[:, 2])


def mean_manipulability(plan: RecordedPlan, robot: RobotParams) -> float | None:
    """Time mean of w over the plan, ``integral(w dt) / T``."""
    samples = planned_manipulability(plan, robot)
    if samples is None or samples[0][-1] <= 0:
        return None
    t, w = samples
    return float(np.trapezoid(w, t) / (t[-1] - t[0]))


def via_point_manipulability(
    plan: RecordedPlan, robot: RobotParams, via_points: int
) -> float | None:
    """Sum of w at the N via-points ``t_j = j T / (N - 1)`` (arm interpolated)."""
    if plan.arm is None or via_points < 2:
        return None
    times = np.linspace(0.0, plan.arm.duration, via_points)
    pos = plan.reference_at(times).arm
    return float(np.sum(manipulability_of(robot, pos[:, 1], pos[:, 2])))
