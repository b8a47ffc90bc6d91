"""The paper method's evaluation (``PlanningProblem.evaluate`` for eq 40's genes), one
individual at a time: the via-point pass with eq-41 regeneration (``via_pass``), the rates
at the via-points, the actuator torques and the cost of eq 21.
"""

from __future__ import annotations

import math

import numpy as np

from mobman_ros.core.inverse_kinematics import (
    MIN_ALONG_HEADING_COSINE,
    MIN_FOREARM_COSINE,
    MIN_REACH,
)
from mobman_ros.core.kernels.common import draw_multiples, individual_key, wrap
from mobman_ros.core.kernels.constants import Constants
from mobman_ros.core.kernels.dynamics import state_torques
from mobman_ros.core.kernels.footprint import footprint_hits
from mobman_ros.core.kernels.jit import jit
from mobman_ros.core.kernels.state import body_state, forearm_angle


# --- one via-point (via_pass._via_point) ------------------------------------------------
@jit(inline=True)
def _via_point(
    k: Constants, edges: np.ndarray, j: int, px: float, py: float, previous_heading: float,
    heading: float, shoulder: float,
) -> tuple[float, float, bool]:  # fmt: skip
    """Platform position at via-point j and whether every check passes.

    Eq 45 for the elbow on the start branch, bounds of shoulder and elbow, the reach rho,
    the step along the mean heading to distance rho (advance_platform), the arm yaw's bound
    and its angle to the heading, then the footprint against the obstacles (edges is
    ``k.obstacles.edges``, taken out once by the caller). Returns (x, y, ok); (x, y) is
    meaningful only when ok.
    """
    ex, ey, ez = k.ee_pos[j, 0], k.ee_pos[j, 1], k.ee_pos[j, 2]
    sine = (ez - k.l4 - k.l5 * math.sin(shoulder)) / k.l6
    if not abs(sine) <= 1.0:  # eq 45 reachable
        return px, py, False
    cosine = k.branch * math.sqrt(1.0 - min(sine * sine, 1.0))
    if not abs(cosine) >= MIN_FOREARM_COSINE:
        return px, py, False
    forearm = math.asin(min(max(sine, -1.0), 1.0))
    if k.branch < 0:
        forearm = math.pi - forearm
    elbow = forearm - shoulder
    if not (k.bounds[1, 0] <= shoulder <= k.bounds[1, 1]):
        return px, py, False
    if not (k.bounds[2, 0] <= elbow <= k.bounds[2, 1]):
        return px, py, False
    rho = k.l5 * math.cos(shoulder) + k.l6 * cosine
    if not rho >= MIN_REACH:
        return px, py, False
    # advance_platform: |P + d u - E| = rho, root of smallest magnitude (stable form)
    mid = 0.5 * (previous_heading + heading)
    ux, uy = math.cos(mid), math.sin(mid)
    ox, oy = px - ex, py - ey
    b = ux * ox + uy * oy
    c = ox * ox + oy * oy - rho * rho
    disc = b * b - c
    if not disc >= 0.0:
        return px, py, False
    root = math.sqrt(disc)
    big = -(b + (root if b >= 0.0 else -root))
    step = c / big if big != 0.0 else 0.0
    nx, ny = px + step * ux, py + step * uy
    yaw = wrap(math.atan2(ey - ny, ex - nx) - heading)
    if not (k.bounds[0, 0] <= yaw <= k.bounds[0, 1]):
        return nx, ny, False
    if not abs(math.cos(yaw)) >= MIN_ALONG_HEADING_COSINE:
        return nx, ny, False
    half_length, half_width = k.half_length + k.margin, k.half_width + k.margin
    hit = footprint_hits(nx, ny, heading, half_length, half_width, edges, k.obstacles.scale)
    return nx, ny, not hit


@jit
def _quintic(
    start: float, goal: float, tf: float, acc0: float, accf: float, v0: float, out: np.ndarray
) -> None:
    """trajectories.quintic_coefficients (eqs 34-39) with zero goal velocity, into out (6,)."""
    vf = 0.0
    out[0] = start + 0.0 * (goal + v0 + vf + acc0 + accf)  # eq 34
    out[1] = v0 + 0.0 * out[0]  # eq 35
    out[2] = acc0 / 2.0 + 0.0 * out[0]  # eq 36
    t2, t3, t4, t5 = tf * tf, math.pow(tf, 3.0), math.pow(tf, 4.0), math.pow(tf, 5.0)
    out[3] = (20 * goal - 20 * start - (8 * vf + 12 * v0) * tf - (3 * acc0 - accf) * t2) / (
        2 * t3
    )  # eq 37
    out[4] = (30 * start - 30 * goal + (14 * vf + 16 * v0) * tf + (3 * acc0 - 2 * accf) * t2) / (
        2 * t4
    )  # eq 38
    out[5] = (12 * goal - 12 * start - (6 * vf + 6 * v0) * tf - (acc0 - accf) * t2) / (
        2 * t5
    )  # eq 39


@jit
def _encoded_quintics(k: Constants, x: np.ndarray, heading: np.ndarray, shoulder: np.ndarray):
    """Heading and shoulder quintic coefficients (6,) each of one parameter vector x (4,)."""
    _quintic(k.heading_start, k.heading_goal, k.duration, x[0], x[1], k.heading_rate, heading)
    _quintic(k.shoulder_start, k.shoulder_goal, k.duration, x[2], x[3], k.shoulder_rate, shoulder)


@jit
def _quintic_at(c: np.ndarray, t: float) -> tuple[float, float, float]:
    """Eq 29 and its two derivatives at t for coefficients c (6,), as evaluate_quintic."""
    a0, a1, a2, a3, a4, a5 = c[0], c[1], c[2], c[3], c[4], c[5]
    pos = a0 + t * (a1 + t * (a2 + t * (a3 + t * (a4 + t * a5))))
    vel = a1 + t * (2 * a2 + t * (3 * a3 + t * (4 * a4 + t * 5 * a5)))
    acc = 2 * a2 + t * (6 * a3 + t * (12 * a4 + t * 20 * a5))
    return pos, vel, acc


@jit
def _rollout_one(
    k: Constants, heading_coeffs: np.ndarray, shoulder_coeffs: np.ndarray, key: np.uint64,
    heading: np.ndarray, shoulder: np.ndarray, platform: np.ndarray,
) -> tuple[bool, int]:  # fmt: skip
    """via_pass.via_rollout for one individual: fills heading, shoulder (N,), platform (N, 2).

    Via-points in order from the start; an invalid one of a still-valid individual is
    regenerated by eq 41 (attempts in order, the first valid wins). Returns (valid,
    number of regenerated via-points).
    """
    n = k.via_times.shape[0]
    for j in range(n):
        heading[j] = _quintic_at(heading_coeffs, k.via_times[j])[0]
        shoulder[j] = _quintic_at(shoulder_coeffs, k.via_times[j])[0]
    platform[0, 0], platform[0, 1] = k.start_xy[0], k.start_xy[1]
    valid = True
    regenerated = 0
    edges = k.obstacles.edges
    for j in range(1, n):
        px, py = platform[j - 1, 0], platform[j - 1, 1]
        x, y, ok = _via_point(k, edges, j, px, py, heading[j - 1], heading[j], shoulder[j])
        if not ok and valid:
            for attempt in range(k.attempts):
                r_heading, r_shoulder = draw_multiples(key, j, attempt, k.max_multiple)
                new_heading = heading[j - 1] + r_heading * k.heading_step
                new_shoulder = shoulder[j - 1] + r_shoulder * k.shoulder_step
                x, y, ok = _via_point(
                    k, edges, j, px, py, heading[j - 1], new_heading, new_shoulder
                )
                if ok:
                    heading[j], shoulder[j] = new_heading, new_shoulder
                    regenerated += 1
                    break
        valid = valid and ok
        if ok:
            platform[j, 0], platform[j, 1] = x, y
        else:
            platform[j, 0], platform[j, 1] = px, py
    return valid, regenerated


@jit
def via_rollout(
    k: Constants, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """via_pass.via_rollout for a population x (P, 4) (C-contiguous).

    Returns heading (P, N), shoulder (P, N) rad, platform (P, N, 2) m, valid (P,),
    regenerated (P,).
    """
    pop, n = x.shape[0], k.via_times.shape[0]
    heading = np.empty((pop, n))
    shoulder = np.empty((pop, n))
    platform = np.empty((pop, n, 2))
    valid = np.empty(pop, dtype=np.bool_)
    regenerated = np.empty(pop, dtype=np.int64)
    heading_coeffs, shoulder_coeffs = np.empty(6), np.empty(6)
    for i in range(pop):
        _encoded_quintics(k, x[i], heading_coeffs, shoulder_coeffs)
        valid[i], regenerated[i] = _rollout_one(
            k, heading_coeffs, shoulder_coeffs, individual_key(x[i], k.regeneration_seed),
            heading[i], shoulder[i], platform[i],
        )  # fmt: skip
    return heading, shoulder, platform, valid, regenerated


# --- the whole evaluation (PlanningProblem.evaluate) -------------------------------------
@jit
def _cost_one(
    k: Constants, heading_coeffs: np.ndarray, shoulder_coeffs: np.ndarray,
    heading_via: np.ndarray, shoulder_via: np.ndarray, platform: np.ndarray,
) -> tuple[float, bool, bool, float, float]:  # fmt: skip
    """Rates, torques and the cost of eq 21 at the via-points of one individual.

    As problem._motion at the via-times (encoded joints: quintic plus the eq-41 bump of
    each regenerated via-point; elbow from eq 45; platform speed along its heading; yaw
    closing the triangle; actuator torques), then eq 21 by the trapezoid rule. Returns
    (cost, samples_valid, torque_ok, total_torque, manipulability_sum).
    """
    n = k.via_times.shape[0]
    h = k.via_times[1] - k.via_times[0]
    bump_acc = -8.0 / (h * h)  # second derivative of correction_basis at its own knot
    l4, l5, l6, branch = k.l4, k.l5, k.l6, k.branch
    q, qd, qdd, tau = np.empty(6), np.empty(6), np.empty(6), np.empty(5)
    valid = True
    torque_ok = True
    total_torque = 0.0
    deficit = 0.0
    w_sum = 0.0
    previous_effort = 0.0
    previous_deficit = 0.0
    for j in range(n):
        t = k.via_times[j]
        th, th_d, th_dd = _quintic_at(heading_coeffs, t)
        residual = heading_via[j] - th
        th, th_dd = th + residual, th_dd + residual * bump_acc
        th5, th5_d, th5_dd = _quintic_at(shoulder_coeffs, t)
        residual = shoulder_via[j] - th5
        th5, th5_dd = th5 + residual, th5_dd + residual * bump_acc
        # elbow_from_height (eq 45)
        c5, s5, _, _, elbow_ok, forearm, forearm_d, forearm_dd = forearm_angle(
            th5, th5_d, th5_dd, k.ee_pos[j, 2], k.ee_vel[j, 2], k.ee_acc[j, 2], l4, l5, l6,
            branch,
        )  # fmt: skip
        el, el_d, el_dd = forearm - th5, forearm_d - th5_d, forearm_dd - th5_dd
        # reach_profile
        th56, th56_d, th56_dd = th5 + el, th5_d + el_d, th5_dd + el_dd
        c56, s56 = math.cos(th56), math.sin(th56)
        rho = l5 * c5 + l6 * c56
        rho_d = -l5 * s5 * th5_d - l6 * s56 * th56_d
        rho_dd = -l5 * (c5 * (th5_d * th5_d) + s5 * th5_dd) - l6 * (
            c56 * (th56_d * th56_d) + s56 * th56_dd
        )
        # platform_speed (eq 46) and yaw_profile
        speed_ok, ux, uy, _, _, _ = body_state(
            platform[j, 0], platform[j, 1], k.ee_pos, k.ee_vel, k.ee_acc, j, th, th_d, th_dd,
            rho, rho_d, rho_dd, th5, th5_d, th5_dd, el, el_d, el_dd, q, qd, qdd,
        )  # fmt: skip
        yaw = q[3]
        in_bounds = True
        for m in range(3):
            in_bounds = in_bounds and k.bounds[m, 0] <= q[3 + m] <= k.bounds[m, 1]
        finite = True
        for m in range(6):
            finite = finite and math.isfinite(qdd[m])
        valid = valid and elbow_ok and speed_ok and in_bounds and finite
        phi = yaw + th
        c6, s6 = math.cos(el), math.sin(el)
        state_torques(k.chain, qd, qdd, ux, uy, math.cos(phi), math.sin(phi), c5, s5, c6, s6, tau)
        effort = 0.0
        for m in range(5):
            effort += tau[m] * tau[m]
            torque_ok = torque_ok and abs(tau[m]) <= k.torque_limits[m]
        w = abs(l5 * l6 * s6 * rho)  # manipulability_of: rho is arm_reach(th5, el)
        w_sum += w
        short = k.max_manipulability - w
        if j > 0:  # trapezoid rule over the via-points
            dt = t - k.via_times[j - 1]
            total_torque += dt * (effort + previous_effort) / 2.0
            deficit += dt * (short + previous_deficit) / 2.0
        previous_effort, previous_deficit = effort, short
    cost = k.eps * total_torque + k.lam * deficit
    return cost, valid, torque_ok, total_torque, w_sum


@jit
def evaluate_population(
    k: Constants, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """problem.evaluate for a population x (P, 4) (C-contiguous).

    Returns cost (P,) (inf where invalid), valid, torque_ok (P,) bool, total_torque (P,)
    N^2 m^2 s, manipulability_sum (P,), regenerated (P,) int.
    """
    pop, n = x.shape[0], k.via_times.shape[0]
    cost = np.empty(pop)
    valid = np.empty(pop, dtype=np.bool_)
    torque_ok = np.empty(pop, dtype=np.bool_)
    total_torque = np.empty(pop)
    w_sum = np.empty(pop)
    regenerated = np.empty(pop, dtype=np.int64)
    heading, shoulder, platform = np.empty(n), np.empty(n), np.empty((n, 2))
    heading_coeffs, shoulder_coeffs = np.empty(6), np.empty(6)
    for i in range(pop):
        _encoded_quintics(k, x[i], heading_coeffs, shoulder_coeffs)
        key = individual_key(x[i], k.regeneration_seed)
        ok, regenerated[i] = _rollout_one(
            k, heading_coeffs, shoulder_coeffs, key, heading, shoulder, platform
        )
        c, samples_ok, torques_ok, total_torque[i], w_sum[i] = _cost_one(
            k, heading_coeffs, shoulder_coeffs, heading, shoulder, platform
        )
        ok = ok and samples_ok and math.isfinite(c)
        valid[i] = ok
        cost[i] = c if ok else np.inf
        torque_ok[i] = torques_ok and ok
    return cost, valid, torque_ok, total_torque, w_sum, regenerated
