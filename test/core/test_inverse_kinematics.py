"""Inverse kinematics under the nonholonomic constraint (MODEL.md, paper section 5, eq 45).

Round trips through forward kinematics, the platform step of the constraint, and every
rate against central differences along motions built here in closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mobman_ros.core.errors import UnreachableError
from mobman_ros.core.inverse_kinematics import (
    advance_platform,
    elbow_branch,
    elbow_from_height,
    platform_speed,
    reach_profile,
    start_configuration,
    yaw_profile,
)
from mobman_ros.core.kinematics import arm_height, arm_reach, forward_kinematics
from mobman_ros.core.robot import RobotParams
from support.differences import STEP, central
from support.robots import ROBOT, UNEQUAL, each_robot


def wrap(angle):
    return np.pi - np.mod(np.pi - np.asarray(angle, float), 2 * np.pi)


# ------------------------------------------------------------------ start configuration


def reachable_configurations(robot: RobotParams, rng: np.random.Generator, n: int) -> np.ndarray:
    """(m <= n, 6) configurations inside the bounds whose tip is ahead of the yaw axis."""
    q = np.column_stack(
        (
            rng.uniform(-3, 3, (n, 2)),
            rng.uniform(-math.pi, math.pi, n),
            rng.uniform(-1.5, 1.5, n),
            rng.uniform(-1.5, 1.5, n),
            rng.choice([-1, 1], n) * rng.uniform(0.05, 2.55, n),
        )
    )
    return q[arm_reach(robot, q[:, 4], q[:, 5]) >= 0.1]


@each_robot
def test_start_configuration_round_trips_through_forward_kinematics(robot):
    q = reachable_configurations(robot, np.random.default_rng(0), 300)
    assert len(q) > 150
    targets = forward_kinematics(robot, q)
    for row, target in zip(q, targets, strict=True):
        elbow = "up" if row[5] < 0 else "down"
        q0 = start_configuration(robot, tuple(row[:3]), target, elbow)
        np.testing.assert_allclose(forward_kinematics(robot, q0), target, atol=1e-9)
        np.testing.assert_allclose(q0, row, atol=1e-9)  # the unique solution on that branch


@each_robot
def test_start_configuration_other_elbow_is_the_mirrored_triangle(robot):
    # The other branch reflects the arm across the shoulder-tip line: theta6' = -theta6,
    # theta5' = theta5 + 2 beta, beta = atan2(l6 sin theta6, l5 + l6 cos theta6) (= theta6 for
    # equal links). It exists exactly when theta5' is inside the shoulder bounds.
    l5, l6 = robot.upper_arm_length, robot.forearm_length
    q = reachable_configurations(robot, np.random.default_rng(1), 300)
    (s_lo, s_hi) = robot.shoulder_limits
    solved = refused = 0
    for row, target in zip(q, forward_kinematics(robot, q), strict=True):
        other = "down" if row[5] < 0 else "up"
        beta = math.atan2(l6 * math.sin(row[5]), l5 + l6 * math.cos(row[5]))
        mirrored = row[4] + 2 * beta
        if s_lo <= mirrored <= s_hi:
            q0 = start_configuration(robot, tuple(row[:3]), target, other)
            np.testing.assert_allclose(forward_kinematics(robot, q0), target, atol=1e-9)
            assert (q0[5] <= 0) == (other == "up")
            np.testing.assert_allclose(q0[3:], [row[3], mirrored, -row[5]], atol=1e-9)
            solved += 1
        else:
            with pytest.raises(UnreachableError, match="shoulder"):
                start_configuration(robot, tuple(row[:3]), target, other)
            refused += 1
    assert solved > 50 and refused > 10  # both outcomes were exercised


def test_start_configuration_elbow_signs_on_a_hand_case():
    # tip at (1, 0, 2) from P = 0, heading 0: the arm folds to a right angle either way
    up = start_configuration(ROBOT, (0.0, 0.0, 0.0), np.array([1.0, 0.0, 2.0]), "up")
    down = start_configuration(ROBOT, (0.0, 0.0, 0.0), np.array([1.0, 0.0, 2.0]), "down")
    np.testing.assert_allclose(up, [0, 0, 0, 0, math.pi / 2, -math.pi / 2], atol=1e-12)
    np.testing.assert_allclose(down, [0, 0, 0, 0, 0, math.pi / 2], atol=1e-12)
    assert elbow_branch(up) == 1.0  # forearm points away from the shoulder: cos(0) >= 0
    assert elbow_branch(np.array([0, 0, 0, 0, 1.2, 1.5])) == -1.0  # forearm points back


@pytest.mark.parametrize(
    ("base", "target", "elbow", "match"),
    [
        pytest.param((0, 0, 0), (2.5, 0.0, 1.0), "up", "out of the arm's reach", id="too-far"),
        pytest.param((0, 0, 0), (0.0, 0.0, 2.5), "up", "out of the arm's reach", id="above-P"),
        pytest.param((0, 0, 0), (-1.5, 0.0, 1.0), "up", "yaw", id="behind-the-platform"),
        pytest.param((0, 0, 0), (0.2, 0.0, 1.0), "up", "elbow", id="folded-past-elbow-bound"),
        pytest.param((0, 0, 0), (0.3, 0.0, -0.9), "down", "shoulder", id="shoulder-bound"),
        pytest.param((0, 0, 0), (1.5, 0.0, 1.0), "sideways", "elbow", id="bad-elbow-name"),
        pytest.param((5, 5, 1), (2.0, 0.0, 1.0), "up", "reach", id="far-from-a-moved-base"),
    ],
)
def test_start_configuration_refuses_what_it_cannot_reach(base, target, elbow, match):
    with pytest.raises(UnreachableError, match=match):
        start_configuration(ROBOT, base, np.array(target), elbow)


def test_start_configuration_of_the_other_elbow_on_the_shoulder_case_is_fine():
    # the refused 'down' case above has an 'up' solution: the refusal is the bound, not reach
    q0 = start_configuration(ROBOT, (0, 0, 0), np.array([0.3, 0.0, -0.9]), "up")
    np.testing.assert_allclose(forward_kinematics(ROBOT, q0), [0.3, 0.0, -0.9], atol=1e-9)


# ------------------------------------------------------------------ eq 45 elbow


def shoulder_and_height(t: np.ndarray):
    """Closed-form shoulder (rad) and tip height (m) profiles with their rates."""
    shoulder = (0.3 + 0.4 * np.sin(t), 0.4 * np.cos(t), -0.4 * np.sin(t))
    height = (1.5 + 0.3 * np.cos(1.3 * t), -0.39 * np.sin(1.3 * t), -0.507 * np.cos(1.3 * t))
    return shoulder, height


@pytest.mark.parametrize("branch", [1.0, -1.0])
def test_elbow_from_height_gives_the_fk_height_on_its_branch(branch):
    t = np.linspace(0.0, 5.0, 101)
    shoulder, height = shoulder_and_height(t)
    elbow, valid = elbow_from_height(ROBOT, shoulder, height, branch)
    assert np.all(valid)
    np.testing.assert_allclose(arm_height(ROBOT, shoulder[0], elbow[0]), height[0], atol=1e-12)
    assert np.all(np.sign(np.cos(shoulder[0] + elbow[0])) == branch)


@pytest.mark.parametrize("branch", [1.0, -1.0])
def test_elbow_from_height_rates_match_central_differences(branch):
    t = np.linspace(0.0, 5.0, 101)

    def elbow_at(s):
        return elbow_from_height(ROBOT, *shoulder_and_height(s), branch)[0]

    _, vel, acc = elbow_at(t)
    np.testing.assert_allclose(vel, central(lambda s: elbow_at(s)[0], t), atol=1e-6)
    np.testing.assert_allclose(acc, central(lambda s: elbow_at(s)[1], t), atol=1e-6)


def test_elbow_from_height_flags_unreachable_heights_and_a_vertical_forearm():
    zeros = np.zeros(3)
    shoulder = (np.zeros(3), zeros, zeros)
    # sin(theta5 + theta6) = z - 1: 2.5 -> 1.5 (unreachable), 1.999 -> forearm nearly
    # vertical (cos 0.045 is fine), 1.9999 -> cos 0.014 < 0.02 (refused)
    height = (np.array([2.5, 1.999, 1.9999]), zeros, zeros)
    _, valid = elbow_from_height(ROBOT, shoulder, height, 1.0)
    np.testing.assert_array_equal(valid, [False, True, False])


def test_elbow_from_height_agrees_with_the_start_ik():
    q = reachable_configurations(ROBOT, np.random.default_rng(2), 60)
    q = q[np.abs(np.cos(q[:, 4] + q[:, 5])) > 0.05]  # eq 45 needs a forearm off the vertical
    assert len(q) > 20
    for row in q:
        zero = np.zeros(1)
        height = forward_kinematics(ROBOT, row)[2]
        elbow, valid = elbow_from_height(
            ROBOT, (row[4:5], zero, zero), (np.array([height]), zero, zero), elbow_branch(row)
        )
        assert valid[0]
        # the same angle modulo 2 pi (the value itself: see the test below)
        assert wrap(elbow[0][0] - row[5]) == pytest.approx(0.0, abs=1e-9)


def test_elbow_from_height_back_pointing_forearm_keeps_the_start_elbow():
    # q0 = [0, 0, 0, 0, 0, -2.5]: forearm at -2.5 rad, back and down; start IK gives it back
    target = forward_kinematics(ROBOT, np.array([0, 0, 0, 0, 0, -2.5]))
    q0 = start_configuration(ROBOT, (0, 0, 0), target, "up")
    assert q0[5] == pytest.approx(-2.5) and elbow_branch(q0) == -1.0
    zero = np.zeros(1)
    elbow, valid = elbow_from_height(
        ROBOT, (zero, zero, zero), (np.array([target[2]]), zero, zero), -1.0
    )
    assert valid[0]
    assert elbow[0][0] == pytest.approx(-2.5, abs=1e-9)  # got 3.783 = -2.5 + 2 pi


def test_reach_profile_is_the_reach_and_its_rates():
    t = np.linspace(0.0, 5.0, 81)

    def reach_at(s):
        shoulder = (0.2 + 0.5 * np.sin(s), 0.5 * np.cos(s), -0.5 * np.sin(s))
        elbow = (-1.0 + 0.3 * s**2, 0.6 * s, np.full_like(s, 0.6))
        return reach_profile(UNEQUAL, shoulder, elbow), shoulder[0], elbow[0]

    (rho, rho_d, rho_dd), shoulder, elbow = reach_at(t)
    np.testing.assert_allclose(rho, arm_reach(UNEQUAL, shoulder, elbow), atol=1e-15)
    np.testing.assert_allclose(rho_d, central(lambda s: reach_at(s)[0][0], t), atol=1e-6)
    np.testing.assert_allclose(rho_dd, central(lambda s: reach_at(s)[0][1], t), atol=1e-6)


# ------------------------------------------------------------------ the platform step


def test_advance_platform_hand_case():
    # P at the origin heading +x, tip at (3, 0), reach 1: the roots are 2 and 4, take 2
    position, valid = advance_platform(
        np.array([0.0, 0.0]), np.array(0.0), np.array([3.0, 0.0]), np.array(1.0)
    )
    assert valid
    np.testing.assert_allclose(position, [2.0, 0.0], atol=1e-15)
    # backwards: tip behind at (-3, 0): roots -2 and -4, take -2
    position, valid = advance_platform(
        np.array([0.0, 0.0]), np.array(0.0), np.array([-3.0, 0.0]), np.array(1.0)
    )
    np.testing.assert_allclose(position, [-2.0, 0.0], atol=1e-15)
    # already at the right distance: no step
    position, valid = advance_platform(
        np.array([1.0, 1.0]), np.array(0.7), np.array([1.0, 2.0]), np.array(1.0)
    )
    assert valid
    np.testing.assert_allclose(position, [1.0, 1.0], atol=1e-15)


def _random_steps(rng: np.random.Generator, n: int):
    position = rng.uniform(-3, 3, (n, 2))
    heading = rng.uniform(-math.pi, math.pi, n)
    ee = rng.uniform(-3, 3, (n, 2))
    u = np.stack((np.cos(heading), np.sin(heading)), -1)
    offset = ee - position
    to_line = np.abs(u[:, 0] * offset[:, 1] - u[:, 1] * offset[:, 0])  # tip to heading line
    return position, heading, ee, u, offset, to_line


def test_advance_platform_lands_at_distance_rho_along_the_heading():
    rng = np.random.default_rng(3)
    position, heading, ee, u, offset, to_line = _random_steps(rng, 500)
    reach = to_line + rng.uniform(0.01, 2.0, 500)
    new, valid = advance_platform(position, heading, ee, reach)
    assert new.shape == (500, 2) and np.all(valid)
    moved = new - position
    np.testing.assert_allclose(u[:, 0] * moved[:, 1] - u[:, 1] * moved[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(new - ee, axis=1), reach, rtol=1e-12, atol=1e-12)
    # the root of smallest magnitude: |P + d u - E| = rho, d = -b +- sqrt(b^2 - c)
    b = np.einsum("ni,ni->n", u, -offset)
    c = np.einsum("ni,ni->n", offset, offset) - reach**2
    roots = np.stack((-b - np.sqrt(b * b - c), -b + np.sqrt(b * b - c)), -1)
    smallest = roots[np.arange(500), np.argmin(np.abs(roots), axis=1)]
    np.testing.assert_allclose(np.einsum("ni,ni->n", moved, u), smallest, atol=1e-9)


def test_advance_platform_reports_no_root_when_the_circle_misses_the_line():
    rng = np.random.default_rng(4)
    position, heading, ee, _, _, to_line = _random_steps(rng, 300)
    keep = to_line > 0.02
    reach = to_line[keep] - rng.uniform(0.005, 0.015, keep.sum())
    new, valid = advance_platform(position[keep], heading[keep], ee[keep], reach)
    assert not np.any(valid)
    assert np.all(np.isfinite(new))
    # hand case: tip 3 m to the side of a platform heading +x, reach 1 m
    _, valid = advance_platform(
        np.array([0.0, 0.0]), np.array(0.0), np.array([0.0, 3.0]), np.array(1.0)
    )
    assert not valid


def test_advance_platform_broadcasts_one_tip_over_a_population():
    position = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]])
    new, valid = advance_platform(
        position, np.zeros(3), np.broadcast_to([3.0, 0.0], (3, 2)), np.full(3, 1.0)
    )
    assert np.all(valid)
    np.testing.assert_allclose(new, [[2.0, 0.0], [2.0, 0.0], [2.0, 0.0]], atol=1e-15)


# ------------------------------------------------------------------ platform speed and yaw


def constrained_motion(t: np.ndarray, reverse: bool = False):
    """An exact nonholonomic motion: P(t) in closed form, heading along its velocity.

    Returns the platform (P, Pd, Pdd) (S, 2), heading profile, tip ground profile
    (E, Ed, Edd) and the reach profile rho = |P - E| with its exact rates.
    """
    P = np.stack((1.0 + t + 0.3 * t**2, 0.5 * np.sin(t) - 0.2), -1)
    Pd = np.stack((1.0 + 0.6 * t, 0.5 * np.cos(t)), -1)
    Pdd = np.stack((np.full_like(t, 0.6), -0.5 * np.sin(t)), -1)
    speed2 = np.einsum("si,si->s", Pd, Pd)
    cross = Pd[:, 0] * Pdd[:, 1] - Pd[:, 1] * Pdd[:, 0]
    heading = np.arctan2(Pd[:, 1], Pd[:, 0]) + (np.pi if reverse else 0.0)
    heading_d = cross / speed2
    E = np.stack((8.0 + 0.5 * np.cos(0.7 * t), 0.2 + 0.3 * t), -1)
    Ed = np.stack((-0.35 * np.sin(0.7 * t), np.full_like(t, 0.3)), -1)
    Edd = np.stack((-0.245 * np.cos(0.7 * t), np.zeros_like(t)), -1)
    D, Dd, Ddd = P - E, Pd - Ed, Pdd - Edd
    rho = np.linalg.norm(D, axis=1)
    rho_d = np.einsum("si,si->s", D, Dd) / rho
    rho_dd = (np.einsum("si,si->s", Dd, Dd) + np.einsum("si,si->s", D, Ddd) - rho_d**2) / rho
    zeros = np.zeros_like(t)  # platform_speed does not use the heading's acceleration
    return (P, Pd, Pdd), (heading, heading_d, zeros), (E, Ed, Edd), (rho, rho_d, rho_dd)


@pytest.mark.parametrize("reverse", [False, True], ids=["forwards", "backwards"])
def test_platform_speed_is_the_speed_of_an_exact_constrained_motion(reverse):
    t = np.linspace(0.2, 3.0, 57)
    (P, Pd, Pdd), heading, (E, Ed, Edd), reach = constrained_motion(t, reverse)
    v, v_d, valid = platform_speed(P - E, heading, reach, Ed, Edd)
    assert np.all(valid)
    sign = -1.0 if reverse else 1.0
    speed = np.linalg.norm(Pd, axis=1)
    np.testing.assert_allclose(v, sign * speed, rtol=1e-12)
    np.testing.assert_allclose(v_d, sign * np.einsum("si,si->s", Pd, Pdd) / speed, rtol=1e-10)

    def v_at(s):
        (P, _, _), heading, (E, Ed, Edd), reach = constrained_motion(s, reverse)
        return platform_speed(P - E, heading, reach, Ed, Edd)[0]

    np.testing.assert_allclose(v_d, central(v_at, t), rtol=1e-6, atol=1e-7)


def test_platform_speed_is_invalid_with_the_arm_across_the_heading():
    # P - E perpendicular to the heading: no forward speed changes |P - E| to first order
    zeros = np.zeros(1)
    v, v_d, valid = platform_speed(
        np.array([[0.0, -1.0]]),
        (zeros, zeros, zeros),
        (np.ones(1), np.full(1, 0.1), zeros),
        np.zeros((1, 2)),
        np.zeros((1, 2)),
    )
    assert not valid[0]
    assert np.isfinite(v[0]) and np.isfinite(v_d[0])


def test_yaw_profile_closes_the_triangle_and_its_rates_match_differences():
    t = np.linspace(0.2, 3.0, 57)

    def yaw_at(s):
        platform, _, ee, _ = constrained_motion(s)
        # any heading: yaw_profile is pure geometry, the constraint does not enter
        heading = (0.3 + 0.4 * np.sin(2 * s), 0.8 * np.cos(2 * s), -1.6 * np.sin(2 * s))
        return yaw_profile(platform, ee, heading), platform[0], ee[0], heading[0]

    (yaw, yaw_d, yaw_dd), P, E, heading = yaw_at(t)
    direction = np.arctan2(E[:, 1] - P[:, 1], E[:, 0] - P[:, 0])
    np.testing.assert_allclose(wrap(yaw - (direction - heading)), 0.0, atol=1e-12)
    assert np.all((yaw > -np.pi) & (yaw <= np.pi))
    numeric = wrap(yaw_at(t + STEP)[0][0] - yaw_at(t - STEP)[0][0]) / (2 * STEP)
    np.testing.assert_allclose(yaw_d, numeric, atol=1e-6)
    np.testing.assert_allclose(yaw_dd, central(lambda s: yaw_at(s)[0][1], t), atol=1e-5)


def test_yaw_profile_wraps_to_minus_pi_plus_pi():
    zeros = np.zeros((1, 2))
    one = np.zeros(1)
    # tip straight behind the platform, heading 0: direction pi, yaw pi (not -pi)
    yaw = yaw_profile(
        (np.zeros((1, 2)), zeros, zeros),
        (np.array([[-1.0, 0.0]]), zeros, zeros),
        (one, one, one),
    )[0]
    assert yaw[0] == pytest.approx(np.pi)
    # heading 3, tip at direction -3: yaw = -6 wrapped = 2 pi - 6
    yaw = yaw_profile(
        (np.zeros((1, 2)), zeros, zeros),
        (np.array([[np.cos(-3.0), np.sin(-3.0)]]), zeros, zeros),
        (np.full(1, 3.0), one, one),
    )[0]
    assert yaw[0] == pytest.approx(2 * np.pi - 6.0)
