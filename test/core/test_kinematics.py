"""Forward kinematics (eqs 43-45), the arm's position Jacobian and manipulability (eq 20).

Hand values use the default robot (MODEL.md): l4 = l5 = l6 = 1 m, so the shoulder is 1 m
above P and the arm reaches 2 m from it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mobman_ros.core.kinematics import (
    arm_height,
    arm_jacobian,
    arm_reach,
    ee_velocity,
    forward_kinematics,
    manipulability,
    manipulability_of,
)
from mobman_ros.core.robot import RobotParams
from support.robots import ROBOT, UNEQUAL, each_robot


def random_configurations(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 6) configurations: base anywhere, arm joints anywhere in (-pi, pi)."""
    q = rng.uniform(-math.pi, math.pi, (n, 6))
    q[:, :2] = rng.uniform(-5.0, 5.0, (n, 2))
    return q


def ee_in_platform_frame(robot: RobotParams, q: np.ndarray) -> np.ndarray:
    """End-effector relative to P, in the platform frame (x along the heading), (..., 3)."""
    world = forward_kinematics(robot, q)
    dx, dy = world[..., 0] - q[..., 0], world[..., 1] - q[..., 1]
    c, s = np.cos(q[..., 2]), np.sin(q[..., 2])
    return np.stack((c * dx + s * dy, -s * dx + c * dy, world[..., 2]), axis=-1)


# ------------------------------------------------------------------ forward kinematics


@pytest.mark.parametrize(
    ("q", "expected"),
    [
        pytest.param([0, 0, 0, 0, 0, 0], [2, 0, 1], id="arm-straight-ahead"),
        pytest.param([1, 2, 0, 0, 0, 0], [3, 2, 1], id="base-offset"),
        pytest.param([0, 0, math.pi / 2, 0, 0, 0], [0, 2, 1], id="heading-left"),
        pytest.param([0, 0, math.pi / 4, math.pi / 4, 0, 0], [0, 2, 1], id="heading-plus-yaw"),
        pytest.param([0, 0, 0, 0, math.pi / 2, 0], [0, 0, 3], id="arm-straight-up"),
        pytest.param([0, 0, 0, 0, 0, math.pi / 2], [1, 0, 2], id="forearm-up"),
        pytest.param([0, 0, 0, 0, 0, -math.pi / 2], [1, 0, 0], id="forearm-down"),
        pytest.param([0, 0, math.pi, 0, math.pi / 2, -math.pi / 2], [-1, 0, 2], id="backwards"),
    ],
)
def test_forward_kinematics_hand_values(q, expected):
    np.testing.assert_allclose(forward_kinematics(ROBOT, q), expected, atol=1e-12)


def test_forward_kinematics_is_the_sum_of_reach_and_height():
    rng = np.random.default_rng(0)
    q = random_configurations(rng, 50)
    ee = forward_kinematics(UNEQUAL, q)
    rho = arm_reach(UNEQUAL, q[:, 4], q[:, 5])
    np.testing.assert_allclose(np.hypot(ee[:, 0] - q[:, 0], ee[:, 1] - q[:, 1]), np.abs(rho))
    np.testing.assert_allclose(ee[:, 2], arm_height(UNEQUAL, q[:, 4], q[:, 5]))
    np.testing.assert_allclose(
        rho, 1.3 * np.cos(q[:, 4]) + 0.7 * np.cos(q[:, 4] + q[:, 5]), atol=1e-12
    )
    np.testing.assert_allclose(
        ee[:, 2], 0.8 + 1.3 * np.sin(q[:, 4]) + 0.7 * np.sin(q[:, 4] + q[:, 5]), atol=1e-12
    )


def test_forward_kinematics_broadcasts_over_leading_axes():
    rng = np.random.default_rng(1)
    q = random_configurations(rng, 12).reshape(3, 4, 6)
    ee = forward_kinematics(ROBOT, q)
    assert ee.shape == (3, 4, 3)
    np.testing.assert_array_equal(ee[2, 1], forward_kinematics(ROBOT, q[2, 1]))


# ------------------------------------------------------------------ Jacobian


@each_robot
def test_arm_jacobian_matches_central_differences_in_the_platform_frame(robot):
    rng = np.random.default_rng(2)
    q = random_configurations(rng, 40)
    jac = arm_jacobian(robot, q)
    assert jac.shape == (40, 3, 3)
    step = 1e-6
    for column, joint in enumerate((3, 4, 5)):
        plus, minus = q.copy(), q.copy()
        plus[:, joint] += step
        minus[:, joint] -= step
        numeric = (ee_in_platform_frame(robot, plus) - ee_in_platform_frame(robot, minus)) / (
            2 * step
        )
        np.testing.assert_allclose(jac[:, :, column], numeric, atol=1e-8)


def test_arm_jacobian_does_not_depend_on_the_base_pose():
    rng = np.random.default_rng(3)
    q = random_configurations(rng, 10)
    moved = q.copy()
    moved[:, :3] = rng.uniform(-3, 3, (10, 3))
    np.testing.assert_array_equal(arm_jacobian(ROBOT, q), arm_jacobian(ROBOT, moved))


def test_arm_jacobian_hand_value_straight_horizontal_arm():
    # Arm straight ahead: yaw swings the tip sideways by rho = 2, the shoulder lifts it
    # by 2, the elbow by 1; nothing moves it along x to first order.
    jac = arm_jacobian(ROBOT, np.zeros(6))
    np.testing.assert_allclose(jac, [[0, 0, 0], [2, 0, 0], [0, 2, 1]], atol=1e-12)


# ------------------------------------------------------------------ manipulability


@each_robot
def test_manipulability_closed_form_is_yoshikawa_measure(robot):
    rng = np.random.default_rng(4)
    q = random_configurations(rng, 60)
    jac = arm_jacobian(robot, q)
    yoshikawa = np.sqrt(np.linalg.det(jac @ np.swapaxes(jac, -1, -2)))  # eq 20
    np.testing.assert_allclose(manipulability(robot, q), yoshikawa, rtol=1e-9, atol=1e-12)
    rho = arm_reach(robot, q[:, 4], q[:, 5])
    closed = np.abs(
        robot.upper_arm_length * robot.forearm_length * np.sin(q[:, 5]) * rho
    )  # MODEL.md
    np.testing.assert_allclose(manipulability(robot, q), closed, rtol=1e-12)
    np.testing.assert_array_equal(
        manipulability(robot, q), manipulability_of(robot, q[:, 4], q[:, 5])
    )


def test_manipulability_vanishes_at_the_singularities():
    straight = np.array([0.0, 0.0, 0.0, 0.3, 0.4, 0.0])  # elbow straight
    over_axis = np.array([0.0, 0.0, 0.0, 0.3, math.pi / 2, 0.0])  # tip on the yaw axis
    assert manipulability(ROBOT, straight) == pytest.approx(0.0, abs=1e-15)
    assert manipulability(ROBOT, over_axis) == pytest.approx(0.0, abs=1e-15)


def test_max_manipulability_default_robot_hand_value():
    # l5 = l6 = 1: w = |sin e| |cos s + cos(s + e)| <= 2 |sin e| |cos(e/2)| (s = -e/2, in
    # bounds), = 4 sin(e/2) cos^2(e/2), maximal at cos^2(e/2) = 2/3: w_m = 8 / (3 sqrt 3).
    assert ROBOT.max_manipulability() == pytest.approx(8 / (3 * math.sqrt(3)), rel=1e-6)


def test_max_manipulability_hand_value_when_the_elbow_bound_is_active():
    # Elbow bound 0.5 < 1.231 (the free optimum): the best is at |e| = 0.5, s = -e/2.
    robot = RobotParams(elbow_limits=(-0.5, 0.5))
    assert robot.max_manipulability() == pytest.approx(
        4 * math.sin(0.25) * math.cos(0.25) ** 2, rel=1e-6
    )


@pytest.mark.parametrize(
    "robot",
    [
        ROBOT,
        UNEQUAL,
        RobotParams(shoulder_limits=(0.6, 1.2), elbow_limits=(-2.0, 0.4)),
        RobotParams(upper_arm_length=0.6, forearm_length=1.4, elbow_limits=(0.2, 2.9)),
    ],
    ids=["default", "unequal-links", "shoulder-bound-active", "one-sided-elbow"],
)
def test_max_manipulability_matches_a_brute_force_grid(robot):
    (s_lo, s_hi), (e_lo, e_hi) = robot.shoulder_limits, robot.elbow_limits
    s, e = np.meshgrid(np.linspace(s_lo, s_hi, 2001), np.linspace(e_lo, e_hi, 2001))
    grid_best = manipulability_of(robot, s, e).max()
    w_m = robot.max_manipulability()
    # never below what the grid finds (every grid point is allowed), and no more above it
    # than the grid's resolution allows (spacing < 2 mrad: w varies by < 1e-5 relative)
    assert w_m >= grid_best - 1e-12
    assert w_m <= grid_best * (1 + 1e-5)


# ------------------------------------------------------------------ end-effector velocity


def smooth_trajectory(rng: np.random.Generator):
    """A random smooth motion: a function t (S,) -> q, qd (S, 6), two sinusoids per joint."""
    amp = rng.uniform(0.2, 1.5, (2, 6))
    freq = rng.uniform(0.3, 2.0, (2, 6))
    phase = rng.uniform(0, 2 * math.pi, (2, 6))
    offset = rng.uniform(-1, 1, 6)

    def motion(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        arg = freq[:, None, :] * t[None, :, None] + phase[:, None, :]
        q = offset + np.sum(amp[:, None, :] * np.sin(arg), axis=0)
        qd = np.sum(amp[:, None, :] * freq[:, None, :] * np.cos(arg), axis=0)
        return q, qd

    return motion


@each_robot
def test_ee_velocity_matches_central_differences_of_fk(robot):
    motion = smooth_trajectory(np.random.default_rng(5))
    step = 1e-5
    t = np.linspace(0.0, 5.0, 201)
    q, qd = motion(t)
    q_plus, _ = motion(t + step)
    q_minus, _ = motion(t - step)
    numeric = (forward_kinematics(robot, q_plus) - forward_kinematics(robot, q_minus)) / (2 * step)
    velocity = ee_velocity(robot, q, qd)
    assert velocity.shape == (t.size, 3)
    np.testing.assert_allclose(velocity, numeric, atol=1e-7)


def test_ee_velocity_is_the_jacobian_plus_the_platform_motion():
    # v_ee = [xd, yd, 0] + heading_rate * (z x r) + R(theta3) J qd_arm: the same
    # velocity assembled from arm_jacobian in the platform frame.
    rng = np.random.default_rng(6)
    q = random_configurations(rng, 30)
    qd = rng.normal(size=(30, 6))
    r = forward_kinematics(ROBOT, q) - np.concatenate((q[:, :2], np.zeros((30, 1))), axis=1)
    jac = arm_jacobian(ROBOT, q)
    local = np.einsum("nij,nj->ni", jac, qd[:, 3:])
    c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
    world = np.stack((c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1]), -1)
    expected = np.stack(
        (
            qd[:, 0] - qd[:, 2] * r[:, 1] + world[:, 0],
            qd[:, 1] + qd[:, 2] * r[:, 0] + world[:, 1],
            local[:, 2],
        ),
        -1,
    )
    np.testing.assert_allclose(ee_velocity(ROBOT, q, qd), expected, atol=1e-12)
