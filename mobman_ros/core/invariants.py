"""What every published plan must satisfy, at every sample (MODEL.md, "What every published
plan must satisfy").

:func:`plan_violations` returns one line per broken invariant (empty when the plan is
good); the planner publishes only plans with none, and the tests check the same function.
Each line says which quantity, where (time) and by how much.

Derivatives: ``qd`` and ``qdd`` must be the true derivatives of the plan's motion. Given the
motion itself (``resample``: times -> q, qd, qdd, e.g. the planning problem's sampler), the
plan's rows must be the motion's at the plan's times, and the motion's rates must agree with
central differences of its positions on a resampling at ``output_dt / RESAMPLE_FACTOR``
(where a difference can tell: its error is second order in that spacing at a knot of the
C4 path; at a *join knot*, where the path is continuous only to its acceleration and its
jerk steps, a central difference is first order, so the differences there are taken on
each side of it, never across: :func:`piecewise_gradient`), and the samples must resolve
the motion: their quintic interpolation (eqs 29-39 per interval, what a follower such as
the fake robot executes) keeps ``qd`` and ``qdd`` within
RESOLUTION_FRACTION of their peak on that resampling (our addition to MODEL.md: a motion that
wiggles between samples is exact but cannot be executed from them). Without the motion (a
plan read from a file), the rows are checked by integral
forms at the plan's own spacing: the increments of ``q`` against the Hermite-corrected
trapezoid of ``qd`` and ``qdd``, and those of ``qd`` against Simpson's rule over ``qdd``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mobman_ros.core.dynamics import actuator_torques
from mobman_ros.core.geometry import ObstacleSet
from mobman_ros.core.kinematics import ee_velocity, forward_kinematics
from mobman_ros.core.plan import Plan
from mobman_ros.core.robot import ACTUATOR_NAMES, RobotParams
from mobman_ros.core.trajectories import interpolate_quintic, sample_times

# The motion of a plan: sample times (S,) -> q, qd, qdd, each (S, 6).
Resample = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]

EE_TOLERANCE = 1e-3  # m, FK(q) against ee_ref
SLIP_FRACTION = 1e-3  # lateral speed as a fraction of the peak platform speed
REST_TOLERANCE = 1e-9  # qd at both ends
# Derivative checks: |error| <= DERIVATIVE_FRACTION x (peak |rate| + DERIVATIVE_FLOOR).
DERIVATIVE_FRACTION = 0.02
DERIVATIVE_FLOOR = 1e-3
RESAMPLE_FACTOR = 10  # the resampling spacing is output_dt / RESAMPLE_FACTOR
# The plan's rows against the motion resampled at the plan's own times, as a fraction of
# (peak + DERIVATIVE_FLOOR); the platform is stepped from sample to sample, so a finer
# resampling moves it by a second-order amount.
SAME_MOTION_FRACTION = 1e-3
# The plan's quintic interpolation of qd, qdd against the motion between samples: x (peak +
# floor); the line's wording, which the planner recognises.
RESOLUTION_FRACTION = 0.05
RESOLUTION_AGAINST = "the motion between samples (the samples do not resolve it)"
TORQUE_TOLERANCE = 1e-6  # N m, tau against inverse dynamics of the same row
BOUND_TOLERANCE = 1e-9  # rad or N m beyond a bound that still counts as on it
HANDOVER_TOLERANCE = 1e-6  # qd, qdd at the start against the running plan's: x (1 + |value|)


def lateral_speed(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Sideways speed of P, ``-xd sin(theta3) + yd cos(theta3)`` (eq 46), m/s, per sample."""
    return -qd[..., 0] * np.sin(q[..., 2]) + qd[..., 1] * np.cos(q[..., 2])


def plan_violations(
    plan: Plan,
    robot: RobotParams,
    start: np.ndarray | None = None,
    obstacles: ObstacleSet | None = None,
    start_ee_velocity: np.ndarray | None = None,
    resample: Resample | None = None,
    start_rates: tuple[np.ndarray, np.ndarray] | None = None,
    stop_early: bool = False,
    join_knots: tuple[float, ...] = (),
) -> list[str]:
    """Every MODEL.md invariant that ``plan`` breaks, as readable lines.

    start: (6,) the start state the plan must begin at (None: not checked); obstacles: the
    polygons the footprint must not touch (None: taken from the plan file);
    start_ee_velocity: (3,) for a plan handed over in motion, the end-effector velocity it
    must start with (m/s) instead of starting at rest; resample: the plan's motion (see the
    module docstring; None: integral forms at the plan's spacing); start_rates: ``(qd, qdd)``
    (6,) each, the running plan's rates at a handover, which the plan must start with;
    stop_early: skip the resampled derivative checks (the costly ones) when another invariant
    is already broken (a publication gate needs one reason, not all); join_knots: times (s)
    where the motion's jerk may step (the end of the general method's join), which the
    central differences do not straddle (module docstring).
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
    problems += _start_and_end(plan, robot, start_ee_velocity, start_rates)
    ee_error = np.linalg.norm(forward_kinematics(robot, q) - plan.ee_ref, axis=-1)
    if ee_error.max() > EE_TOLERANCE:
        k = int(ee_error.argmax())
        problems.append(f"FK(q) is {ee_error[k] * 1e3:.3f} mm from ee_ref at t = {t[k]:.3f} s")
    slip = np.abs(lateral_speed(q, qd))
    peak_speed = np.max(np.hypot(qd[:, 0], qd[:, 1]))
    if slip.max() > SLIP_FRACTION * peak_speed + 1e-12:
        k = int(slip.argmax())
        problems.append(f"lateral speed {slip[k]:.2e} m/s at t = {t[k]:.3f} s (platform slips)")
    problems += bound_violations(plan, robot)
    obstacles = obstacles if obstacles is not None else ObstacleSet(plan.obstacles)
    hits = obstacles.collides(q[:, :2], q[:, 2], robot.platform_length, robot.platform_width)
    if np.any(hits):
        problems.append(f"the footprint touches an obstacle at t = {t[int(np.argmax(hits))]:.3f} s")
    expected = actuator_torques(robot, q, qd, qdd)
    if np.max(np.abs(expected - tau)) > TORQUE_TOLERANCE:
        problems.append("tau is not the inverse dynamics of q, qd, qdd")
    if resample is None:
        problems += _integral_derivatives(plan)
    elif not (stop_early and problems):
        problems += _resampled_derivatives(plan, resample, join_knots)
    return problems


def bound_violations(plan: Plan, robot: RobotParams) -> list[str]:
    """Joint bounds (eq 16) and torque bounds (eq 19), hard: one line per broken bound,
    with the worst sample's time and the excess."""
    problems = []
    t = plan.t
    for i, name in enumerate(plan.joint_names[3:]):
        lo, hi = robot.arm_joint_limits[i]
        value = plan.q[:, 3 + i]
        excess = np.maximum(lo - value, value - hi)
        k = int(np.argmax(excess))
        if excess[k] > BOUND_TOLERANCE:
            problems.append(
                f"{name} leaves its bounds [{lo:.3f}, {hi:.3f}] at t = {t[k]:.3f} s: "
                f"{value[k]:.4f} rad, {excess[k]:.4f} rad beyond"
            )
    limits = np.asarray(robot.torque_limits)
    excess = np.abs(plan.tau) - limits
    for j, name in enumerate(ACTUATOR_NAMES):
        k = int(np.argmax(excess[:, j]))
        if excess[k, j] > BOUND_TOLERANCE:
            problems.append(
                f"tau[{name}] reaches {plan.tau[k, j]:.3f} N m at t = {t[k]:.3f} s, beyond its "
                f"bound {limits[j]:.3f} N m by {excess[k, j]:.3f} N m"
            )
    return problems


def _start_and_end(
    plan: Plan,
    robot: RobotParams,
    start_ee_velocity: np.ndarray | None,
    start_rates: tuple[np.ndarray, np.ndarray] | None,
) -> list[str]:
    """At rest at the end; at the start at rest, or the handover's velocity and rates."""
    problems = []
    q, qd, qdd = plan.q, plan.qd, plan.qdd
    rests = [("end", qd[-1])]
    moving_ee = start_ee_velocity is not None and np.any(start_ee_velocity)
    if start_rates is not None:
        for name, row, expected in (("qd", qd[0], start_rates[0]), ("qdd", qdd[0], start_rates[1])):
            expected = np.asarray(expected, float)
            step = np.abs(row - expected)
            j = int(np.argmax(step / (1.0 + np.abs(expected))))
            if step[j] > HANDOVER_TOLERANCE * (1.0 + abs(expected[j])):
                problems.append(
                    f"{name}[{plan.joint_names[j]}] steps by {step[j]:.3g} at the handover "
                    f"(start {row[j]:.6g}, running plan {expected[j]:.6g})"
                )
    elif not moving_ee:
        rests.insert(0, ("start", qd[0]))
    if moving_ee:
        moving = ee_velocity(robot, q[0], qd[0])
        if np.max(np.abs(moving - start_ee_velocity)) > 1e-6:
            problems.append(
                f"start end-effector velocity {moving.round(6).tolist()} is not the handover's "
                f"{np.round(start_ee_velocity, 6).tolist()}"
            )
    for end, row in rests:
        if np.max(np.abs(row)) > REST_TOLERANCE:
            problems.append(f"qd at the {end} is not zero: {row.round(9).tolist()}")
    return problems


def _scale(rate: np.ndarray) -> np.ndarray:
    return np.max(np.abs(rate), axis=0) + DERIVATIVE_FLOOR


def _worst(
    plan: Plan, name: str, error: np.ndarray, times: np.ndarray, against: str, limit: float
) -> list[str]:
    """One line for the worst (sample, joint) of a relative ``error`` (S, 6) over ``limit``."""
    if error.size == 0 or error.max() <= limit:
        return []
    k, joint = np.unravel_index(error.argmax(), error.shape)
    return [
        f"{name}[{plan.joint_names[joint]}] disagrees with {against} by {error[k, joint]:.1%} "
        f"of its peak at t = {times[k]:.3f} s"
    ]


def piecewise_gradient(
    value: np.ndarray, times: np.ndarray, knots: tuple[float, ...] = ()
) -> tuple[np.ndarray, np.ndarray]:
    """Second-order differences of ``value`` (S, ...) over ``times`` (S,) that never straddle a
    knot: central inside each piece between knots, one-sided at a piece's ends.

    Returns ``(before, after)``, equal except at a sample within 1e-9 s of a knot, which
    ends the piece before the knot (``before``: its backward difference) and starts the
    one after it (``after``: its forward difference). A knot with fewer than 3 samples on
    either side is not cut at.
    """
    cuts = []
    for knot in sorted(float(k) for k in knots):
        last = int(np.searchsorted(times, knot + 1e-9, side="right")) - 1
        on = last >= 0 and abs(times[last] - knot) <= 1e-9
        first = last if on else last + 1
        if last >= 2 and times.size - first >= 3 and (not cuts or first >= cuts[-1][0] + 2):
            cuts.append((last, first))
    before, after = np.empty(value.shape), np.empty(value.shape)
    start, shared = 0, False
    for last, first in [*cuts, (times.size - 1, times.size)]:
        piece = slice(start, last + 1)
        g = np.gradient(value[piece], times[piece], axis=0, edge_order=2)
        after[piece] = g
        skip = 1 if shared else 0  # a sample on the knot keeps the piece before's difference
        before[start + skip : last + 1] = g[skip:]
        shared, start = first == last, first
    return before, after


def _resampled_derivatives(
    plan: Plan, resample: Resample, join_knots: tuple[float, ...] = ()
) -> list[str]:
    """The plan's rows are the motion's, and the motion's rates are its true derivatives."""
    t = plan.t
    rows = {"q": plan.q, "qd": plan.qd, "qdd": plan.qdd}
    again = dict(zip(rows, resample(t), strict=True))
    problems = []
    for name, row in rows.items():
        error = np.abs(row - again[name]) / _scale(again[name])
        against = "the plan's motion resampled at the same times"
        problems += _worst(plan, name, error, t, against, SAME_MOTION_FRACTION)
    spacing = float(np.median(np.diff(t)))
    fine = sample_times(float(t[-1]), spacing / RESAMPLE_FACTOR)
    q, qd, qdd = resample(fine)
    milliseconds = spacing / RESAMPLE_FACTOR * 1e3
    for name, value, rate in (("qd", q, qd), ("qdd", qd, qdd)):
        before, after = piecewise_gradient(value, fine, join_knots)
        departure = np.maximum(np.abs(before - rate), np.abs(after - rate))
        error = (departure / _scale(rate))[1:-1]
        against = f"the derivative of the motion (central differences at {milliseconds:.3g} ms)"
        problems += _worst(plan, name, error, fine[1:-1], against, DERIVATIVE_FRACTION)
    # rates only: positions differ between grids by the platform's second-order stepping,
    # which the FK check bounds; a rate's peak is a scale free of the frame's origin
    _, between_qd, between_qdd = interpolate_quintic(t, plan.q, plan.qd, plan.qdd, fine)
    for name, value, motion in (("qd", between_qd, qd), ("qdd", between_qdd, qdd)):
        error = np.abs(value - motion) / _scale(motion)
        problems += _worst(plan, name, error, fine, RESOLUTION_AGAINST, RESOLUTION_FRACTION)
    return problems


def _integral_derivatives(plan: Plan) -> list[str]:
    """Rows checked by integral forms at the plan's spacing (no motion to resample)."""
    t, q, qd, qdd = plan.t, plan.q, plan.qd, plan.qdd
    h = np.diff(t)[:, None]
    predicted = h / 2 * (qd[1:] + qd[:-1]) + h**2 / 12 * (qdd[:-1] - qdd[1:])
    step_error = np.abs(np.diff(q, axis=0) - predicted) / h / _scale(qd)
    # a sample's error: the smaller of its two steps' (a wrong row spoils both of them)
    inner = np.minimum(step_error[:-1], step_error[1:])
    q_error = np.vstack((step_error[:1], inner, step_error[-1:]))
    against = "the increments of q (corrected trapezoid)"
    problems = _worst(plan, "qd", q_error, t, against, DERIVATIVE_FRACTION)
    span = (t[2:] - t[:-2])[:, None]
    simpson = span / 6 * (qdd[:-2] + 4 * qdd[1:-1] + qdd[2:])
    qd_error = np.abs(qd[2:] - qd[:-2] - simpson) / span / _scale(qdd)
    problems += _worst(
        plan, "qdd", qd_error, t[1:-1], "the increments of qd (Simpson)", DERIVATIVE_FRACTION
    )
    return problems
