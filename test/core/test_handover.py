"""Handover: a new plan that starts from a running plan's state, in motion or at rest.

The running plan is the paper's mixed scenario (seed 0). The new plan must start exactly
at the handed-over state (positions and rates, 1e-9) and satisfy every plan invariant,
with the end-effector velocity of the handover in place of a start at rest.
"""

from __future__ import annotations

import numpy as np
import pytest

from mobman_ros.core.handover import JOIN_TOLERANCE, scenario_from_state, state_at
from mobman_ros.core.invariants import lateral_speed, plan_violations
from mobman_ros.core.kinematics import ee_velocity, forward_kinematics
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.scenario import load_scenario

NEW_PATHS = {
    "one-goal": [[-1.5, 1.8, 1.6]],
    "paper-goal": [[-2.0, 2.0, 2.0]],
    "two-points": [[0.0, 1.5, 1.8], [-1.5, 2.2, 1.5]],
}


@pytest.fixture(scope="module")
def template():
    return load_scenario("config/scenarios/paper_mixed.yaml")


@pytest.fixture(scope="module")
def running(template):
    result = plan_scenario(template)
    assert result.feasible, result.message
    return result.plan


# ------------------------------------------------------------------ state_at


def test_state_at_a_sample_time_is_that_row(running):
    for k in (0, 13, 40, len(running.t) - 1):
        q, qd, qdd = state_at(running, running.t[k])
        np.testing.assert_allclose(q, running.q[k], atol=1e-12)
        np.testing.assert_allclose(qd, running.qd[k], atol=1e-12)
        np.testing.assert_allclose(qdd, running.qdd[k], atol=1e-12)


def test_state_at_is_clamped_to_the_plan(running):
    before, after = state_at(running, -1.0), state_at(running, 99.0)
    for got, k in ((before, 0), (after, -1)):
        np.testing.assert_allclose(got[0], running.q[k], atol=1e-12)
        np.testing.assert_allclose(got[1], running.qd[k], atol=1e-12)


def test_state_at_between_samples_is_smooth_and_consistent(template, running):
    # rates between samples are the derivatives of the interpolated positions
    step = 1e-6
    for elapsed in (0.512, 1.337, 2.026, 3.99):
        q, qd, qdd = state_at(running, elapsed)
        q_plus, qd_plus, _ = state_at(running, elapsed + step)
        q_minus, qd_minus, _ = state_at(running, elapsed - step)
        np.testing.assert_allclose(qd, (q_plus - q_minus) / (2 * step), atol=1e-6)
        np.testing.assert_allclose(qdd, (qd_plus - qd_minus) / (2 * step), atol=1e-5)
        # and the interpolated state keeps the end-effector on the path (to 1 mm)
        on_path = template.path.sample(np.array([elapsed]))[0][0]
        assert np.linalg.norm(forward_kinematics(template.robot, q) - on_path) < 1e-3


# ------------------------------------------------------------------ scenario_from_state


def test_scenario_from_state_at_rest(template, running):
    q, _, _ = state_at(running, 5.0)
    s = scenario_from_state(template, q, np.array([[-1.0, 1.0, 1.5]]))
    assert (s.start.x, s.start.y, s.start.heading) == (q[0], q[1], q[2])
    assert s.start.elbow == ("up" if q[5] <= 0 else "down")
    assert (s.start.heading_rate, s.start.shoulder_rate) == (0.0, 0.0)
    assert s.start_ee_velocity == (0.0, 0.0, 0.0)
    # the current end-effector is prefixed to a path that starts elsewhere
    np.testing.assert_allclose(s.waypoints[0], forward_kinematics(template.robot, q))
    np.testing.assert_array_equal(s.waypoints[1], [-1.0, 1.0, 1.5])
    assert s.duration == template.duration
    longer = scenario_from_state(template, q, np.array([[-1.0, 1.0, 1.5]]), duration=3.0)
    assert longer.duration == 3.0


def test_scenario_from_state_joins_or_replaces_the_first_waypoint(template, running):
    q, _, _ = state_at(running, 2.0)
    here = forward_kinematics(template.robot, q)
    close = here + [0.5 * JOIN_TOLERANCE, 0.0, 0.0]
    s = scenario_from_state(template, q, np.array([close, [-1.5, 1.8, 1.6]]))
    assert s.waypoints.shape == (2, 3)  # replaced, not prefixed
    np.testing.assert_array_equal(s.waypoints[0], here)
    far = here + [2 * JOIN_TOLERANCE, 0.0, 0.0]
    s = scenario_from_state(template, q, np.array([far, [-1.5, 1.8, 1.6]]))
    assert s.waypoints.shape == (3, 3)
    np.testing.assert_array_equal(s.waypoints[0], here)


def test_scenario_from_state_shifts_stamps_for_the_join(template, running):
    q, _, _ = state_at(running, 2.0)
    points = np.array([[0.0, 1.5, 1.8], [-1.0, 1.8, 1.7], [-1.5, 2.2, 1.5]])
    s = scenario_from_state(template, q, points, times=np.array([1.0, 2.0, 4.0]))
    # one average segment (1.5 s) for the join, then the stamps from 0
    np.testing.assert_allclose(s.times, [0.0, 1.5, 2.5, 4.5])
    assert s.duration == pytest.approx(4.5)


# ------------------------------------------------------------------ the new plan


@pytest.fixture(scope="module", params=list(NEW_PATHS), ids=list(NEW_PATHS))
def handover(request, template, running):
    q, qd, _ = state_at(running, 2.0)
    scenario = scenario_from_state(template, q, np.array(NEW_PATHS[request.param]), qd=qd)
    result = plan_scenario(scenario)
    assert result.feasible, result.message
    return q, qd, scenario, result.plan


def test_handover_carries_the_running_state_and_its_velocity(handover, running):
    q, qd, scenario, _ = handover
    assert np.max(np.abs(qd)) > 0.05  # the robot is moving at 2 s
    assert scenario.start.heading_rate == qd[2] and scenario.start.shoulder_rate == qd[4]
    np.testing.assert_allclose(scenario.start_ee_velocity, ee_velocity(scenario.robot, q, qd))
    np.testing.assert_allclose(scenario.path.sample(np.array([0.0]))[1][0],
                               scenario.start_ee_velocity, atol=1e-12)  # fmt: skip


def test_new_plan_starts_exactly_at_the_handed_over_state(handover):
    q, qd, _, plan = handover
    np.testing.assert_allclose(plan.q[0], q, atol=1e-9)
    np.testing.assert_allclose(plan.qd[0], qd, atol=1e-9)
    np.testing.assert_allclose(plan.qd[-1], 0.0, atol=1e-9)


def test_new_plan_passes_every_invariant_with_the_handover_velocity(handover):
    q, _, scenario, plan = handover
    velocity = np.asarray(scenario.start_ee_velocity)
    assert plan_violations(plan, scenario.robot, q, None, start_ee_velocity=velocity) == []
    # the same plan judged as a plan from rest fails: its start rates are not zero
    problems = plan_violations(plan, scenario.robot, q)
    assert any("qd at the start is not zero" in p for p in problems)
    # and independently: on the path, no slip, ending at the new goal
    error = np.linalg.norm(forward_kinematics(scenario.robot, plan.q) - plan.ee_ref, axis=1)
    assert error.max() <= 1e-3
    peak = np.max(np.hypot(plan.qd[:, 0], plan.qd[:, 1]))
    assert np.max(np.abs(lateral_speed(plan.q, plan.qd))) <= 1e-3 * peak
    np.testing.assert_allclose(plan.ee_ref[-1], scenario.waypoints[-1], atol=1e-12)


def test_handover_at_rest_plans_from_rest(template, running):
    q, qd, _ = state_at(running, 5.0)
    np.testing.assert_allclose(qd, 0.0, atol=1e-9)
    scenario = scenario_from_state(template, q, np.array([[2.0, 0.5, 1.2]]), qd=qd)
    assert scenario.start_ee_velocity == (0.0, 0.0, 0.0)
    result = plan_scenario(scenario)
    assert result.feasible, result.message
    np.testing.assert_allclose(result.plan.q[0], q, atol=1e-9)
    assert plan_violations(result.plan, scenario.robot, q) == []
