"""The whole-body state at one sample from the encoded joints and the platform position:
``inverse_kinematics.elbow_from_height`` (eq 45), ``platform_speed`` (eq 46) and
``yaw_profile``, one sample at a time, shared by the paper's and the general kernels.

The thresholds are inverse_kinematics' own (imported, compiled in as constants).
"""

from __future__ import annotations

import math

import numpy as np

from mobman_ros.core.inverse_kinematics import (
    MIN_ALONG_HEADING_COSINE,
    MIN_FOREARM_COSINE,
    MIN_REACH,
)
from mobman_ros.core.kernels.common import wrap
from mobman_ros.core.kernels.jit import jit


@jit(inline=True)
def forearm_angle(
    th5: float, th5_d: float, th5_dd: float, z: float, z_d: float, z_dd: float, l4: float,
    l5: float, l6: float, branch: float,
) -> tuple[float, float, float, float, bool, float, float, float]:  # fmt: skip
    """Eq 45 with its rates: the forearm's angle theta5 + theta6 for a shoulder sample and
    the end-effector's height z (m) and its rates, on the elbow branch (+-1).

    Returns cos and sin of theta5, the forearm's sine (clipped to [-1, 1]) and cosine,
    whether the height is reachable with the forearm not vertical, and the forearm angle
    with its two rates (rad, rad/s, rad/s^2).
    """
    c5, s5 = math.cos(th5), math.sin(th5)
    sine = (z - l4 - l5 * s5) / l6
    sine_d = (z_d - l5 * c5 * th5_d) / l6
    sine_dd = (z_dd - l5 * (c5 * th5_dd - s5 * (th5_d * th5_d))) / l6
    clipped = min(max(sine, -1.0), 1.0)
    cosine = branch * math.sqrt(1.0 - clipped * clipped)
    ok = abs(sine) <= 1.0 and abs(cosine) >= MIN_FOREARM_COSINE
    safe_cosine = cosine if ok else 1.0
    forearm = math.asin(clipped) if branch > 0 else math.pi - math.asin(clipped)
    forearm_d = sine_d / safe_cosine
    forearm_dd = (sine_dd + clipped * (forearm_d * forearm_d)) / safe_cosine
    return c5, s5, clipped, cosine, ok, forearm, forearm_d, forearm_dd


@jit(inline=True)
def body_state(
    px: float, py: float, ee_pos: np.ndarray, ee_vel: np.ndarray, ee_acc: np.ndarray,
    i: int, th: float, th_d: float, th_dd: float, r: float, r_d: float, r_dd: float,
    th5: float, th5_d: float, th5_dd: float, el: float, el_d: float, el_dd: float,
    q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
) -> tuple[bool, float, float, float, float, float]:  # fmt: skip
    """``q, qd, qdd`` (6,) at path sample i, filled in place, from the platform position
    (px, py) m, the heading th, the reach r, the shoulder th5 and the elbow el with their
    rates: the forward speed keeping ``|P - E| = rho`` along the heading (eq 46) and the
    yaw closing the triangle (direction from P to E minus the heading, wrapped).

    Returns whether that speed is defined (the arm not across the heading), cos and sin of
    the heading, the ground offset E - P (m) and its squared length.
    """
    ex, ey = ee_pos[i, 0], ee_pos[i, 1]
    evx, evy = ee_vel[i, 0], ee_vel[i, 1]
    eax, eay = ee_acc[i, 0], ee_acc[i, 1]
    dx, dy = px - ex, py - ey
    ux, uy = math.cos(th), math.sin(th)
    along = dx * ux + dy * uy
    across = -dx * uy + dy * ux
    speed_ok = abs(along) >= MIN_ALONG_HEADING_COSINE * max(r, MIN_REACH)
    safe_along = along if speed_ok else 1.0
    v = (r * r_d + dx * evx + dy * evy) / safe_along
    ddx, ddy = v * ux - evx, v * uy - evy
    v_d = (
        r_d * r_d + r * r_dd - (ddx * ddx + ddy * ddy) - v * th_d * across
        + dx * eax + dy * eay
    ) / safe_along  # fmt: skip
    pvx, pvy = v * ux, v * uy
    turn = v * th_d
    pax, pay = v_d * ux + turn * -uy, v_d * uy + turn * ux
    # yaw_profile
    d0, d1 = ex - px, ey - py
    dv0, dv1 = evx - pvx, evy - pvy
    da0, da1 = eax - pax, eay - pay
    norm2 = d0 * d0 + d1 * d1
    cross = d0 * dv1 - d1 * dv0
    cross_d = d0 * da1 - d1 * da0
    norm2_d = 2 * (d0 * dv0 + d1 * dv1)
    yaw = wrap(math.atan2(d1, d0) - th)
    yaw_d = cross / norm2 - th_d
    yaw_dd = (cross_d * norm2 - cross * norm2_d) / (norm2 * norm2) - th_dd
    q[0], q[1], q[2], q[3], q[4], q[5] = px, py, th, yaw, th5, el
    qd[0], qd[1], qd[2], qd[3], qd[4], qd[5] = pvx, pvy, th_d, yaw_d, th5_d, el_d
    qdd[0], qdd[1], qdd[2], qdd[3], qdd[4], qdd[5] = pax, pay, th_dd, yaw_dd, th5_dd, el_dd
    return speed_ok, ux, uy, d0, d1, norm2
