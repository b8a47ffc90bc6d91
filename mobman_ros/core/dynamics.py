"""Inverse dynamics of the mobile manipulator by recursive Newton-Euler (section 2, eqs 3-14).

The chain (MODEL.md): prismatic along world x and along world y (both massless), the
platform revolute about the vertical through P (theta3, platform mass m3 with its centre
of mass on that vertical, inertia ``robot.yaw_inertia``), the arm yaw theta4 about the
same vertical carrying the column (link 4, a rod from P up to height l4), the shoulder
theta5 at the top of the column about the horizontal axis ``k = (sin phi, -cos phi, 0)``,
``phi = theta3 + theta4``, carrying link 5, and the elbow theta6 about the same axis at
the end of link 5, carrying link 6. Links 4-6 are uniform slender rods. Gravity is along
-z.

Frames used by the pass (all origins and axes are kinematic, no 4x4 matrices):

* the arm-plane frame "4": origin P, x along the arm direction ``(cos phi, sin phi, 0)``,
  z up, y = z cross x; it turns with ``phi`` about the vertical;
* the link frames "5" and "6": x along the link, y the same as frame 4's (so the joint
  axis ``k`` is their -y), origin at the shoulder and at the elbow.

Every vector is a tuple of three component arrays: the batch shape is whatever the inputs
broadcast to, so a (50, 20, 6) call is a few hundred element-wise numpy operations with no
Python loop over the batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from mobman_ros.core.errors import ScenarioError
from mobman_ros.core.robot import RobotParams

Vector = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class _Chain:
    """Per-robot constants of the Newton-Euler pass (SI units)."""

    platform_inertia: float  # Izz of the platform about the vertical through P
    base_mass: float  # m3 + m4: both have their centre of mass on the vertical through P
    column_length: float  # l4
    column_com: float  # l4 / 2
    column_mass: float  # m4
    upper_arm_length: float  # l5
    upper_arm_com: float  # l5 / 2
    upper_arm_mass: float  # m5
    upper_arm_inertia: float  # m5 l5^2 / 12, across the rod through its centre of mass
    forearm_com: float  # l6 / 2
    forearm_mass: float  # m6
    forearm_inertia: float  # m6 l6^2 / 12
    gravity: float
    wheel_radius: float
    track: float


@lru_cache(maxsize=32)
def _chain(robot: RobotParams) -> _Chain:
    l4, l5, l6 = robot.column_length, robot.upper_arm_length, robot.forearm_length
    m5, m6 = robot.upper_arm_mass, robot.forearm_mass
    return _Chain(
        platform_inertia=robot.yaw_inertia,
        base_mass=robot.platform_mass + robot.column_mass,
        column_length=l4,
        column_com=l4 / 2.0,
        column_mass=robot.column_mass,
        upper_arm_length=l5,
        upper_arm_com=l5 / 2.0,
        upper_arm_mass=m5,
        upper_arm_inertia=m5 * l5 * l5 / 12.0,
        forearm_com=l6 / 2.0,
        forearm_mass=m6,
        forearm_inertia=m6 * l6 * l6 / 12.0,
        gravity=robot.gravity,
        wheel_radius=robot.wheel_radius,
        track=robot.track,
    )


def _as_rows(name: str, values: np.ndarray, width: int) -> np.ndarray:
    """``values`` as a float array whose last axis has ``width`` entries, or ScenarioError."""
    array = np.asarray(values, dtype=float)
    if array.ndim == 0 or array.shape[-1] != width:
        raise ScenarioError(f"{name} must have shape (..., {width}), got shape {np.shape(values)}")
    return array


def _batch(*named: tuple[str, np.ndarray]) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """Broadcast checked (..., 6) inputs; return the batch shape and each as a (6, n) array.

    The (6, n) arrays are C-contiguous copies, so each coordinate is a contiguous row.
    """
    arrays = [_as_rows(name, values, 6) for name, values in named]
    shape = arrays[0].shape
    if any(a.shape != shape for a in arrays):
        try:
            shape = np.broadcast_shapes(*(a.shape for a in arrays))
        except ValueError:
            shapes = ", ".join(f"{name} {np.shape(values)}" for name, values in named)
            raise ScenarioError(f"leading axes must broadcast, got shapes {shapes}") from None
        arrays = [np.broadcast_to(a, shape) for a in arrays]
    rows = [np.ascontiguousarray(a.reshape(-1, 6).T) for a in arrays]
    return shape[:-1], rows


def _stack_last(batch: tuple[int, ...], rows: list[np.ndarray]) -> np.ndarray:
    """Rows of shape (n,) -> one C-contiguous (*batch, len(rows)) array."""
    out = np.empty((rows[0].shape[0], len(rows)))
    for i, row in enumerate(rows):
        out[:, i] = row
    return out.reshape(batch + (len(rows),))


# --- rotations about the shoulder/elbow axis k = -y of the parent frame -------------------
def _to_child(c: np.ndarray, s: np.ndarray, v: Vector) -> Vector:
    """Components of ``v`` in a frame turned by angle t (``c, s = cos t, sin t``) about -y.

    A + angle takes the parent x toward its z (the arm's "raise" sense).
    """
    vx, vy, vz = v
    return (c * vx + s * vz, vy, c * vz - s * vx)


def _to_parent(c: np.ndarray, s: np.ndarray, v: Vector) -> Vector:
    """Inverse of :func:`_to_child`: child-frame components back in the parent frame."""
    vx, vy, vz = v
    return (c * vx - s * vz, vy, s * vx + c * vz)


def _pitch_joint(
    c: np.ndarray,
    s: np.ndarray,
    omega: Vector,
    alpha: Vector,
    rate: np.ndarray,
    accel: np.ndarray,
) -> tuple[Vector, Vector]:
    """Outward step across a revolute joint about the parent's -y axis (child frame).

    ``omega_c = R^T omega_p - rate y``;
    ``alpha_c = R^T alpha_p + (R^T omega_p) x (-rate y) - accel y``.
    """
    wx, wy, wz = _to_child(c, s, omega)
    ax, ay, az = _to_child(c, s, alpha)
    return (wx, wy - rate, wz), (ax + wz * rate, ay - accel, az - wx * rate)


def _along_rod(omega: Vector, alpha: Vector) -> Vector:
    """``alpha x x + omega x (omega x x)``: acceleration per metre along the body x axis."""
    wx, wy, wz = omega
    _, ay, az = alpha
    return (-(wy * wy + wz * wz), az + wx * wy, wx * wz - ay)


def _offset(origin: Vector, per_metre: Vector, h: float) -> Vector:
    """Acceleration of the body point (h, 0, 0) from its origin's and :func:`_along_rod`."""
    return (
        origin[0] + h * per_metre[0],
        origin[1] + h * per_metre[1],
        origin[2] + h * per_metre[2],
    )


def _rod_wrench(
    mass: float, inertia: float, com_acc: Vector, omega: Vector, alpha: Vector
) -> tuple[Vector, Vector]:
    """Newton's force ``m a_c`` and Euler's moment about the centre of mass of a rod on x.

    Rod inertia ``diag(0, J, J)``: ``N = I alpha + omega x I omega
    = (0, J (alpha_y - w_x w_z), J (alpha_z + w_x w_y))``; the x entry is returned as 0.
    """
    wx, wy, wz = omega
    _, ay, az = alpha
    force = (mass * com_acc[0], mass * com_acc[1], mass * com_acc[2])
    moment = (0.0, inertia * (ay - wx * wz), inertia * (az + wx * wy))
    return force, moment


def _newton_euler(
    k: _Chain, rate: np.ndarray, acc: np.ndarray, cos: np.ndarray, sin: np.ndarray
) -> list[np.ndarray]:
    """The recursive pass on flat rows; returns ``[Fx, Fy, tau_p, tau4, tau5, tau6]`` rows.

    ``rate, acc``: (6, n) rows of qd, qdd. ``cos, sin``: (3, n) of ``[phi, theta5, theta6]``.
    """
    c_phi, c5, c6 = cos
    s_phi, s5, s6 = sin
    phi_d = rate[2] + rate[3]
    phi_dd = acc[2] + acc[3]
    x_dd, y_dd = acc[0], acc[1]

    # Outward pass. Joints 1-3 (x, y, heading) and 4 (yaw) share the vertical through P,
    # so in the arm-plane frame omega_4 = phi_d z and alpha_4 = phi_dd z, and P, the
    # column's centre of mass and the shoulder (all on that vertical) accelerate by
    # (xdd, ydd) plus g up (gravity folded into the base acceleration).
    base_acc = (c_phi * x_dd + s_phi * y_dd, c_phi * y_dd - s_phi * x_dd, k.gravity)

    # Joint 5 (shoulder): _pitch_joint with the parent's rates along z only.
    w5x, w5z = s5 * phi_d, c5 * phi_d
    omega_5 = (w5x, -rate[4], w5z)
    alpha_5 = (s5 * phi_dd + w5z * rate[4], -acc[4], c5 * phi_dd - w5x * rate[4])
    shoulder_acc = _to_child(c5, s5, base_acc)
    per_metre_5 = _along_rod(omega_5, alpha_5)
    com5_acc = _offset(shoulder_acc, per_metre_5, k.upper_arm_com)
    elbow_acc5 = _offset(shoulder_acc, per_metre_5, k.upper_arm_length)

    # Joint 6 (elbow) at the end of link 5.
    omega_6, alpha_6 = _pitch_joint(c6, s6, omega_5, alpha_5, rate[5], acc[5])
    elbow_acc = _to_child(c6, s6, elbow_acc5)
    com6_acc = _offset(elbow_acc, _along_rod(omega_6, alpha_6), k.forearm_com)

    # Inward pass. Link 6: force f6 and moment n6 (about the elbow) from link 5.
    f6, m6 = _rod_wrench(k.forearm_mass, k.forearm_inertia, com6_acc, omega_6, alpha_6)
    h6 = k.forearm_com
    n6 = (0.0, m6[1] - h6 * f6[2], m6[2] + h6 * f6[1])  # m6 + (h6, 0, 0) x f6
    tau6 = -n6[1]  # eq 3: n6 . k with k = -y

    # Link 5: force and moment about the shoulder, in frame 5.
    f65 = _to_parent(c6, s6, f6)
    n65 = _to_parent(c6, s6, n6)
    F5, M5 = _rod_wrench(k.upper_arm_mass, k.upper_arm_inertia, com5_acc, omega_5, alpha_5)
    h5, l5 = k.upper_arm_com, k.upper_arm_length
    f5 = (f65[0] + F5[0], f65[1] + F5[1], f65[2] + F5[2])
    n5x = n65[0]  # M5 and both offsets along x add nothing about x
    n5y = M5[1] + n65[1] - h5 * F5[2] - l5 * f65[2]
    n5z = M5[2] + n65[2] + h5 * F5[1] + l5 * f65[1]
    tau5 = -n5y

    # Link 4 (column) and the platform: only the vertical moment and the horizontal force
    # matter. The column adds nothing about the vertical (a rod along it, centre of mass on
    # it) and the shoulder's offset is vertical, so n4 . z = (R5 n5) . z.
    tau4 = s5 * n5x + c5 * n5z
    tau_p = tau4 + k.platform_inertia * acc[2]  # eq 6, the arm's share through tau4
    fx4 = c5 * f5[0] - s5 * f5[2] + k.base_mass * base_acc[0]
    fy4 = f5[1] + k.base_mass * base_acc[1]
    # Eqs 10-11: the massless prismatic joints pass the force on, in world x and y.
    return [c_phi * fx4 - s_phi * fy4, s_phi * fx4 + c_phi * fy4, tau_p, tau4, tau5, tau6]


def _angles(pos: np.ndarray, first: int) -> tuple[np.ndarray, np.ndarray]:
    """cos, sin of ``[theta3, phi, theta5, theta6][first - 2:]`` from (6, n) rows of q."""
    angles = pos[first:].copy()
    angles[3 - first] += pos[2]  # phi = theta3 + theta4
    return np.cos(angles), np.sin(angles)


def generalized_forces(
    robot: RobotParams, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> np.ndarray:
    """Generalised forces that produce the motion ``q, qd, qdd`` (eqs 3-11).

    Args:
        robot: parameters.
        q: (..., 6) [m, m, rad, rad, rad, rad], ``[x, y, theta3, theta4, theta5, theta6]``.
        qd: (..., 6) their rates [m/s, m/s, rad/s, ...]; qdd: (..., 6) accelerations.
            Leading axes of the three broadcast.

    Returns:
        (..., 6) ``[Fx, Fy, tau_p, tau4, tau5, tau6]``: [N, N, N m, N m, N m, N m]. ``Fx, Fy``
        are the world-frame horizontal forces on the fictitious prismatic joints, ``tau_p``
        the moment about the vertical through P on the platform joint (eq 6 role), ``tau4-6``
        the arm joint torques (eq 3), + meaning about +z, +z and +k.
    """
    batch, (pos, rate, acc) = _batch(("q", q), ("qd", qd), ("qdd", qdd))
    cos, sin = _angles(pos, 3)
    return _stack_last(batch, _newton_euler(_chain(robot), rate, acc, cos, sin))


def lateral_force(robot: RobotParams, q: np.ndarray, generalized: np.ndarray) -> np.ndarray:
    """The ground's lateral force on the wheels, ``Nc = -Fx sin(theta3) + Fy cos(theta3)``.

    Eq 14's role: the part of the required horizontal force across the heading, which
    the wheels' nonholonomic contact supplies (it does no work on constrained motion).

    Args:
        robot: parameters (unused, kept for a uniform signature).
        q: (..., 6) [m, m, rad, rad, rad, rad].
        generalized: (..., 6) output of :func:`generalized_forces`.

    Returns:
        (...,) N, + toward the platform's left (+y of the platform).
    """
    del robot
    heading = np.asarray(q, dtype=float)[..., 2]
    generalized = np.asarray(generalized, dtype=float)
    return -generalized[..., 0] * np.sin(heading) + generalized[..., 1] * np.cos(heading)


def wheel_torques(robot: RobotParams, q: np.ndarray, generalized: np.ndarray) -> np.ndarray:
    """Right and left wheel torques from the platform's generalised forces (eqs 7-9).

    ``tau_r + tau_l = r (Fx cos(theta3) + Fy sin(theta3))``,
    ``tau_r - tau_l = 2 r tau_p / track`` (right wheel at -y of the platform).

    Args:
        robot: parameters (wheel radius r, track).
        q: (..., 6) [m, m, rad, rad, rad, rad].
        generalized: (..., 6) output of :func:`generalized_forces`.

    Returns:
        (..., 2) ``[tau_r, tau_l]`` N m, + driving the platform forward.
    """
    k = _chain(robot)
    heading = np.asarray(q, dtype=float)[..., 2]
    generalized = np.asarray(generalized, dtype=float)
    forward = generalized[..., 0] * np.cos(heading) + generalized[..., 1] * np.sin(heading)
    half_sum = 0.5 * k.wheel_radius * forward
    half_diff = (k.wheel_radius / k.track) * generalized[..., 2]
    out = np.empty(np.broadcast_shapes(half_sum.shape, half_diff.shape) + (2,))
    out[..., 0] = half_sum + half_diff
    out[..., 1] = half_sum - half_diff
    return out


def actuator_torques(
    robot: RobotParams, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> np.ndarray:
    """Actuator torques ``[tau_r, tau_l, tau4, tau5, tau6]`` (N m) for ``q, qd, qdd``.

    :func:`generalized_forces` followed by :func:`wheel_torques` (eqs 7-9), in one pass.
    Args and broadcasting as :func:`generalized_forces`. Returns (..., 5).
    """
    k = _chain(robot)
    batch, (pos, rate, acc) = _batch(("q", q), ("qd", qd), ("qdd", qdd))
    cos, sin = _angles(pos, 2)
    fx, fy, tau_p, tau4, tau5, tau6 = _newton_euler(k, rate, acc, cos[1:], sin[1:])
    half_sum = (0.5 * k.wheel_radius) * (fx * cos[0] + fy * sin[0])
    half_diff = (k.wheel_radius / k.track) * tau_p
    return _stack_last(batch, [half_sum + half_diff, half_sum - half_diff, tau4, tau5, tau6])


def kinetic_energy(robot: RobotParams, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Kinetic energy of platform and arm, J (wheel inertia neglected, MODEL.md).

    Computed independently of the Newton-Euler pass, from the centre-of-mass velocities in
    the arm-plane frame and the rods' spin across their length.

    Args:
        q: (..., 6) [m, m, rad, rad, rad, rad]; qd: (..., 6) rates; leading axes broadcast.

    Returns:
        (...,) J.
    """
    batch, (pos, rate) = _batch(("q", q), ("qd", qd))
    k = _chain(robot)
    phi = pos[2] + pos[3]
    phi_d = rate[2] + rate[3]
    c_phi, s_phi = np.cos(phi), np.sin(phi)
    # Velocity of P (and the column) in the arm-plane frame.
    u = c_phi * rate[0] + s_phi * rate[1]
    w = c_phi * rate[1] - s_phi * rate[0]
    t5, t56 = pos[4], pos[4] + pos[5]
    t5_d, t56_d = rate[4], rate[4] + rate[5]
    c5, s5, c56, s56 = np.cos(t5), np.sin(t5), np.cos(t56), np.sin(t56)
    l5, h5, h6 = k.upper_arm_length, k.upper_arm_com, k.forearm_com
    # Centre of mass of link 5 at (h5 c5, 0, h5 s5) from the shoulder, of link 6 at
    # (l5 c5 + h6 c56, 0, l5 s5 + h6 s56); v = v_P + phi_d z x r + dr/dt.
    r5 = h5 * c5
    v5 = (u - h5 * s5 * t5_d, w + phi_d * r5, h5 * c5 * t5_d)
    r6 = l5 * c5 + h6 * c56
    v6 = (u - l5 * s5 * t5_d - h6 * s56 * t56_d, w + phi_d * r6, l5 * c5 * t5_d + h6 * c56 * t56_d)
    translation = (
        k.base_mass * (u * u + w * w)
        + k.upper_arm_mass * (v5[0] ** 2 + v5[1] ** 2 + v5[2] ** 2)
        + k.forearm_mass * (v6[0] ** 2 + v6[1] ** 2 + v6[2] ** 2)
    )
    # Spin: platform about the vertical; rods across their length (omega_perp^2 of a rod at
    # elevation e under yaw rate phi_d and pitch rate e_d is e_d^2 + cos(e)^2 phi_d^2).
    spin = (
        k.platform_inertia * rate[2] ** 2
        + k.upper_arm_inertia * (t5_d**2 + (c5 * phi_d) ** 2)
        + k.forearm_inertia * (t56_d**2 + (c56 * phi_d) ** 2)
    )
    return (0.5 * (translation + spin)).reshape(batch)


def potential_energy(robot: RobotParams, q: np.ndarray) -> np.ndarray:
    """Gravitational potential energy of the arm, J, zero with every mass at z = 0.

    The platform's height never changes, so it adds a constant, taken as 0.

    Args:
        q: (..., 6) [m, m, rad, rad, rad, rad].

    Returns:
        (...,) J.
    """
    q = _as_rows("q", q, 6)
    k = _chain(robot)
    t5, t56 = q[..., 4], q[..., 4] + q[..., 5]
    l4 = k.column_length
    height_moment = (
        k.column_mass * k.column_com
        + k.upper_arm_mass * (l4 + k.upper_arm_com * np.sin(t5))
        + k.forearm_mass * (l4 + k.upper_arm_length * np.sin(t5) + k.forearm_com * np.sin(t56))
    )
    return k.gravity * height_moment


__all__ = [
    "actuator_torques",
    "generalized_forces",
    "kinetic_energy",
    "lateral_force",
    "potential_energy",
    "wheel_torques",
]
