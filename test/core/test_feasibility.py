"""Up-front refusals (core/feasibility.py) and the planner's failures in user terms."""

from __future__ import annotations

import numpy as np
import pytest

from mobman_ros.core.dynamics import actuator_torques
from mobman_ros.core.errors import BlockedError, GoalUnreachableError
from mobman_ros.core.failures import FailureKind, slowdown_for_torques
from mobman_ros.core.feasibility import goal_shoulder_hint, reachable_shoulders
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.scenario import load_scenario

ROBOT = RobotParams()


@pytest.fixture(scope="module")
def general():
    return load_scenario("config/scenarios/paper_mixed.yaml").with_changes(method="general")


def test_reachable_shoulders_agree_with_forward_kinematics():
    # every shoulder marked reachable (without margin) puts the end effector at the height
    height = np.array([0.6, 1.0, 2.4])
    shoulder, ok = reachable_shoulders(ROBOT, height, branch=1.0, margin=0.0)
    for row, z in zip(ok, height, strict=True):
        assert row.any()
        s = shoulder[row]
        sine = (z - ROBOT.column_length - np.sin(s)) / 1.0
        assert np.all(np.abs(sine) <= 1.0)
    # 3.1 m is above the arm's reach (l4 + l5 + l6 = 3): no shoulder
    assert not reachable_shoulders(ROBOT, np.array([3.1]), 1.0)[1].any()


def test_the_margin_only_adds_shoulders():
    height = np.linspace(-1.0, 3.0, 41)
    strict = reachable_shoulders(ROBOT, height, 1.0, margin=0.0)[1]
    relaxed = reachable_shoulders(ROBOT, height, 1.0)[1]
    assert np.all(relaxed >= strict)


def test_goal_shoulder_hint_names_the_range_that_reaches_the_end():
    hint = goal_shoulder_hint(ROBOT, 0.2, 1.0, goal=1.5)
    assert "goal shoulder 1.500 rad cannot reach" in hint and "set goal.shoulder" in hint
    assert goal_shoulder_hint(ROBOT, 1.0, 1.0, goal=0.0) == ""


def test_an_obstacle_over_the_path_is_refused_up_front(general):
    square = np.array([[-4.5, 0.5], [0.5, 0.5], [0.5, 4.5], [-4.5, 4.5]])
    scenario = general.with_changes(obstacles=(square,))
    with pytest.raises(BlockedError, match=r"obstacle 0 blocks every motion: at t = .* inside it"):
        plan_scenario(scenario)


def test_a_small_obstacle_is_not_refused_up_front(general):
    box = np.array([[-0.2, -0.45], [1.0, -0.45], [1.0, 0.75], [-0.2, 0.75]])
    PlanningProblem(general.with_changes(obstacles=(box,)))  # no refusal
    from mobman_ros.core.feasibility import check_request

    check_request(PlanningProblem(general.with_changes(obstacles=(box,))))


def test_a_path_point_no_shoulder_reaches_is_refused_up_front():
    # with the forearm pointing back (eq 45's branch -1) the elbow bound +-2.6 rad leaves
    # heights near the shoulder's out of reach for every shoulder angle; z = 2 is reachable
    from mobman_ros.core.feasibility import check_heights

    times = np.array([0.0, 1.0])
    points = np.array([[2.0, 0.0, 2.0], [1.0, 0.0, 1.0]])
    with pytest.raises(GoalUnreachableError, match=r"t = 1\.000 s is out of reach"):
        check_heights(ROBOT, times, points, branch=-1.0)
    check_heights(ROBOT, times, points, branch=1.0)  # reachable with the forearm forward
    check_heights(ROBOT, times, points[[0, 0]], branch=-1.0)


def test_slowdown_for_torques_is_exact_for_the_slowed_motion(general):
    plan = plan_scenario(general).plan
    zero = np.zeros_like(plan.qd)
    gravity = actuator_torques(ROBOT, plan.q, zero, zero)
    # bounds tighter than the plan's torques, but above what gravity alone needs
    limits = np.maximum(np.abs(plan.tau).max(0) * 0.8, np.abs(gravity).max(0) * 1.05 + 0.1)
    factor = slowdown_for_torques(gravity, plan.tau, limits)
    assert factor is not None and factor > 1.0
    slowed = actuator_torques(ROBOT, plan.q, plan.qd / factor, plan.qdd / factor**2)
    np.testing.assert_allclose(slowed, gravity + (plan.tau - gravity) / factor**2, atol=1e-9)
    assert np.all(np.abs(slowed) <= limits + 1e-9)
    assert np.max(np.abs(slowed) / limits) == pytest.approx(1.0, abs=1e-9)  # the least factor
    assert slowdown_for_torques(gravity, plan.tau, np.full(5, 1e-3)) is None  # gravity breaks


def test_a_path_too_fast_for_the_wheels_says_how_long_to_give_it(general):
    scenario = general.with_changes(
        waypoints=np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]]), duration=1.2
    )
    result = plan_scenario(scenario)
    assert not result.feasible
    assert result.failure.kind in (FailureKind.TORQUE_BOUND, FailureKind.NO_FEASIBLE_MOTION)
    if result.failure.kind is FailureKind.TORQUE_BOUND:
        assert "give the path at least" in result.message
        assert result.failure.needed_duration > 1.2
        assert "tau[" in result.message and "N m" in result.message


def test_a_goal_shoulder_that_cannot_reach_the_end_is_named_first(general):
    # the paper's method holds the goal shoulder fixed; the general method's is a gene
    scenario = general.with_changes(
        waypoints=np.array([[2.0, 0.0, 1.0], [-0.5, 1.0, 0.6]]),
        goal_shoulder=0.9,
        method="paper",
    )
    result = plan_scenario(scenario)
    assert not result.feasible
    assert result.message.startswith("the goal shoulder 0.900 rad cannot reach the path's end")
    assert "set goal.shoulder there" in result.message
    assert plan_scenario(scenario.with_changes(method="general")).feasible
