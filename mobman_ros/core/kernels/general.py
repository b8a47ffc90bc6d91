"""The general method's evaluation (``general.GeneralMotion.rollout``'s figures), one
individual at a time: the encoded joints on the sub-step grid, eq 45, the platform pass
(:mod:`.platform`), the whole-body state and torques at the samples, the graded
violation and the cost of eq 21.
"""

from __future__ import annotations

import math

import numpy as np

from mobman_ros.core.kernels.common import wrap
from mobman_ros.core.kernels.constants import HIT_FLOOR, Constants
from mobman_ros.core.kernels.dynamics import state_torques
from mobman_ros.core.kernels.footprint import obstacle_circles
from mobman_ros.core.kernels.jit import jit
from mobman_ros.core.kernels.platform import sample_hits, step_one
from mobman_ros.core.kernels.state import body_state, forearm_angle


@jit(inline=True)
def _start_motion(rate: float, acc: float, settle: float, t: float) -> tuple[float, float, float]:
    """general.start_profile at one time: ``(v0 t + a0 t^2 / 2) w(t / settle)`` and rates."""
    if t >= settle or (rate == 0.0 and acc == 0.0):  # gone, or a start at rest: exactly 0
        return 0.0, 0.0, 0.0
    u = t / settle
    w = 1.0 - u**4 * (35.0 - 84.0 * u + 70.0 * u * u - 20.0 * u**3)
    w_1 = -140.0 * u**3 * (1.0 - u) ** 3 / settle
    w_2 = -420.0 * u * u * (1.0 - u) ** 2 * (1.0 - 2.0 * u) / (settle * settle)
    p, p_1 = rate * t + 0.5 * acc * t * t, rate + acc * t
    return p * w, p_1 * w + p * w_1, acc * w + 2.0 * p_1 * w_1 + p * w_2


@jit(inline=True)
def _encoded_value(
    start: np.ndarray, goal: float, x: np.ndarray, first: int, terms: int, settle: float,
    t: float, sigma: float, basis: np.ndarray, i: int,
) -> float:  # fmt: skip
    """An encoded joint's value at fine point i (general.GeneralMotion.encoded, position)."""
    value = start[0] + (goal - start[0]) * sigma + _start_motion(start[1], start[2], settle, t)[0]
    for j in range(terms):
        value += x[first + j] * basis[0, j, i]
    return value


@jit
def general_population(
    k: Constants, times: np.ndarray, ee_pos: np.ndarray, ee_vel: np.ndarray,
    ee_acc: np.ndarray, heading_start: np.ndarray, shoulder_start: np.ndarray,
    basis: np.ndarray, x: np.ndarray, half_diagonal: float, bound_scale: float,
    via_z: np.ndarray, via_basis: np.ndarray, substeps: int, sigma: np.ndarray,
    via_sigma: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """general.GeneralMotion.rollout's figures, one individual at a time: the same arithmetic.

    times: (F,) the platform's sub-step grid (s), every ``substeps``-th point a sample;
    ee_pos, ee_vel, ee_acc: (F, 3) the path there;
    heading_start, shoulder_start: (3,) value, rate, acceleration at t = 0; basis: (3, K, F)
    the shape bumps and their two derivatives there; x: (P, 2 + 2K) genes; via_z: (N,) the
    path's height at the via-points k.via_times, via_basis: (K, N) the bumps there; sigma:
    (3, F) general.goal_profile on the grid, via_sigma: (N,) its value at the via-points (the
    encoded joints are general.GeneralMotion.encoded: start value, goal step, the start
    state's own motion dying out within the settle gene x[:, -1], shape bumps). Between the
    samples the platform pass needs only the heading and the reach rho, so only their values
    are computed there; at the samples every rate too. Returns cost (P,) (inf where
    invalid), valid, violation, total torque and the sum of w over the via-points (P,).
    """
    pop, fine_count = x.shape[0], times.shape[0]
    count = (fine_count - 1) // substeps + 1
    terms = basis.shape[1]
    l4, l5, l6, branch = k.l4, k.l5, k.l6, k.branch
    cost = np.empty(pop)
    valid = np.empty(pop, dtype=np.bool_)
    violation = np.empty(pop)
    total = np.empty(pop)
    w_sum = np.empty(pop)
    th = np.empty((3, count))  # heading, shoulder, elbow and rho with rates, at the samples
    sh = np.empty((3, count))
    el = np.empty((3, count))
    rho = np.empty((3, count))
    trig = np.empty((4, count))  # cos, sin of the shoulder and of the forearm, at the samples
    elbow_ok = np.empty(count, dtype=np.bool_)
    heading_f = np.empty(fine_count)  # heading and rho on the sub-step grid
    reach_f = np.empty(fine_count)
    platform = np.empty((count, 2))
    stepped = np.empty(count, dtype=np.bool_)
    hits = np.empty(count, dtype=np.bool_)
    depth = np.empty(count)
    motion = np.empty(count)
    edges, scale = k.obstacles.edges, k.obstacles.scale
    circles = obstacle_circles(edges)
    q, qd, qdd, tau = np.empty(6), np.empty(6), np.empty(6), np.empty(5)
    for p in range(pop):
        tau_s = x[p, 2 + 2 * terms]
        w_via = 0.0  # the paper's figure: w at the via-points (shoulder and elbow only)
        for i in range(k.via_times.shape[0]):
            th5 = shoulder_start[0] + (x[p, 1] - shoulder_start[0]) * via_sigma[i]
            th5 += _start_motion(shoulder_start[1], shoulder_start[2], tau_s, k.via_times[i])[0]
            for j in range(terms):
                th5 += x[p, 2 + terms + j] * via_basis[j, i]
            sine = min(max((via_z[i] - l4 - l5 * math.sin(th5)) / l6, -1.0), 1.0)
            forearm = math.asin(sine) if branch > 0 else math.pi - math.asin(sine)
            elbow = wrap(forearm - th5)
            reach_via = l5 * math.cos(th5) + l6 * math.cos(th5 + elbow)
            w_via += abs(l5 * l6 * math.sin(elbow) * reach_via)
        w_sum[p] = w_via
        for i in range(fine_count):
            if i % substeps != 0:  # between samples: the heading and rho only
                heading_f[i] = _encoded_value(
                    heading_start, x[p, 0], x[p], 2, terms, tau_s, times[i], sigma[0, i],
                    basis, i,
                )  # fmt: skip
                th5 = _encoded_value(
                    shoulder_start, x[p, 1], x[p], 2 + terms, terms, tau_s, times[i],
                    sigma[0, i], basis, i,
                )  # fmt: skip
                sine = min(max((ee_pos[i, 2] - l4 - l5 * math.sin(th5)) / l6, -1.0), 1.0)
                # cos(theta5 + theta6) = cos(forearm), eq 45's branch: no arcsin needed
                reach_f[i] = l5 * math.cos(th5) + l6 * branch * math.sqrt(1.0 - sine * sine)
                continue
            n = i // substeps
            for joint in range(2):
                start = heading_start if joint == 0 else shoulder_start
                out = th if joint == 0 else sh
                span = x[p, joint] - start[0]
                first = 2 + joint * terms
                a = start[0] + span * sigma[0, i]
                b = span * sigma[1, i]
                c = span * sigma[2, i]
                own = _start_motion(start[1], start[2], tau_s, times[i])
                a, b, c = a + own[0], b + own[1], c + own[2]
                for j in range(terms):
                    amplitude = x[p, first + j]
                    a += amplitude * basis[0, j, i]
                    b += amplitude * basis[1, j, i]
                    c += amplitude * basis[2, j, i]
                out[0, n], out[1, n], out[2, n] = a, b, c
            # elbow_from_height (eq 45) and reach_profile
            th5, th5_d, th5_dd = sh[0, n], sh[1, n], sh[2, n]
            c5, s5, clipped, cosine, elbow_ok[n], forearm, forearm_d, forearm_dd = (
                forearm_angle(
                    th5, th5_d, th5_dd, ee_pos[i, 2], ee_vel[i, 2], ee_acc[i, 2], l4, l5, l6,
                    branch,
                )
            )  # fmt: skip
            el[0, n] = wrap(forearm - th5)
            el[1, n], el[2, n] = forearm_d - th5_d, forearm_dd - th5_dd
            th56_d, th56_dd = th5_d + el[1, n], th5_dd + el[2, n]
            # theta5 + theta6 is the forearm's angle (mod 2 pi): its cosine and sine are eq
            # 45's cosine and sine
            c56, s56 = cosine, clipped
            trig[0, n], trig[1, n], trig[2, n], trig[3, n] = c5, s5, c56, s56
            rho[0, n] = l5 * c5 + l6 * c56
            rho[1, n] = -l5 * s5 * th5_d - l6 * s56 * th56_d
            rho[2, n] = -l5 * (c5 * (th5_d * th5_d) + s5 * th5_dd) - l6 * (
                c56 * (th56_d * th56_d) + s56 * th56_dd
            )
            heading_f[i], reach_f[i] = th[0, n], rho[0, n]
        step_one(
            k.start_xy, heading_f, ee_pos[:, :2], reach_f, half_diagonal, substeps, platform,
            stepped, motion,
        )  # fmt: skip
        sample_hits(
            platform, heading_f, motion, edges, scale, circles, k.half_length, k.half_width,
            k.margin, half_diagonal, substeps, hits, depth,
        )  # fmt: skip
        bad_total = 0.0
        effort_total = 0.0
        deficit_total = 0.0
        previous_effort = 0.0
        previous_deficit = 0.0
        for n in range(count):
            i = n * substeps  # the sample's index on the sub-step grid
            r = rho[0, n]
            # platform_speed (eq 46) and yaw_profile
            speed_ok, ux, uy, d0, d1, norm2 = body_state(
                platform[n, 0], platform[n, 1], ee_pos, ee_vel, ee_acc, i, th[0, n],
                th[1, n], th[2, n], r, rho[1, n], rho[2, n], sh[0, n], sh[1, n],
                sh[2, n], el[0, n], el[1, n], el[2, n], q, qd, qdd,
            )  # fmt: skip
            distance = math.sqrt(norm2)  # phi = theta3 + theta4 is the direction of (d0, d1)
            # theta6 = forearm - theta5: its cosine and sine by the angle difference
            c5, s5, c56, s56 = trig[0, n], trig[1, n], trig[2, n], trig[3, n]
            c6, s6 = c56 * c5 + s56 * s5, s56 * c5 - c56 * s5
            c_phi, s_phi = d0 / distance, d1 / distance
            state_torques(k.chain, qd, qdd, ux, uy, c_phi, s_phi, c5, s5, c6, s6, tau)
            finite = True
            for m in range(6):
                finite = finite and math.isfinite(q[m]) and math.isfinite(qd[m])
                finite = finite and math.isfinite(qdd[m])
            for m in range(5):
                finite = finite and math.isfinite(tau[m])
            bad = 0.0
            bad += 0.0 if elbow_ok[n] else 1.0
            bad += 0.0 if stepped[n] else 1.0
            bad += 0.0 if speed_ok else 1.0
            bad += (HIT_FLOOR + depth[n] / bound_scale) if hits[n] else 0.0
            if finite:
                excess = 0.0
                for m in range(3):
                    excess += max(k.bounds[m, 0] - q[3 + m], 0.0)
                    excess += max(q[3 + m] - k.bounds[m, 1], 0.0)
                torque_excess = 0.0
                for m in range(5):
                    limit = k.torque_limits[m]
                    torque_excess += max(abs(tau[m]) - limit, 0.0) / limit
                bad += excess / bound_scale + torque_excess
            else:
                bad += 10.0
            bad_total += bad
            effort = 0.0
            for m in range(5):
                effort += tau[m] * tau[m]
            w = abs(l5 * l6 * s6 * r)
            deficit = k.max_manipulability - w
            if n > 0:
                h = times[i] - times[i - substeps]
                effort_total += h * (effort + previous_effort) / 2.0
                deficit_total += h * (deficit + previous_deficit) / 2.0
            previous_effort, previous_deficit = effort, deficit
        c = k.eps * effort_total + k.lam * deficit_total
        ok = bad_total == 0.0 and math.isfinite(c)
        valid[p] = ok
        violation[p] = bad_total if math.isfinite(bad_total) else 1e9
        cost[p] = c if ok else math.inf
        total[p] = effort_total
    return cost, valid, violation, total, w_sum
