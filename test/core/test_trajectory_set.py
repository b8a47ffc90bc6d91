"""One plan's sample arrays and its reference (mobman_ros/core/trajectory_set.py): samples
come back exactly at their times, between them the quintic that matches both ends, rates
are the derivatives of what they are the rates of, and the times and durations follow one
rule."""

from __future__ import annotations

import numpy as np
import pytest

from mobman_ros.core.handover import state_at
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.scenario import load_scenario
from mobman_ros.core.trajectory_set import (
    NS,
    JointSamples,
    MotionSamples,
    PathSamples,
    TrajectorySet,
)

STAMP = 1_700_000_000 * NS + 123_456_789
STEP = 1e-6  # s, central-difference step


def random_samples(rng: np.random.Generator, t: np.ndarray, width: int) -> tuple:
    return tuple(rng.normal(size=(t.size, width)) for _ in range(3))


@pytest.fixture
def trajectory() -> TrajectorySet:
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.05, 0.4, 12)) - 0.05  # uneven, starting near 0
    arm = JointSamples(t, *random_samples(rng, t, 3), rng.normal(size=(t.size, 3)))
    wheels = JointSamples(t, *random_samples(rng, t, 2), rng.normal(size=(t.size, 2)))
    base = MotionSamples(t, *random_samples(rng, t, 3))
    return TrajectorySet(STAMP, arm, wheels, base)


@pytest.fixture(scope="module")
def paper(config_dir):
    scenario = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")
    return scenario, plan_scenario(scenario).plan


def test_at_its_sample_times_the_reference_is_the_samples(trajectory):
    arm, wheels, base = trajectory.arm, trajectory.wheels, trajectory.base
    inner = arm.t[:-1]  # the last sample ends the last interval: equal to rounding
    ref = trajectory.reference_at(inner)
    for got, want in (
        (ref.arm, arm.positions),
        (ref.arm_rates, arm.velocities),
        (ref.arm_accelerations, arm.accelerations),
        (ref.wheel_angles, wheels.positions),
        (ref.wheel_rates, wheels.velocities),
        (ref.platform, base.positions),
        (ref.platform_rates, base.velocities),
        (ref.platform_accelerations, base.accelerations),
    ):
        np.testing.assert_array_equal(got, want[:-1])
    np.testing.assert_array_equal(ref.q, np.hstack((base.positions, arm.positions))[:-1])
    last = trajectory.reference_at(arm.t[-1])
    np.testing.assert_allclose(last.q[0], np.r_[base.positions[-1], arm.positions[-1]], atol=1e-9)
    np.testing.assert_allclose(
        last.qd[0], np.r_[base.velocities[-1], arm.velocities[-1]], atol=1e-9
    )


def test_between_samples_the_reference_is_the_quintic_matching_both_ends(trajectory):
    """On each interval q is one polynomial of degree 5 (a fit of degree 5 through 40 points
    leaves no residual, one of degree 4 does), ending at the next sample's values."""
    t = trajectory.arm.t
    for k in (0, 4, t.size - 2):
        inside = np.linspace(t[k], t[k + 1], 40)
        q = trajectory.reference_at(inside).q
        local = inside - t[k]
        for j in range(6):
            quintic = np.polynomial.polynomial.Polynomial.fit(local, q[:, j], 5)
            quartic = np.polynomial.polynomial.Polynomial.fit(local, q[:, j], 4)
            assert np.max(np.abs(quintic(local) - q[:, j])) < 1e-9
            assert np.max(np.abs(quartic(local) - q[:, j])) > 1e-6
        end = trajectory.reference_at(t[k + 1] - 1e-12)
        want = np.r_[trajectory.base.positions[k + 1], trajectory.arm.positions[k + 1]]
        np.testing.assert_allclose(end.q[0], want, atol=1e-9)


def test_rates_are_the_derivatives_of_the_quintic(trajectory):
    t = trajectory.arm.t
    mid = (t[:-1] + t[1:]) / 2  # away from the knots, where the quintic is smooth
    ref = trajectory.reference_at(mid)
    before, after = trajectory.reference_at(mid - STEP), trajectory.reference_at(mid + STEP)
    np.testing.assert_allclose(ref.qd, (after.q - before.q) / (2 * STEP), atol=1e-5)
    np.testing.assert_allclose(ref.qdd, (after.qd - before.qd) / (2 * STEP), atol=1e-5)
    wheels = (after.wheel_angles - before.wheel_angles) / (2 * STEP)
    np.testing.assert_allclose(ref.wheel_rates, wheels, atol=1e-5)


def test_times_are_clamped_to_the_samples(trajectory):
    t = trajectory.arm.t
    early, late = trajectory.reference_at([t[0] - 3.0, t[-1] + 3.0]).q
    np.testing.assert_array_equal(early, trajectory.reference_at(t[0]).q[0])
    np.testing.assert_array_equal(late, trajectory.reference_at(t[-1]).q[0])


def test_absolute_and_plan_relative_times_agree(trajectory):
    elapsed = 0.7315
    at_ns = trajectory.reference_at_ns(STAMP + int(elapsed * NS))
    np.testing.assert_allclose(at_ns.q, trajectory.reference_at(elapsed).q, atol=1e-8)
    times = STAMP + np.array([0, NS // 2, 2 * NS])
    np.testing.assert_array_equal(trajectory.elapsed(times), [0.0, 0.5, 2.0])


def test_efforts_are_linear_between_samples(trajectory):
    arm = trajectory.arm
    halfway = (arm.t[2] + arm.t[3]) / 2
    np.testing.assert_allclose(arm.effort_at(halfway), (arm.effort[2] + arm.effort[3]) / 2)
    np.testing.assert_array_equal(arm.effort_at(arm.t[-1] + 1.0), arm.effort[-1])
    angles, rates, effort = trajectory.wheels_at(np.array([arm.t[1], arm.t[2]]))
    np.testing.assert_array_equal(angles, trajectory.wheels.positions[1:3])
    np.testing.assert_array_equal(effort, trajectory.wheels.effort[2])


def test_the_duration_start_and_end_follow_one_rule(trajectory):
    assert trajectory.duration == trajectory.arm.t[-1]
    assert trajectory.start_ns == STAMP
    assert trajectory.end_ns == STAMP + round(trajectory.arm.t[-1] * NS)
    # the executed parts decide; the platform only without them; nothing, 0
    t = trajectory.arm.t
    stretched = MotionSamples(t * 2, *(trajectory.base.positions,) * 3)
    both = TrajectorySet(STAMP, trajectory.arm, trajectory.wheels, stretched)
    assert both.duration == t[-1]
    assert TrajectorySet(STAMP, base=stretched).duration == 2 * t[-1]
    assert TrajectorySet(STAMP).duration == 0.0 and TrajectorySet(STAMP).end_ns == STAMP


def test_the_planned_path_is_linear_and_its_rate_is_the_segment_slope():
    t = np.array([0.0, 1.0, 3.0])
    pose = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.5], [2.0, 2.0, 1.5]])
    path_only = TrajectorySet(STAMP, path=PathSamples(t, pose))
    ref = path_only.reference_at([0.0, 0.5, 1.0, 2.0, 3.0, 9.0])
    np.testing.assert_allclose(
        ref.platform,
        [[0, 0, 0], [0.5, 1, 0.25], [1, 2, 0.5], [1.5, 2, 1.0], [2, 2, 1.5], [2, 2, 1.5]],
    )
    slope_a, slope_b = [1.0, 2.0, 0.5], [0.5, 0.0, 0.5]
    np.testing.assert_allclose(ref.platform_rates, [slope_a] * 3 + [slope_b] * 3)
    assert ref.platform_accelerations is None and ref.q is None  # no arm, no accelerations
    assert path_only.platform()[0] is t
    base = MotionSamples(t, pose, pose, pose)
    assert TrajectorySet(STAMP, base=base, path=PathSamples(t, pose)).platform()[1] is pose


def test_a_set_without_a_part_has_no_reference_for_it(trajectory):
    arm_only = TrajectorySet(STAMP, arm=trajectory.arm)
    ref = arm_only.reference_at([0.1, 0.2])
    assert ref.platform is None and ref.q is None and ref.wheel_angles is None
    assert ref.arm.shape == (2, 3)
    assert arm_only.platform_at(0.1) is None and arm_only.platform() is None


def test_a_set_from_a_plan_gives_the_plans_own_interpolation(paper):
    """What the planner records of a published plan is the plan: at every time the
    reference is ``state_at`` of the plan, to the bit."""
    scenario, plan = paper
    s = plan.t.size
    wheels = np.linspace(0, 1, s)[:, None] * np.array([[1.0, 2.0]])
    trajectory = TrajectorySet.from_plan(STAMP, plan, wheels, wheels * 2, wheels * 3)
    assert trajectory.duration == plan.duration
    for elapsed in np.linspace(-0.5, plan.duration + 0.5, 37):
        ref = trajectory.reference_at(elapsed)
        for got, want in zip((ref.q, ref.qd, ref.qdd), state_at(plan, elapsed), strict=True):
            np.testing.assert_array_equal(got[0], want)
    np.testing.assert_array_equal(trajectory.arm.effort, plan.tau[:, 2:])
    np.testing.assert_array_equal(trajectory.wheels.effort, plan.tau[:, :2])
