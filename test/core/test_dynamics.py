"""Newton-Euler dynamics against hand-derived values, energy balance and Lagrange's equations.

Default robot (MODEL.md): m3 = 40 kg, Izz = 40 (1.4^2 + 1^2) / 12, m4 = 10, m5 = 5, m6 = 4 kg,
l4 = l5 = l6 = 1 m, r = 0.05 m, track = 1 m, g = 9.81. Hand quantities used below:
M = 59 kg the total mass, and S = m5 l5/2 + m6 (l5 + l6/2) = 8.5 kg m the arm's first
moment of mass along its direction when the arm is straight (theta6 = 0) and horizontal,
measured from the vertical through P (equally: from the shoulder).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mobman_ros.core.dynamics import (
    actuator_torques,
    generalized_forces,
    kinetic_energy,
    lateral_force,
    potential_energy,
    wheel_torques,
)
from mobman_ros.core.errors import ScenarioError
from mobman_ros.core.robot import RobotParams

ROBOT = RobotParams()
G = ROBOT.gravity
R_WHEEL = ROBOT.wheel_radius
TRACK = ROBOT.track
M_TOTAL = ROBOT.total_mass
L5, L6 = ROBOT.upper_arm_length, ROBOT.forearm_length
M5, M6 = ROBOT.upper_arm_mass, ROBOT.forearm_mass
S_ARM = M5 * L5 / 2 + M6 * (L5 + L6 / 2)  # 8.5 kg m
# The straight horizontal arm about the vertical through P: link 5 a rod from 0 to l5
# (m5 l5^2 / 3), link 6 a rod from l5 to l5 + l6 (m6 l6^2/12 + m6 (l5 + l6/2)^2, parallel
# axis), the column on the axis (0). = 5/3 + 4 (1/12 + 2.25) = 11 kg m^2 with defaults.
I_ARM_HORIZONTAL = M5 * L5**2 / 3 + M6 * (L6**2 / 12 + (L5 + L6 / 2) ** 2)
UP = math.pi / 2


def _states(headings, yaws, shoulder, elbow, x=0.3, y=-1.2):
    """(n, 6) configurations over the outer product of headings and yaws."""
    heading, yaw = np.meshgrid(np.asarray(headings, float), np.asarray(yaws, float))
    heading, yaw = heading.ravel(), yaw.ravel()
    n = heading.size
    return np.stack(
        [np.full(n, x), np.full(n, y), heading, yaw, np.full(n, shoulder), np.full(n, elbow)],
        axis=-1,
    )


HEADINGS = np.linspace(-3.0, 3.0, 7)
YAWS = [-1.3, 0.0, 0.4, 2.0]


def test_default_inertias_are_the_hand_values():
    assert M_TOTAL == pytest.approx(59.0)
    assert S_ARM == pytest.approx(8.5)
    assert I_ARM_HORIZONTAL == pytest.approx(11.0)
    assert ROBOT.yaw_inertia == pytest.approx(40 * (1.96 + 1.0) / 12)


def test_arm_straight_out_at_rest_holds_the_papers_shoulder_torque():
    q = _states(HEADINGS, YAWS, 0.0, 0.0)
    zero = np.zeros_like(q)
    tau = actuator_torques(ROBOT, q, zero, zero)
    generalized = generalized_forces(ROBOT, q, zero, zero)
    np.testing.assert_allclose(tau[:, 3], 83.39, atol=0.01)  # MODEL.md sanity figure
    np.testing.assert_allclose(tau[:, 3], G * S_ARM, rtol=1e-12)
    np.testing.assert_allclose(tau[:, 4], G * M6 * L6 / 2, rtol=1e-12)
    np.testing.assert_allclose(tau[:, [0, 1, 2]], 0.0, atol=1e-9)
    np.testing.assert_allclose(generalized[:, :4], 0.0, atol=1e-9)


def test_bent_arm_at_rest_holds_its_weight():
    # Static: tau5 = g (m5 l5/2 cos t5 + m6 (l5 cos t5 + l6/2 cos(t5+t6))),
    # tau6 = g m6 l6/2 cos(t5+t6) (horizontal lever arms of the centres of mass).
    shoulder, elbow = 0.7, -1.9
    q = _states(HEADINGS, YAWS, shoulder, elbow)
    zero = np.zeros_like(q)
    tau = actuator_torques(ROBOT, q, zero, zero)
    c5, c56 = math.cos(shoulder), math.cos(shoulder + elbow)
    np.testing.assert_allclose(tau[:, 3], G * (M5 * L5 / 2 * c5 + M6 * (L5 * c5 + L6 / 2 * c56)))
    np.testing.assert_allclose(tau[:, 4], G * M6 * L6 / 2 * c56)
    np.testing.assert_allclose(tau[:, :3], 0.0, atol=1e-9)


def _forward_push(q, accel):
    """qd = 0, qdd: the whole robot accelerating by ``accel`` along its heading."""
    qdd = np.zeros_like(q)
    qdd[:, 0] = accel * np.cos(q[:, 2])
    qdd[:, 1] = accel * np.sin(q[:, 2])
    return np.zeros_like(q), qdd


def test_forward_acceleration_with_arm_along_the_heading_splits_equally():
    # Arm straight out along the heading (yaw 0 or pi): every centre of mass lies on the
    # heading line through P, so the push M a has no moment about P: each wheel gives
    # r M a / 2, the ground nothing sideways. The inertial forces run along the arm, so
    # the shoulder and elbow only hold the weight.
    accel = 0.7
    q = _states(HEADINGS, [0.0, math.pi], 0.0, 0.0)
    qd, qdd = _forward_push(q, accel)
    tau = actuator_torques(ROBOT, q, qd, qdd)
    np.testing.assert_allclose(tau[:, 0], R_WHEEL * M_TOTAL * accel / 2)
    np.testing.assert_allclose(tau[:, 1], tau[:, 0])
    np.testing.assert_allclose(
        lateral_force(ROBOT, q, generalized_forces(ROBOT, q, qd, qdd)), 0.0, atol=1e-9
    )
    np.testing.assert_allclose(tau[:, 2], 0.0, atol=1e-9)
    np.testing.assert_allclose(tau[:, 3], G * S_ARM)
    np.testing.assert_allclose(tau[:, 4], G * M6 * L6 / 2)


def test_forward_acceleration_with_arm_straight_up():
    # Arm straight up: all mass on P's vertical, so again r M a / 2 per wheel and no yaw
    # torque. The shoulder must push the vertical arm forward: the moment about the
    # shoulder is sum m h z x (a t) = a S n (t heading, n its left normal), and
    # n . k = -cos(theta4), so tau5 = -a S cos(theta4); likewise tau6 = -a m6 l6/2 cos(theta4).
    accel = -1.3
    q = _states(HEADINGS, YAWS, UP, 0.0)
    qd, qdd = _forward_push(q, accel)
    tau = actuator_torques(ROBOT, q, qd, qdd)
    yaw = q[:, 3]
    np.testing.assert_allclose(tau[:, 0], R_WHEEL * M_TOTAL * accel / 2)
    np.testing.assert_allclose(tau[:, 1], tau[:, 0])
    np.testing.assert_allclose(
        lateral_force(ROBOT, q, generalized_forces(ROBOT, q, qd, qdd)), 0.0, atol=1e-9
    )
    np.testing.assert_allclose(tau[:, 2], 0.0, atol=1e-9)
    np.testing.assert_allclose(tau[:, 3], -accel * S_ARM * np.cos(yaw), atol=1e-9)
    np.testing.assert_allclose(tau[:, 4], -accel * M6 * L6 / 2 * np.cos(yaw), atol=1e-9)


def _spin(q, alpha):
    qdd = np.zeros_like(q)
    qdd[:, 2] = alpha
    return np.zeros_like(q), qdd


def test_yaw_acceleration_with_arm_straight_up_needs_only_the_platform_inertia():
    # Arm straight up: every rod lies on the spin axis (zero inertia about it), so
    # I_total = platform Izz; the centre of mass stays on the axis: no net force.
    alpha = 1.7
    q = _states(HEADINGS, YAWS, UP, 0.0)
    qd, qdd = _spin(q, alpha)
    tau = actuator_torques(ROBOT, q, qd, qdd)
    np.testing.assert_allclose(
        tau[:, 0] - tau[:, 1], 2 * R_WHEEL * ROBOT.yaw_inertia * alpha / TRACK
    )
    np.testing.assert_allclose(tau[:, 0] + tau[:, 1], 0.0, atol=1e-9)
    np.testing.assert_allclose(tau[:, 2:], 0.0, atol=1e-9)
    np.testing.assert_allclose(
        lateral_force(ROBOT, q, generalized_forces(ROBOT, q, qd, qdd)), 0.0, atol=1e-9
    )


def test_yaw_acceleration_with_arm_straight_out():
    # Arm straight and horizontal at yaw theta4: I_total = Izz + I_ARM_HORIZONTAL, the arm
    # joint needs I_ARM_HORIZONTAL alpha. The arm's centre of mass (first moment S) moves
    # along z x a = (-sin phi, cos phi): forward part -sin(theta4), left part cos(theta4),
    # so tau_r + tau_l = -r alpha S sin(theta4) and Nc = alpha S cos(theta4). Those
    # in-plane forces are parallel to the shoulder axis or along the arm: tau5 = g S.
    alpha = -0.9
    q = _states(HEADINGS, YAWS + [math.pi], 0.0, 0.0)
    qd, qdd = _spin(q, alpha)
    tau = actuator_torques(ROBOT, q, qd, qdd)
    yaw = q[:, 3]
    i_total = ROBOT.yaw_inertia + I_ARM_HORIZONTAL
    np.testing.assert_allclose(tau[:, 0] - tau[:, 1], 2 * R_WHEEL * i_total * alpha / TRACK)
    np.testing.assert_allclose(
        tau[:, 0] + tau[:, 1], -R_WHEEL * alpha * S_ARM * np.sin(yaw), atol=1e-9
    )
    np.testing.assert_allclose(tau[:, 2], I_ARM_HORIZONTAL * alpha)
    np.testing.assert_allclose(tau[:, 3], G * S_ARM)
    np.testing.assert_allclose(tau[:, 4], G * M6 * L6 / 2)
    np.testing.assert_allclose(
        lateral_force(ROBOT, q, generalized_forces(ROBOT, q, qd, qdd)),
        alpha * S_ARM * np.cos(yaw),
        atol=1e-9,
    )


def _circle(shoulder, yaws, radius=2.5, speed=1.2, centre=(0.4, -0.7)):
    """P on a counter-clockwise circle at constant speed, arm fixed relative to the platform.

    P = C + R (cos wt, sin wt), heading wt + pi/2, so the platform's left normal points at C.
    """
    omega = speed / radius
    t, yaw = np.meshgrid(np.linspace(0.0, 7.0, 9), np.asarray(yaws, float))
    t, yaw = t.ravel(), yaw.ravel()
    c, s = np.cos(omega * t), np.sin(omega * t)
    zero = np.zeros_like(t)
    q = np.stack(
        [
            centre[0] + radius * c,
            centre[1] + radius * s,
            omega * t + UP,
            yaw,
            zero + shoulder,
            zero,
        ],
        axis=-1,
    )
    qd = np.stack([-speed * s, speed * c, zero + omega, zero, zero, zero], axis=-1)
    qdd = np.stack([-speed * omega * c, -speed * omega * s, zero, zero, zero, zero], axis=-1)
    return q, qd, qdd, omega, radius


def test_circle_with_arm_over_p_needs_the_centripetal_force():
    q, qd, qdd, omega, radius = _circle(UP, YAWS)
    speed = omega * radius
    generalized = generalized_forces(ROBOT, q, qd, qdd)
    np.testing.assert_allclose(lateral_force(ROBOT, q, generalized), M_TOTAL * speed**2 / radius)
    tau = actuator_torques(ROBOT, q, qd, qdd)
    np.testing.assert_allclose(tau[:, :3], 0.0, atol=1e-9)


def test_circle_with_arm_straight_out():
    # Rigid rotation about C: each mass element needs w^2 (C - r). With the arm horizontal
    # at yaw theta4 (direction d, t . d = cos theta4, n . d = sin theta4):
    #   lateral  Nc = w^2 (M R - S sin theta4),  forward = -w^2 S cos theta4,
    #   about P  tau_p = tau4 = w^2 R S cos theta4 (s d x w^2 R n summed over the arm);
    # the rods' own spin is constant, and the shoulder only holds the weight.
    q, qd, qdd, omega, radius = _circle(0.0, YAWS + [math.pi / 2, math.pi])
    yaw = q[:, 3]
    w2 = omega**2
    generalized = generalized_forces(ROBOT, q, qd, qdd)
    np.testing.assert_allclose(
        lateral_force(ROBOT, q, generalized), w2 * (M_TOTAL * radius - S_ARM * np.sin(yaw))
    )
    tau = actuator_torques(ROBOT, q, qd, qdd)
    np.testing.assert_allclose(
        tau[:, 0] + tau[:, 1], -R_WHEEL * w2 * S_ARM * np.cos(yaw), atol=1e-9
    )
    np.testing.assert_allclose(generalized[:, 2], w2 * radius * S_ARM * np.cos(yaw), atol=1e-9)
    np.testing.assert_allclose(tau[:, 2], w2 * radius * S_ARM * np.cos(yaw), atol=1e-9)
    np.testing.assert_allclose(tau[:, 3], G * S_ARM)
    np.testing.assert_allclose(tau[:, 4], G * M6 * L6 / 2)


# --- energy and Lagrange ---------------------------------------------------------------
def _sines(seed, n_coords, t):
    """Sum-of-sines coordinates with analytic rates: three (n, n_coords) arrays."""
    rng = np.random.default_rng(seed)
    amp = rng.uniform(0.2, 0.8, (3, n_coords))
    freq = rng.uniform(0.3, 2.0, (3, n_coords))
    phase = rng.uniform(0, 2 * math.pi, (3, n_coords))
    offset = rng.uniform(-0.5, 0.5, n_coords)
    arg = t[:, None, None] * freq + phase
    pos = offset + (amp * np.sin(arg)).sum(axis=1)
    vel = (amp * freq * np.cos(arg)).sum(axis=1)
    acc = -(amp * freq**2 * np.sin(arg)).sum(axis=1)
    return pos, vel, acc


def _free_trajectory(t):
    return _sines(11, 6, t)


def _energy(q, qd):
    return kinetic_energy(ROBOT, q, qd) + potential_energy(ROBOT, q)


def _energy_rate(trajectory, t, h=1e-4):
    """d/dt(KE + PE) by central differences along an analytic trajectory."""
    q_plus, qd_plus, _ = trajectory(t + h)
    q_minus, qd_minus, _ = trajectory(t - h)
    return (_energy(q_plus, qd_plus) - _energy(q_minus, qd_minus)) / (2 * h)


def test_energy_rate_equals_generalized_power():
    t = np.linspace(0.0, 6.0, 121)
    q, qd, qdd = _free_trajectory(t)
    power = (generalized_forces(ROBOT, q, qd, qdd) * qd).sum(axis=-1)
    rate = _energy_rate(_free_trajectory, t)
    scale = np.abs(power).max()
    assert scale > 10.0  # a trajectory that really moves
    assert np.abs(rate - power).max() <= 1e-6 * scale


def _rolling_trajectory(t):
    """P along an analytic curve with xd > 0, heading = atan2(yd, xd): no sideways slip.

    x = 0.8 t + 0.3 sin(1.3 t), y = 0.5 sin(0.9 t) + 0.2 cos(1.7 t); the heading's rates
    follow from theta' = (x' y'' - y' x'') / (x'^2 + y'^2) and its derivative.
    """
    x1 = 0.8 + 0.39 * np.cos(1.3 * t)
    x2 = -0.507 * np.sin(1.3 * t)
    x3 = -0.6591 * np.cos(1.3 * t)
    y1 = 0.45 * np.cos(0.9 * t) - 0.34 * np.sin(1.7 * t)
    y2 = -0.405 * np.sin(0.9 * t) - 0.578 * np.cos(1.7 * t)
    y3 = -0.3645 * np.cos(0.9 * t) + 0.9826 * np.sin(1.7 * t)
    num, den = x1 * y2 - y1 * x2, x1**2 + y1**2
    num_d, den_d = x1 * y3 - y1 * x3, 2 * (x1 * x2 + y1 * y2)
    arm, arm_d, arm_dd = _sines(5, 3, t)
    q = np.column_stack(
        [
            0.8 * t + 0.3 * np.sin(1.3 * t),
            0.5 * np.sin(0.9 * t) + 0.2 * np.cos(1.7 * t),
            np.arctan2(y1, x1),
            arm,
        ]
    )
    qd = np.column_stack([x1, y1, num / den, arm_d])
    qdd = np.column_stack([x2, y2, (num_d * den - num * den_d) / den**2, arm_dd])
    return q, qd, qdd


def test_rolling_trajectory_energy_rate_equals_actuator_power():
    t = np.linspace(0.0, 6.0, 121)
    q, qd, qdd = _rolling_trajectory(t)
    heading = q[:, 2]
    sideways = -qd[:, 0] * np.sin(heading) + qd[:, 1] * np.cos(heading)
    np.testing.assert_allclose(sideways, 0.0, atol=1e-12)  # the construction rolls
    # The heading's analytic rates agree with its numerical derivatives.
    h = 1e-5
    (qp, qdp, _), (qm, qdm, _) = _rolling_trajectory(t + h), _rolling_trajectory(t - h)
    np.testing.assert_allclose((qp - qm) / (2 * h), qd, atol=1e-7)
    np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, atol=1e-6)

    speed = qd[:, 0] * np.cos(heading) + qd[:, 1] * np.sin(heading)
    wheel_right = (speed + TRACK / 2 * qd[:, 2]) / R_WHEEL
    wheel_left = (speed - TRACK / 2 * qd[:, 2]) / R_WHEEL
    rates = np.column_stack([wheel_right, wheel_left, qd[:, 3:]])
    actuator_power = (actuator_torques(ROBOT, q, qd, qdd) * rates).sum(axis=-1)
    generalized_power = (generalized_forces(ROBOT, q, qd, qdd) * qd).sum(axis=-1)
    rate = _energy_rate(_rolling_trajectory, t)
    scale = np.abs(actuator_power).max()
    assert scale > 10.0
    assert np.abs(rate - actuator_power).max() <= 1e-6 * scale
    assert np.abs(generalized_power - actuator_power).max() <= 1e-9 * scale


def _lagrangian_forces(q, qd, qdd, dt=1e-4, h_rate=1e-3, h_pos=1e-5):
    """Q = d/dt dT/dqd - dT/dq + dV/dq by finite differences of the energies (n, 6)."""
    eye = np.eye(6)

    def momentum(q_, qd_):  # dT/dqd: T is quadratic in qd, so central differences are exact
        return np.stack(
            [
                (
                    kinetic_energy(ROBOT, q_, qd_ + h_rate * e)
                    - kinetic_energy(ROBOT, q_, qd_ - h_rate * e)
                )
                / (2 * h_rate)
                for e in eye
            ],
            axis=-1,
        )

    def along(sign):  # the state dt later / earlier on the path with constant qdd
        return q + sign * dt * qd + 0.5 * dt**2 * qdd, qd + sign * dt * qdd

    momentum_rate = (momentum(*along(1)) - momentum(*along(-1))) / (2 * dt)
    lagrangian_slope = np.stack(
        [
            (
                (kinetic_energy(ROBOT, q + h_pos * e, qd) - potential_energy(ROBOT, q + h_pos * e))
                - (
                    kinetic_energy(ROBOT, q - h_pos * e, qd)
                    - potential_energy(ROBOT, q - h_pos * e)
                )
            )
            / (2 * h_pos)
            for e in eye
        ],
        axis=-1,
    )
    return momentum_rate - lagrangian_slope


def test_newton_euler_matches_lagrange_equations():
    # Every component, not just the power: a work-free (gyroscopic) error would pass the
    # energy tests but not this one.
    rng = np.random.default_rng(3)
    n = 40
    q = rng.uniform(-2.0, 2.0, (n, 6))
    qd = rng.normal(0.0, 1.0, (n, 6))
    qdd = rng.normal(0.0, 2.0, (n, 6))
    expected = _lagrangian_forces(q, qd, qdd)
    actual = generalized_forces(ROBOT, q, qd, qdd)
    np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-6 * np.abs(expected).max())


def test_other_robot_parameters_are_used():
    robot = RobotParams(
        platform_mass=25.0,
        platform_inertia=3.0,
        column_length=0.6,
        upper_arm_length=0.8,
        upper_arm_mass=3.0,
        forearm_length=0.5,
        forearm_mass=1.5,
        gravity=9.0,
        wheel_radius=0.1,
        track=0.6,
    )
    q = _states([0.3], [0.0], 0.0, 0.0)
    zero = np.zeros_like(q)
    s_arm = 3.0 * 0.4 + 1.5 * (0.8 + 0.25)
    assert actuator_torques(robot, q, zero, zero)[0, 3] == pytest.approx(9.0 * s_arm)
    _, qdd = _spin(q, 2.0)
    i_arm = 3.0 * 0.8**2 / 3 + 1.5 * (0.5**2 / 12 + 1.05**2)
    tau = actuator_torques(robot, q, zero, qdd)
    assert tau[0, 0] - tau[0, 1] == pytest.approx(2 * 0.1 * (3.0 + i_arm) * 2.0 / 0.6)


# --- batching and input checks -----------------------------------------------------------
def test_batched_calls_equal_elementwise_calls():
    rng = np.random.default_rng(7)
    q, qd, qdd = (rng.normal(size=(3, 4, 6)) for _ in range(3))
    generalized = generalized_forces(ROBOT, q, qd, qdd)
    tau = actuator_torques(ROBOT, q, qd, qdd)
    kinetic = kinetic_energy(ROBOT, q, qd)
    potential = potential_energy(ROBOT, q)
    lateral = lateral_force(ROBOT, q, generalized)
    wheels = wheel_torques(ROBOT, q, generalized)
    assert generalized.shape == (3, 4, 6) and tau.shape == (3, 4, 5)
    assert kinetic.shape == potential.shape == lateral.shape == (3, 4)
    assert wheels.shape == (3, 4, 2)
    for i in range(3):
        for j in range(4):
            one = generalized_forces(ROBOT, q[i, j], qd[i, j], qdd[i, j])
            assert one.shape == (6,)
            np.testing.assert_allclose(generalized[i, j], one, rtol=1e-13, atol=1e-12)
            np.testing.assert_allclose(
                tau[i, j], actuator_torques(ROBOT, q[i, j], qd[i, j], qdd[i, j]), atol=1e-12
            )
            np.testing.assert_allclose(kinetic[i, j], kinetic_energy(ROBOT, q[i, j], qd[i, j]))
            np.testing.assert_allclose(potential[i, j], potential_energy(ROBOT, q[i, j]))
            np.testing.assert_allclose(lateral[i, j], lateral_force(ROBOT, q[i, j], one))
    # actuator_torques is wheel_torques of generalized_forces plus the arm torques.
    np.testing.assert_allclose(tau[..., :2], wheels, atol=1e-12)
    np.testing.assert_allclose(tau[..., 2:], generalized[..., 3:], atol=1e-12)


def test_leading_axes_broadcast():
    rng = np.random.default_rng(8)
    q = rng.normal(size=6)
    qd = rng.normal(size=(4, 6))
    qdd = rng.normal(size=(2, 1, 6))
    out = generalized_forces(ROBOT, q, qd, qdd)
    assert out.shape == (2, 4, 6)
    np.testing.assert_allclose(out[1, 2], generalized_forces(ROBOT, q, qd[2], qdd[1, 0]))
    assert kinetic_energy(ROBOT, q, qd).shape == (4,)


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((3, 7)), 1.0])
def test_wrong_width_is_refused(bad):
    with pytest.raises(ScenarioError, match=r"\(\.\.\., 6\)"):
        generalized_forces(ROBOT, bad, np.zeros(6), np.zeros(6))


def test_unbroadcastable_batches_are_refused():
    with pytest.raises(ScenarioError, match="broadcast"):
        actuator_torques(ROBOT, np.zeros((3, 6)), np.zeros((4, 6)), np.zeros(6))
