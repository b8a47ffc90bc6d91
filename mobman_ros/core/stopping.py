"""A stop plan: the running plan re-timed along its own path down to rest.

The running plan's samples ``t, q, qd, qdd`` define its motion ``Q(s)`` as a function of its
own time ``s`` (the quintic Hermite interpolant of the samples, as the fake robot and the plan
file read it: :func:`mobman_ros.core.trajectories.interpolate_quintic`). A stop started at
plan time ``t0`` follows the same geometric path with a new time law ``s(tau)``,
``tau`` the stop plan's own time from 0:

    s(0) = t0,  sdot(0) = 1,  sddot(0) = 0          (q, qd, qdd continuous at the switch)
    sdot(tau) = 1 - 3 u^2 + 2 u^3,  u = tau / D      (a cubic decay over the duration D)
    sdot(D) = 0, sddot(D) = 0                        (at rest, with zero acceleration)

so ``s(D) = t0 + D / 2``, and the whole-body motion is ``q = Q(s)``, ``qd = Q'(s) sdot``,
``qdd = Q''(s) sdot^2 + Q'(s) sddot``. Re-timing keeps the nonholonomic constraint (the
lateral speed is the running plan's times ``sdot``) and the end effector on its path. Joint
bounds hold because the positions are the running plan's. The shortest D whose actuator
torques (inverse dynamics, eqs 3-14 and 7-9) stay within ``torque_fraction`` of the torque
bounds at every point of a fine grid is found by a vectorised search over candidate
durations, then a finer batch between the two that bracket it. When the running plan
reaches its own end (at rest) sooner than any such stop, the stop is the rest of the
running plan (``s = t0 + tau``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mobman_ros.core.dynamics import actuator_torques
from mobman_ros.core.kinematics import forward_kinematics, manipulability
from mobman_ros.core.plan import Plan
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.trajectories import interpolate_quintic, sample_times

# Points of the fine grid on which every candidate duration's torques are checked.
CHECK_POINTS = 64
# Candidate durations of the first, vectorised search (geometric between the bounds, about
# 12 % apart), and of the refinement between the last infeasible and the first feasible one
# (about 0.4 % apart).
CANDIDATES = 48
REFINEMENT = 30
# A re-timed stop is sampled at least this many times (finer than output_dt when short).
STOP_SAMPLES = 20
# Shortest stop considered, s (below it the samples cannot describe the motion).
MIN_DURATION = 0.05


@dataclass(frozen=True)
class StopPlan:
    """A stop: the plan (its own time from 0), when and where it rests.

    plan: the re-timed motion sampled every ``output_dt`` (last sample at rest);
    start_time: t0, the running plan's time where the stop starts (s);
    path_time_at_rest: the running plan's time whose pose the robot rests at (s);
    duration: stop plan duration D (s); rest_pose: (6,) q at rest; peak_torque_ratio: the
    largest |tau| / bound on the check grid; retimed: False when the stop is the rest of the
    running plan (it reaches its own end first).
    """

    plan: Plan
    start_time: float
    path_time_at_rest: float
    duration: float
    rest_pose: np.ndarray
    peak_torque_ratio: float
    retimed: bool


def stop_time_law(duration: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
    """``s - t0, sdot, sddot`` of the cubic decay at stop times ``tau`` for durations D.

    duration: (...) D, s; tau: broadcasting with it, s (clamped to [0, D]). Returns three
    arrays of the broadcast shape: path-time advance (s), rate (1), its derivative (1/s).
    """
    duration = np.asarray(duration, float)
    u = np.clip(np.asarray(tau, float) / duration, 0.0, 1.0)
    advance = duration * (u - u**3 + 0.5 * u**4)
    rate = 1.0 - 3.0 * u**2 + 2.0 * u**3
    accel = (-6.0 * u + 6.0 * u**2) / duration
    return advance, rate, accel


def _retimed(
    plan: Plan, t0: float, advance: np.ndarray, rate: np.ndarray, accel: np.ndarray
) -> tuple[np.ndarray, ...]:
    """q, qd, qdd (..., 6) of the running plan re-timed by ``s = t0 + advance``."""
    shape = np.shape(advance)
    s = (t0 + np.asarray(advance)).reshape(-1)
    q, q_s, q_ss = interpolate_quintic(plan.t, plan.q, plan.qd, plan.qdd, s)
    r = np.asarray(rate).reshape(-1, 1)
    a = np.asarray(accel).reshape(-1, 1)
    qd = q_s * r
    qdd = q_ss * r * r + q_s * a
    return q.reshape(shape + (6,)), qd.reshape(shape + (6,)), qdd.reshape(shape + (6,))


def _torque_ratio(plan: Plan, robot: RobotParams, t0: float, durations: np.ndarray) -> np.ndarray:
    """Largest |tau| / bound (C,) over a fine grid of each candidate duration (C,)."""
    u = np.linspace(0.0, 1.0, CHECK_POINTS)
    tau = durations[:, None] * u[None, :]
    advance, rate, accel = stop_time_law(durations[:, None], tau)
    q, qd, qdd = _retimed(plan, t0, advance, rate, accel)
    torque = actuator_torques(robot, q, qd, qdd)
    return np.max(np.abs(torque) / np.asarray(robot.torque_limits), axis=(-2, -1))


def shortest_stop_duration(
    plan: Plan, robot: RobotParams, t0: float, torque_fraction: float = 1.0
) -> tuple[float, float] | None:
    """The shortest cubic-decay duration D (s) within ``torque_fraction`` of the torque bounds
    from plan time ``t0``, and its peak ratio; None when no D up to ``2 (T - t0)`` (the stop
    would pass the plan's end) is within them."""
    longest = 2.0 * (plan.duration - t0)
    if longest <= MIN_DURATION:
        return None
    candidates = np.geomspace(MIN_DURATION, longest, CANDIDATES)
    ratio = _torque_ratio(plan, robot, t0, candidates)
    ok = ratio <= torque_fraction
    if not ok.any():
        return None
    k = int(np.argmax(ok))  # the shortest feasible candidate
    if k == 0:
        return float(candidates[0]), float(ratio[0])
    # refine between the last infeasible and the first feasible candidate, in one batch
    fine = np.linspace(candidates[k - 1], candidates[k], REFINEMENT + 2)[1:]
    fine_ratio = _torque_ratio(plan, robot, t0, fine)
    j = int(np.argmax(fine_ratio <= torque_fraction))
    return float(fine[j]), float(fine_ratio[j])


def stop_plan(
    plan: Plan,
    robot: RobotParams,
    t0: float,
    output_dt: float,
    torque_fraction: float = 1.0,
) -> StopPlan:
    """The stop of ``plan`` started at its time ``t0`` (s, clamped to the plan), sampled every
    ``output_dt`` (s; finer for a short stop: at least STOP_SAMPLES intervals). Its
    ``metrics`` say ``kind: stop``; its torques are the inverse dynamics of its samples;
    ``ee_ref`` is the running plan's ``ee_ref`` at ``s`` (linear between its samples)."""
    t0 = float(np.clip(t0, plan.t[0], plan.duration))
    found = shortest_stop_duration(plan, robot, t0, torque_fraction)
    remaining = plan.duration - t0
    if found is None or found[0] / 2.0 >= remaining or remaining <= MIN_DURATION:
        # the running plan comes to rest at its own end first: follow it there
        duration = max(remaining, output_dt)
        times = sample_times(duration, output_dt)
        advance = np.minimum(times, remaining)
        rate = np.where(times < remaining, 1.0, 0.0)
        q, qd, qdd = _retimed(plan, t0, advance, rate, np.zeros_like(times))
        qd[-1] = 0.0
        qdd[-1] = 0.0
        retimed, rest_time = False, plan.duration
    else:
        duration = found[0]
        # at least STOP_SAMPLES intervals, so the samples describe the decay
        times = sample_times(duration, max(min(output_dt, duration / STOP_SAMPLES), 1e-3))
        advance, rate, accel = stop_time_law(duration, times)
        q, qd, qdd = _retimed(plan, t0, advance, rate, accel)
        qd[-1], qdd[-1] = 0.0, 0.0  # exactly at rest (the law gives 0 up to rounding)
        retimed, rest_time = True, t0 + duration / 2.0
    tau = actuator_torques(robot, q, qd, qdd)
    peak = float(np.max(np.abs(tau) / np.asarray(robot.torque_limits)))
    s = t0 + advance
    ee_ref = np.stack([np.interp(s, plan.t, plan.ee_ref[:, j]) for j in range(3)], -1)
    metrics = {
        "kind": "stop",
        "stop_start_time": t0,
        "path_time_at_rest": rest_time,
        "retimed": retimed,
        "peak_torque_ratio": peak,
        "torque_fraction": torque_fraction,
        "total_torque": float(np.trapezoid(np.einsum("sk,sk->s", tau, tau), times)),
        "manipulability_sum": float("nan"),
        "cost": float("nan"),
        "feasible": True,
    }
    out = Plan(
        t=times,
        q=q,
        qd=qd,
        qdd=qdd,
        tau=tau,
        ee_ref=ee_ref,
        manipulability=manipulability(robot, q),
        metrics=metrics,
        robot=robot.to_dict(),
        obstacles=list(plan.obstacles),
    )
    return StopPlan(out, t0, rest_time, float(times[-1]), q[-1].copy(), peak, retimed)


def hold_plan(robot: RobotParams, q: np.ndarray, output_dt: float) -> Plan:
    """A plan at rest at ``q`` (6,) for ``output_dt`` s: what stops a robot not yet moving."""
    times = np.array([0.0, output_dt])
    qs = np.repeat(np.asarray(q, float)[None, :], 2, axis=0)
    zeros = np.zeros_like(qs)
    tau = actuator_torques(robot, qs, zeros, zeros)
    return Plan(
        t=times,
        q=qs,
        qd=zeros,
        qdd=zeros.copy(),
        tau=tau,
        ee_ref=forward_kinematics(robot, qs),
        manipulability=manipulability(robot, qs),
        metrics={"kind": "stop", "retimed": False, "total_torque": 0.0, "feasible": True},
        robot=robot.to_dict(),
    )
