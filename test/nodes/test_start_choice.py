"""Where a plan starts (nodes/start_choice.py) and the planner's robot-state cache
(nodes/robot_state_cache.py), without ROS: messages built in-process, no node."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mobman_ros.core.handover import state_at
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES
from mobman_ros.core.scenario import load_scenario
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.robot_state_cache import RobotStateCache
from mobman_ros.nodes.start_choice import (
    HANDOVER,
    ROBOT_STATE,
    START_PARAMETERS,
    PathRequest,
    choose_start,
    handover_delays,
)
from mobman_ros.nodes.timeline import NS, PlanTimeline, PublishedPlan

T0 = 1_000 * NS
PATH = PathRequest(np.array([[0.5, 0.5, 1.2]]), None)


@pytest.fixture(scope="module")
def paper(config_dir):
    scenario = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")
    return scenario, plan_scenario(scenario).plan


def running(scenario, plan) -> PlanTimeline:
    timeline = PlanTimeline()
    timeline.add(PublishedPlan(T0, plan, *cv.wheel_motion(plan, scenario.robot, (1.0, 2.0))))
    return timeline


def test_a_running_plan_hands_over_from_its_state_at_now_plus_the_delay(paper):
    scenario, plan = paper
    robot = (np.zeros(6), np.zeros(2))  # ignored while a plan runs
    start = choose_start(scenario, PATH, running(scenario, plan), robot, T0 + NS, 0.5)
    assert start.kind == HANDOVER and start.handover_ns == T0 + int(1.5 * NS)
    q, qd, qdd = state_at(plan, 1.5)
    begins = start.scenario.start
    np.testing.assert_allclose([begins.x, begins.y, begins.heading], q[:3], atol=1e-12)
    assert begins.heading_rate == pytest.approx(qd[2], abs=1e-12) and begins.heading_rate != 0.0
    assert begins.heading_acceleration == pytest.approx(qdd[2], abs=1e-12)
    angles, rates, accelerations = cv.wheel_motion(plan, scenario.robot, (1.0, 2.0))
    at = int(np.searchsorted(plan.t, 1.5))
    assert plan.t[at] == pytest.approx(1.5)  # a sample: the wheel angles are published there
    np.testing.assert_allclose(start.wheel_angles, angles[at], atol=1e-9)
    # a detour keeps the handover its safety check assumed
    detour = PathRequest(PATH.waypoints, None, T0 + 2 * NS)
    start = choose_start(scenario, detour, running(scenario, plan), None, T0 + NS, 0.5)
    assert start.handover_ns == T0 + 2 * NS


def test_at_rest_the_robot_state_then_the_start_parameters(paper):
    scenario, plan = paper
    q = np.r_[3.0, -0.5, 0.3, plan.q[0, 3:]]
    start = choose_start(scenario, PATH, PlanTimeline(), (q, np.array([4.0, 5.0])), T0, 0.5)
    assert start.kind == ROBOT_STATE and start.handover_ns is None
    begins = start.scenario.start
    np.testing.assert_allclose([begins.x, begins.y, begins.heading], q[:3])
    assert begins.heading_rate == 0.0
    np.testing.assert_allclose(start.wheel_angles, [4.0, 5.0])
    start = choose_start(scenario, PATH, PlanTimeline(), None, T0, 0.5)
    assert start.kind == START_PARAMETERS and start.scenario.start == scenario.start
    np.testing.assert_allclose(start.scenario.waypoints[-1], PATH.waypoints[-1])
    # the end of the last plan is at rest: a request then plans from the robot, not a handover
    timeline = running(scenario, plan)
    after = T0 + int(plan.duration * NS) + 1
    assert choose_start(scenario, PATH, timeline, (q, np.zeros(2)), after, 0.5).kind == ROBOT_STATE


def test_with_a_goal_heading_the_start_heading_takes_the_short_turn(paper):
    scenario, plan = paper
    goal = scenario.with_changes(goal_heading=3.0)
    q = np.r_[3.0, -0.5, -3.0, plan.q[0, 3:]]  # -3.0 rad is 0.28 rad short of 3.0
    start = choose_start(goal, PATH, PlanTimeline(), (q, np.zeros(2)), T0, 0.5)
    assert start.scenario.start.heading == pytest.approx(-3.0 + 2 * math.pi)
    assert q[2] == -3.0  # the caller's array is left alone


def test_each_handover_retry_looks_twice_as_far_ahead():
    assert handover_delays(0.5, 2) == [0.5, 1.0, 2.0]
    assert handover_delays(1.0, 0) == [1.0]


def messages(frame="map", heading=0.4, names=ARM_JOINT_NAMES + WHEEL_JOINT_NAMES):
    odom = cv.odometry_msg(0, frame, "base_link", [1.0, 2.0, heading], [0.0, 0.0])
    joints = cv.joint_state_msg(0, names, [0.1, 0.2, 0.3, 4.0, 5.0][: len(names)], [], [])
    return odom, joints


def test_the_robot_state_is_fresh_only_when_both_topics_arrived_within_the_timeout():
    cache = RobotStateCache()
    odom, joints = messages()
    cache.on_odom(odom, T0)
    assert not cache.heard and cache.fresh(T0, 1.0, "map") is None and cache.pose() is None
    cache.on_joints(joints, T0 + NS // 2)
    q, wheels = cache.fresh(T0 + NS // 2, 1.0, "map")
    np.testing.assert_allclose(q, [1.0, 2.0, 0.4, 0.1, 0.2, 0.3], atol=1e-12)
    np.testing.assert_allclose(wheels, [4.0, 5.0])
    np.testing.assert_allclose(cache.pose(), [1.0, 2.0, 0.4], atol=1e-12)
    assert cache.fresh(T0 + NS + 1, 1.0, "map") is None  # odom is now 1 s old


def test_unusable_robot_state_names_its_reason_and_is_never_fresh():
    for (odom, joints), words in (
        (messages(frame="odom"), "frame 'odom'"),
        (messages(heading=math.nan), "non-finite"),
        (messages(names=("a", "b", "c")), "theta4"),
    ):
        cache = RobotStateCache()
        cache.on_odom(odom, T0)
        cache.on_joints(joints, T0)
        assert words in cache.problem("map"), cache.problem("map")
        assert cache.fresh(T0, 1.0, "map") is None
