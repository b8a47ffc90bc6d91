"""Inverse kinematics under the nonholonomic constraint (MODEL.md, paper section 5).

The encoded joints (heading theta3 and shoulder theta5) are given as time profiles; the
rest follows at each instant:

1. elbow theta6 from eq 45 on the elbow branch fixed at the start;
2. the arm's horizontal reach ``rho`` from eqs 43-44;
3. the platform advances along its heading (eq 46) until it is at distance ``rho`` from
   the end-effector's ground projection;
4. the arm yaw theta4 closes the triangle.

Positions are in ``map`` (m), angles in rad, rates per second. A ``Profile`` is the
``(position, velocity, acceleration)`` triple of one quantity.
"""

from __future__ import annotations

import math

import numpy as np

from mobman_ros.core.errors import UnreachableError
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.trajectories import Profile

# |cos(theta5 + theta6)| below this makes eq 45's elbow rate blow up (forearm vertical).
MIN_FOREARM_COSINE = 0.02
# |cos(arm direction - heading)| below this would need a sideways step (arm across the heading).
MIN_ALONG_HEADING_COSINE = 0.05
# Shortest horizontal reach for which the arm's yaw is well defined, m.
MIN_REACH = 0.05


def start_configuration(
    robot: RobotParams, base_pose: tuple[float, float, float], ee_start: np.ndarray, elbow: str
) -> np.ndarray:
    """The arm's start from inverse kinematics: ``q0`` (6,) for a base pose and end-effector.

    base_pose: (x, y, heading) [m, m, rad] in ``map``; ee_start: (3,) [m]; elbow: ``"up"``
    (theta6 <= 0) or ``"down"`` (theta6 >= 0). Raises UnreachableError when the arm cannot
    reach the point from that pose within its joint bounds.
    """
    x, y, heading = (float(v) for v in base_pose)
    ee = np.asarray(ee_start, float)
    l5, l6 = robot.upper_arm_length, robot.forearm_length
    dx, dy = ee[0] - x, ee[1] - y
    rho = float(np.hypot(dx, dy))
    height = float(ee[2] - robot.column_length)
    cos_elbow = (rho**2 + height**2 - l5**2 - l6**2) / (2 * l5 * l6)
    if rho < MIN_REACH or not -1.0 <= cos_elbow <= 1.0:
        raise UnreachableError(
            f"start end-effector {ee.round(3).tolist()} is out of the arm's reach from the base "
            f"pose ({x:.3f}, {y:.3f}, {heading:.3f}): horizontal distance {rho:.3f} m, height "
            f"{height:.3f} m above the shoulder, reach {l5 + l6:.3f} m"
        )
    if elbow not in ("up", "down"):
        raise UnreachableError(f"elbow must be 'up' or 'down', got {elbow!r}")
    theta6 = float(np.arccos(cos_elbow)) * (-1.0 if elbow == "up" else 1.0)
    theta5 = float(
        np.arctan2(height, rho) - np.arctan2(l6 * np.sin(theta6), l5 + l6 * np.cos(theta6))
    )
    yaw = float(wrap_angle(np.arctan2(dy, dx) - heading))
    q0 = np.array([x, y, heading, yaw, theta5, theta6])
    for name, value, (lo, hi) in zip(
        ("yaw", "shoulder", "elbow"), q0[3:], robot.arm_joint_limits, strict=True
    ):
        if not lo <= value <= hi:
            raise UnreachableError(
                f"start needs {name} = {value:.3f} rad, outside its bounds [{lo:.3f}, {hi:.3f}]"
            )
    return q0


def elbow_branch(q0: np.ndarray) -> float:
    """+1 when the start forearm points away from the shoulder (eq 45's asin branch), else -1."""
    return 1.0 if np.cos(q0[4] + q0[5]) >= 0.0 else -1.0


def elbow_from_height(
    robot: RobotParams, shoulder: Profile, ee_height: Profile, branch: float
) -> tuple[Profile, np.ndarray]:
    """Elbow theta6 from eq 45 and its rates, for a shoulder profile and end-effector height.

    shoulder, ee_height: profiles (rad; m above ground). branch: +1 or -1 (see
    :func:`elbow_branch`). Returns the elbow profile and a validity mask (reachable, and
    the forearm not vertical).
    """
    l4, l5, l6 = robot.column_length, robot.upper_arm_length, robot.forearm_length
    th5, th5_d, th5_dd = shoulder
    z, z_d, z_dd = ee_height
    c5, s5 = np.cos(th5), np.sin(th5)
    sine = (z - l4 - l5 * s5) / l6  # sin(theta5 + theta6), eq 45
    sine_d = (z_d - l5 * c5 * th5_d) / l6
    sine_dd = (z_dd - l5 * (c5 * th5_dd - s5 * th5_d**2)) / l6
    clipped = np.clip(sine, -1.0, 1.0)
    cosine = branch * np.sqrt(1.0 - clipped**2)
    valid = (np.abs(sine) <= 1.0) & (np.abs(cosine) >= MIN_FOREARM_COSINE)
    safe_cosine = np.where(valid, cosine, 1.0)
    forearm = np.arcsin(clipped) if branch > 0 else np.pi - np.arcsin(clipped)
    forearm_d = sine_d / safe_cosine
    forearm_dd = (sine_dd + clipped * forearm_d**2) / safe_cosine
    return (wrap_angle(forearm - th5), forearm_d - th5_d, forearm_dd - th5_dd), valid


def reach_profile(robot: RobotParams, shoulder: Profile, elbow: Profile) -> Profile:
    """Horizontal reach ``rho = l5 cos(theta5) + l6 cos(theta5 + theta6)`` and its rates (m)."""
    l5, l6 = robot.upper_arm_length, robot.forearm_length
    th5, th5_d, th5_dd = shoulder
    th56, th56_d, th56_dd = (a + b for a, b in zip(shoulder, elbow, strict=True))
    c5, s5, c56, s56 = np.cos(th5), np.sin(th5), np.cos(th56), np.sin(th56)
    rho = l5 * c5 + l6 * c56
    rho_d = -l5 * s5 * th5_d - l6 * s56 * th56_d
    rho_dd = -l5 * (c5 * th5_d**2 + s5 * th5_dd) - l6 * (c56 * th56_d**2 + s56 * th56_dd)
    return rho, rho_d, rho_dd


def advance_platform(
    position: np.ndarray, heading: np.ndarray, ee_xy: np.ndarray, reach: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Step the platform along its heading until it is ``reach`` from the end-effector.

    position: (..., 2) platform P before the step (m); heading: (...) step direction (rad;
    the mean heading of the step makes the chord exact for arcs); ee_xy: (..., 2) the
    end-effector's ground projection after the step; reach: (...) required distance (m).
    Solves ``|P + d u - E| = rho`` for the root ``d`` of smallest magnitude. Returns the new
    position (..., 2) and a mask, False where no real root exists (a sideways step would
    be needed).
    """
    ux, uy = np.cos(heading), np.sin(heading)
    ox, oy = position[..., 0] - ee_xy[..., 0], position[..., 1] - ee_xy[..., 1]
    b = ux * ox + uy * oy
    c = ox * ox + oy * oy - reach * reach
    disc = b * b - c
    valid = disc >= 0.0
    root = np.sqrt(np.where(valid, disc, 0.0))
    big = -(b + np.where(b >= 0.0, root, -root))  # the larger-magnitude root, stable form
    step = np.where(big != 0.0, c / np.where(big != 0.0, big, 1.0), 0.0)
    return np.stack((position[..., 0] + step * ux, position[..., 1] + step * uy), axis=-1), valid


def track_platform(
    start: np.ndarray, heading: np.ndarray, ee_xy: np.ndarray, reach: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Platform positions along one trajectory by repeated :func:`advance_platform` steps.

    start: (2,) P at the first sample (m); heading: (S,) rad; ee_xy: (S, 2) m; reach: (S,) m.
    Each step goes along the mean heading of its two samples. Returns positions (S, 2) and a
    mask (S,), False where a step had no real root. Scalar arithmetic: one trajectory only.
    """
    count = heading.size
    positions = np.empty((count, 2))
    stepped = np.ones(count, dtype=bool)
    px, py = float(start[0]), float(start[1])
    positions[0] = px, py
    headings, ex, ey, rho = (
        heading.tolist(),
        ee_xy[:, 0].tolist(),
        ee_xy[:, 1].tolist(),
        reach.tolist(),
    )
    for k in range(1, count):
        mid = 0.5 * (headings[k - 1] + headings[k])
        px, py, _, stepped[k] = step_along(px, py, mid, ex[k], ey[k], rho[k])
        positions[k] = px, py
    return positions, stepped


def step_along(
    px: float, py: float, heading: float, ex: float, ey: float, reach: float
) -> tuple[float, float, float, bool]:
    """One platform step along ``heading`` (rad) from P = (px, py) to ``|P - E| = reach``.

    E = (ex, ey) the end-effector's ground projection (m). The root of ``|P + d u - E| =
    rho`` nearest to P, in the stable form; where there is no real root, the step to the
    nearest approach. Returns the new x, y (m), the step d (m) and whether the root was
    real. Scalar Python the compiled platform pass (:mod:`mobman_ros.core.kernels.platform`)
    compiles as it is.
    """
    ux, uy = math.cos(heading), math.sin(heading)
    ox, oy = px - ex, py - ey
    b = ux * ox + uy * oy
    c = ox * ox + oy * oy - reach * reach
    disc = b * b - c
    real = True
    if disc < 0.0:
        real = False
        disc = 0.0
    big = -(b + math.copysign(math.sqrt(disc), b if b != 0.0 else 1.0))
    step = c / big if big != 0.0 else 0.0
    return px + step * ux, py + step * uy, step, real


def platform_speed(
    offset: np.ndarray,
    heading: Profile,
    reach: Profile,
    ee_velocity: np.ndarray,
    ee_acceleration: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward speed and acceleration that keep ``|P - E| = rho`` while moving along the heading.

    offset: (..., 2) ``P - E`` on the ground (m); heading: profile (rad); reach: rho profile
    (m); ee_velocity, ee_acceleration: (..., 2) of the end-effector's ground projection.
    From ``d/dt |P - E|^2 / 2 = rho rho_d`` with ``P_d = v u`` (eq 46): ``v = (rho rho_d +
    D.E_d) / (D.u)``, and its time derivative. Returns ``(v, v_d, valid)``; invalid where the
    arm is nearly across the heading (``D.u`` near 0).
    """
    th, th_d, _ = heading
    rho, rho_d, rho_dd = reach
    ux, uy = np.cos(th), np.sin(th)
    dx, dy = offset[..., 0], offset[..., 1]
    along = dx * ux + dy * uy
    across = -dx * uy + dy * ux
    valid = np.abs(along) >= MIN_ALONG_HEADING_COSINE * np.maximum(rho, MIN_REACH)
    safe_along = np.where(valid, along, 1.0)
    evx, evy = ee_velocity[..., 0], ee_velocity[..., 1]
    v = (rho * rho_d + dx * evx + dy * evy) / safe_along
    ddx, ddy = v * ux - evx, v * uy - evy  # time derivative of the offset
    v_d = (
        rho_d**2
        + rho * rho_dd
        - (ddx**2 + ddy**2)
        - v * th_d * across
        + dx * ee_acceleration[..., 0]
        + dy * ee_acceleration[..., 1]
    ) / safe_along
    return v, v_d, valid


def yaw_profile(platform: Profile, ee_xy: Profile, heading: Profile) -> Profile:
    """Arm yaw theta4 closing the triangle: direction from P to E minus the heading (rad).

    platform, ee_xy: profiles of (..., 2) ground positions (m); heading: profile (rad).
    The yaw is wrapped to (-pi, pi].
    """
    (px, pv, pa), (ex, ev, ea) = platform, ee_xy
    d, dv, da = ex - px, ev - pv, ea - pa
    norm2 = d[..., 0] ** 2 + d[..., 1] ** 2
    cross = d[..., 0] * dv[..., 1] - d[..., 1] * dv[..., 0]
    cross_d = d[..., 0] * da[..., 1] - d[..., 1] * da[..., 0]
    norm2_d = 2 * (d[..., 0] * dv[..., 0] + d[..., 1] * dv[..., 1])
    direction = np.arctan2(d[..., 1], d[..., 0])
    direction_d = cross / norm2
    direction_dd = (cross_d * norm2 - cross * norm2_d) / norm2**2
    th, th_d, th_dd = heading
    return wrap_angle(direction - th), direction_d - th_d, direction_dd - th_dd


def whole_body_state(
    platform: np.ndarray,
    heading: Profile,
    shoulder: Profile,
    elbow: Profile,
    reach: Profile,
    ee: Profile,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``q, qd, qdd`` (..., S, 6) from the platform positions and the arm's profiles.

    platform: (..., S, 2) positions of P (m); heading, shoulder, elbow: profiles (rad); reach:
    the rho profile (m); ee: the end-effector path's (S, 3) position, velocity and acceleration
    in ``map``. The platform's rates follow from moving along the heading at the speed that
    keeps ``|P - E| = rho`` (:func:`platform_speed`), the yaw from closing the triangle
    (:func:`yaw_profile`). Also returns where that speed is defined (..., S).
    """
    ee_pos, ee_vel, ee_acc = ee
    v, v_d, speed_ok = platform_speed(
        platform - ee_pos[:, :2], heading, reach, ee_vel[:, :2], ee_acc[:, :2]
    )
    th, th_d, th_dd = heading
    u = np.stack((np.cos(th), np.sin(th)), axis=-1)
    n = np.stack((-np.sin(th), np.cos(th)), axis=-1)
    platform_vel = v[..., None] * u
    platform_acc = v_d[..., None] * u + (v * th_d)[..., None] * n
    yaw = yaw_profile(
        (platform, platform_vel, platform_acc),
        (ee_pos[:, :2], ee_vel[:, :2], ee_acc[:, :2]),
        heading,
    )
    q = np.stack((platform[..., 0], platform[..., 1], th, yaw[0], shoulder[0], elbow[0]), -1)
    qd = np.stack(
        (platform_vel[..., 0], platform_vel[..., 1], th_d, yaw[1], shoulder[1], elbow[1]), -1
    )
    qdd = np.stack(
        (platform_acc[..., 0], platform_acc[..., 1], th_dd, yaw[2], shoulder[2], elbow[2]), -1
    )
    return q, qd, qdd, speed_ok


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi] [rad] (the one numpy copy; kernels/common.py has the
    compiled scalar one)."""
    return np.pi - np.mod(np.pi - np.asarray(angle, float), 2 * np.pi)
