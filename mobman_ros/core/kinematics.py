"""Forward kinematics, the arm's position Jacobian and manipulability (eqs 20, 43-45).

``q: (..., 6) [m, m, rad, rad, rad, rad]`` = ``[x, y, heading, yaw, shoulder, elbow]``;
end-effector positions are in the world frame ``map`` (metres).
"""

from __future__ import annotations

import numpy as np

from mobman_ros.core.robot import RobotParams


def arm_reach(robot: RobotParams, shoulder: np.ndarray, elbow: np.ndarray) -> np.ndarray:
    """Horizontal distance ``rho`` from the yaw axis to the end-effector, m (eqs 43-44)."""
    return robot.upper_arm_length * np.cos(shoulder) + robot.forearm_length * np.cos(
        shoulder + elbow
    )


def arm_height(robot: RobotParams, shoulder: np.ndarray, elbow: np.ndarray) -> np.ndarray:
    """End-effector height above the ground, m (eq 45, z_p = 0)."""
    return (
        robot.column_length
        + robot.upper_arm_length * np.sin(shoulder)
        + robot.forearm_length * np.sin(shoulder + elbow)
    )


def forward_kinematics(robot: RobotParams, q: np.ndarray) -> np.ndarray:
    """End-effector position in ``map`` (eqs 43-45).

    q: (..., 6) generalised coordinates. Returns (..., 3) [m].
    """
    q = np.asarray(q, dtype=float)
    rho = arm_reach(robot, q[..., 4], q[..., 5])
    direction = q[..., 2] + q[..., 3]
    return np.stack(
        (
            q[..., 0] + np.cos(direction) * rho,
            q[..., 1] + np.sin(direction) * rho,
            arm_height(robot, q[..., 4], q[..., 5]),
        ),
        axis=-1,
    )


def arm_jacobian(robot: RobotParams, q: np.ndarray) -> np.ndarray:
    """Position Jacobian of the arm in the platform frame, d(p_ee)/d[yaw, shoulder, elbow].

    q: (..., 6). Returns (..., 3, 3) [m/rad]; rows x, y, z of the platform frame
    (x along the heading), columns theta4, theta5, theta6.
    """
    q = np.asarray(q, dtype=float)
    l5, l6 = robot.upper_arm_length, robot.forearm_length
    yaw, shoulder, elbow = q[..., 3], q[..., 4], q[..., 5]
    rho = arm_reach(robot, shoulder, elbow)
    s56, c56 = np.sin(shoulder + elbow), np.cos(shoulder + elbow)
    rho_shoulder = -l5 * np.sin(shoulder) - l6 * s56
    rho_elbow = -l6 * s56
    cy, sy = np.cos(yaw), np.sin(yaw)
    jac = np.empty(q.shape[:-1] + (3, 3))
    jac[..., 0, 0], jac[..., 1, 0], jac[..., 2, 0] = -sy * rho, cy * rho, 0.0
    jac[..., 0, 1], jac[..., 1, 1] = cy * rho_shoulder, sy * rho_shoulder
    jac[..., 2, 1] = l5 * np.cos(shoulder) + l6 * c56
    jac[..., 0, 2], jac[..., 1, 2], jac[..., 2, 2] = cy * rho_elbow, sy * rho_elbow, l6 * c56
    return jac


def manipulability(robot: RobotParams, q: np.ndarray) -> np.ndarray:
    """Yoshikawa measure ``w = sqrt(det(J J^T))`` of eq 20, closed form ``|l5 l6 sin(theta6) rho|``.

    q: (..., 6). Returns (...) [m^3/rad^3].
    """
    q = np.asarray(q, dtype=float)
    return manipulability_of(robot, q[..., 4], q[..., 5])


def manipulability_of(robot: RobotParams, shoulder: np.ndarray, elbow: np.ndarray) -> np.ndarray:
    """``w = |l5 l6 sin(elbow) rho|`` from the shoulder and elbow angles (rad)."""
    rho = arm_reach(robot, shoulder, elbow)
    return np.abs(robot.upper_arm_length * robot.forearm_length * np.sin(elbow) * rho)


def ee_velocity(robot: RobotParams, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """End-effector velocity (..., 3) in ``map`` (m/s) from ``q, qd`` (..., 6), eqs 43-45."""
    l5, l6 = robot.upper_arm_length, robot.forearm_length
    direction, direction_d = q[..., 2] + q[..., 3], qd[..., 2] + qd[..., 3]
    th5, th56 = q[..., 4], q[..., 4] + q[..., 5]
    th5_d, th56_d = qd[..., 4], qd[..., 4] + qd[..., 5]
    rho = l5 * np.cos(th5) + l6 * np.cos(th56)
    rho_d = -l5 * np.sin(th5) * th5_d - l6 * np.sin(th56) * th56_d
    c, s = np.cos(direction), np.sin(direction)
    return np.stack(
        (
            qd[..., 0] + c * rho_d - s * rho * direction_d,
            qd[..., 1] + s * rho_d + c * rho * direction_d,
            l5 * np.cos(th5) * th5_d + l6 * np.cos(th56) * th56_d,
        ),
        axis=-1,
    )


def ee_acceleration(
    robot: RobotParams, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> np.ndarray:
    """End-effector acceleration (..., 3) in ``map`` (m/s^2) from ``q, qd, qdd`` (..., 6).

    The time derivative of :func:`ee_velocity` (eqs 43-45 differentiated twice).
    """
    l5, l6 = robot.upper_arm_length, robot.forearm_length
    phi, phi_d, phi_dd = q[..., 2] + q[..., 3], qd[..., 2] + qd[..., 3], qdd[..., 2] + qdd[..., 3]
    a, a_d, a_dd = q[..., 4], qd[..., 4], qdd[..., 4]
    b, b_d, b_dd = a + q[..., 5], a_d + qd[..., 5], a_dd + qdd[..., 5]
    rho = l5 * np.cos(a) + l6 * np.cos(b)
    rho_d = -l5 * np.sin(a) * a_d - l6 * np.sin(b) * b_d
    rho_dd = -l5 * (np.cos(a) * a_d**2 + np.sin(a) * a_dd) - l6 * (
        np.cos(b) * b_d**2 + np.sin(b) * b_dd
    )
    c, s = np.cos(phi), np.sin(phi)
    radial = rho_dd - rho * phi_d**2
    tangential = 2 * rho_d * phi_d + rho * phi_dd
    return np.stack(
        (
            qdd[..., 0] + c * radial - s * tangential,
            qdd[..., 1] + s * radial + c * tangential,
            l5 * (np.cos(a) * a_dd - np.sin(a) * a_d**2)
            + l6 * (np.cos(b) * b_dd - np.sin(b) * b_d**2),
        ),
        axis=-1,
    )
