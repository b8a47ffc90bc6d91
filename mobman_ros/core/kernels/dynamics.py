"""Newton-Euler (``dynamics._newton_euler``) and the actuator torques, one state at a time.

The constants are ``dynamics._chain``'s, as :class:`.constants.Chain`.
"""

from __future__ import annotations

import math

import numpy as np

from mobman_ros.core.kernels.constants import Chain
from mobman_ros.core.kernels.jit import jit


@jit(inline=True)
def newton_euler(
    k: Chain, rate: np.ndarray, acc: np.ndarray, c_phi: float, s_phi: float, c5: float,
    s5: float, c6: float, s6: float,
) -> tuple[float, float, float, float, float, float]:  # fmt: skip
    """``[Fx, Fy, tau_p, tau4, tau5, tau6]`` for rates and accelerations (6,) (eqs 3-14)."""
    phi_d = rate[2] + rate[3]
    phi_dd = acc[2] + acc[3]
    x_dd, y_dd = acc[0], acc[1]
    # outward pass: base (gravity folded in), shoulder, link 5, elbow, link 6
    bx, by, bz = c_phi * x_dd + s_phi * y_dd, c_phi * y_dd - s_phi * x_dd, k.gravity
    w5x, w5y, w5z = s5 * phi_d, -rate[4], c5 * phi_d
    a5x, a5y, a5z = s5 * phi_dd + w5z * rate[4], -acc[4], c5 * phi_dd - w5x * rate[4]
    sx, sy, sz = c5 * bx + s5 * bz, by, c5 * bz - s5 * bx
    p5x, p5y, p5z = -(w5y * w5y + w5z * w5z), a5z + w5x * w5y, w5x * w5z - a5y
    h5, l5 = k.upper_arm_com, k.upper_arm_length
    c5x, c5y, c5z = sx + h5 * p5x, sy + h5 * p5y, sz + h5 * p5z
    e5x, e5y, e5z = sx + l5 * p5x, sy + l5 * p5y, sz + l5 * p5z
    w6x, w6y, w6z = c6 * w5x + s6 * w5z, w5y, c6 * w5z - s6 * w5x
    a6x, a6y, a6z = c6 * a5x + s6 * a5z, a5y, c6 * a5z - s6 * a5x
    w6y = w6y - rate[5]
    a6x, a6y, a6z = a6x + w6z * rate[5], a6y - acc[5], a6z - w6x * rate[5]
    ex, ey, ez = c6 * e5x + s6 * e5z, e5y, c6 * e5z - s6 * e5x
    p6x, p6y, p6z = -(w6y * w6y + w6z * w6z), a6z + w6x * w6y, w6x * w6z - a6y
    h6 = k.forearm_com
    g6x, g6y, g6z = ex + h6 * p6x, ey + h6 * p6y, ez + h6 * p6z
    # inward pass: link 6 about the elbow, link 5 about the shoulder, column and platform
    m6, j6 = k.forearm_mass, k.forearm_inertia
    f6x, f6y, f6z = m6 * g6x, m6 * g6y, m6 * g6z
    m6y, m6z = j6 * (a6y - w6x * w6z), j6 * (a6z + w6x * w6y)
    n6x, n6y, n6z = 0.0, m6y - h6 * f6z, m6z + h6 * f6y
    tau6 = -n6y
    f65x, f65y, f65z = c6 * f6x - s6 * f6z, f6y, s6 * f6x + c6 * f6z
    n65x, n65y, n65z = c6 * n6x - s6 * n6z, n6y, s6 * n6x + c6 * n6z
    m5, j5 = k.upper_arm_mass, k.upper_arm_inertia
    F5x, F5y, F5z = m5 * c5x, m5 * c5y, m5 * c5z
    M5y, M5z = j5 * (a5y - w5x * w5z), j5 * (a5z + w5x * w5y)
    f5x, f5y, f5z = f65x + F5x, f65y + F5y, f65z + F5z
    n5x = n65x
    n5y = M5y + n65y - h5 * F5z - l5 * f65z
    n5z = M5z + n65z + h5 * F5y + l5 * f65y
    tau5 = -n5y
    tau4 = s5 * n5x + c5 * n5z
    tau_p = tau4 + k.platform_inertia * acc[2]  # eq 6
    fx4 = c5 * f5x - s5 * f5z + k.base_mass * bx
    fy4 = f5y + k.base_mass * by
    return c_phi * fx4 - s_phi * fy4, s_phi * fx4 + c_phi * fy4, tau_p, tau4, tau5, tau6


@jit(inline=True)
def state_torques(
    k: Chain, qd: np.ndarray, qdd: np.ndarray, c3: float, s3: float, c_phi: float,
    s_phi: float, c5: float, s5: float, c6: float, s6: float, out: np.ndarray,
) -> None:  # fmt: skip
    """dynamics.actuator_torques for one state, ``[tau_r, tau_l, tau4, tau5, tau6]`` into out
    (5,), from qd, qdd (6,) and the cosines and sines of theta3, phi = theta3 + theta4,
    theta5 and theta6 (the caller has most of them already)."""
    fx, fy, tau_p, tau4, tau5, tau6 = newton_euler(k, qd, qdd, c_phi, s_phi, c5, s5, c6, s6)
    half_sum = (0.5 * k.wheel_radius) * (fx * c3 + fy * s3)  # eqs 7-9
    half_diff = (k.wheel_radius / k.track) * tau_p
    out[0], out[1] = half_sum + half_diff, half_sum - half_diff
    out[2], out[3], out[4] = tau4, tau5, tau6


@jit
def generalized_forces(k: Chain, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """dynamics.generalized_forces on (B, 6) states: (B, 6) ``[Fx, Fy, tau_p, tau4-6]``."""
    out = np.empty((q.shape[0], 6))
    for b in range(q.shape[0]):
        phi = q[b, 3] + q[b, 2]
        forces = newton_euler(
            k, qd[b], qdd[b], math.cos(phi), math.sin(phi), math.cos(q[b, 4]),
            math.sin(q[b, 4]), math.cos(q[b, 5]), math.sin(q[b, 5]),
        )  # fmt: skip
        for m in range(6):
            out[b, m] = forces[m]
    return out


@jit
def actuator_torques(k: Chain, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """dynamics.actuator_torques on (B, 6) states [m, m, rad, ...]: (B, 5) N m."""
    out = np.empty((q.shape[0], 5))
    for b in range(q.shape[0]):
        phi = q[b, 3] + q[b, 2]
        state_torques(
            k, qd[b], qdd[b], math.cos(q[b, 2]), math.sin(q[b, 2]), math.cos(phi),
            math.sin(phi), math.cos(q[b, 4]), math.sin(q[b, 4]), math.cos(q[b, 5]),
            math.sin(q[b, 5]), out[b],
        )  # fmt: skip
    return out
