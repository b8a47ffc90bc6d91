"""The safety decisions (nodes/safety.py), without ROS: a timeline, obstacles, a verdict."""

from __future__ import annotations

import numpy as np
import pytest

from mobman_ros.core.geometry import ObstacleSet
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.scenario import load_scenario
from mobman_ros.core.sweep import swept_collisions
from mobman_ros.nodes.safety import Action, SafetyMonitor, SafetySettings
from mobman_ros.nodes.timeline import NS, PlanTimeline, PublishedPlan
from mobman_ros.protocol.levels import Level

STAMP = 1_000 * NS


@pytest.fixture(scope="module")
def setup(config_dir):
    scenario = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")
    plan = plan_scenario(scenario).plan
    wheels = np.zeros((plan.t.size, 2))
    timeline = PlanTimeline()
    timeline.add(PublishedPlan(STAMP, plan, wheels, wheels, wheels))
    monitor = SafetyMonitor(scenario.robot, SafetySettings(output_dt=scenario.output_dt))
    return scenario, plan, timeline, monitor


def ahead(plan, t, side=0.8):
    """A square obstacle centred on the platform's position at plan time t."""
    k = int(np.argmin(np.abs(plan.t - t)))
    x, y = plan.q[k, :2]
    h = side / 2
    return ObstacleSet([[[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y + h]]])


def at(seconds: float) -> int:
    return STAMP + int(seconds * NS)


def test_a_clear_change_keeps_going(setup):
    _, plan, timeline, monitor = setup
    far = ObstacleSet([[[20.0, 20.0], [21.0, 20.0], [21.0, 21.0]]])
    verdict = monitor.on_obstacles(timeline, far, at(1.0), at(2.0))
    assert verdict.action is Action.KEEP_GOING and verdict.level == Level.OK
    assert "does not touch" in verdict.reason


def test_an_obstacle_behind_the_robot_keeps_going(setup):
    _, plan, timeline, monitor = setup
    verdict = monitor.on_obstacles(timeline, ahead(plan, 0.2, 0.3), at(3.5), at(4.5))
    assert verdict.action is Action.KEEP_GOING


def test_far_ahead_plans_a_detour_with_a_deadline(setup):
    _, plan, timeline, monitor = setup
    obstacles = ahead(plan, 3.8)
    verdict = monitor.on_obstacles(timeline, obstacles, at(1.0), at(2.0))
    assert verdict.action is Action.DETOUR
    assert verdict.detour_deadline_ns == at(2.0) - int(0.2 * NS)
    assert at(2.0) < verdict.contact_ns < at(3.8)
    # the fallback, queued on the robot with the decision: a stop 1 ns after the handover
    # (a detour stamped at the handover replaces it) that rests clear of the obstacle
    fallback = verdict.stop
    assert fallback is not None and fallback.stamp_ns == at(2.0) + 1
    assert monitor.stop_contact(fallback, obstacles) is None
    assert fallback.rest_ns > fallback.stamp_ns  # a real stop from motion, not a hold
    record = timeline.active(at(2.0))
    np.testing.assert_allclose(fallback.plan.q[0], record.state(at(2.0) + 1)[0], atol=1e-12)


def test_close_ahead_stops_before_it(setup):
    scenario, plan, timeline, monitor = setup
    obstacles = ahead(plan, 2.4)
    now = at(1.3)
    verdict = monitor.on_obstacles(timeline, obstacles, now, now + NS)
    assert verdict.action is Action.STOP and verdict.level == Level.WARN
    stop = verdict.stop
    assert stop.stamp_ns == now + int(monitor.settings.stop_lead * NS)
    assert stop.rest_ns < verdict.contact_ns
    assert monitor.stop_contact(stop, obstacles) is None
    r = scenario.robot
    s = stop.plan
    hit = swept_collisions(
        obstacles, s.t, s.q, s.qd, s.qdd, r.platform_length, r.platform_width
    ).first_contact()
    assert hit is None
    assert np.all(s.qd[-1] == 0.0)


def test_no_detour_allowed_stops(setup):
    _, plan, timeline, monitor = setup
    verdict = monitor.on_obstacles(timeline, ahead(plan, 3.8), at(1.0), None)
    assert verdict.action is Action.STOP


def test_an_obstacle_on_the_robot_is_an_emergency_stop(setup):
    _, plan, timeline, monitor = setup
    verdict = monitor.on_obstacles(timeline, ahead(plan, 2.0, 0.5), at(2.0), at(3.0))
    assert verdict.action is Action.EMERGENCY_STOP and verdict.level == Level.ERROR
    assert "fastest stop cannot avoid" in verdict.reason
    assert verdict.stop is not None and np.all(verdict.stop.plan.qd[-1] == 0.0)


def test_a_failed_replan_keeps_a_clear_plan_and_stops_a_blocked_one(setup):
    _, plan, timeline, monitor = setup
    clear = monitor.on_replan_failed(timeline, ObstacleSet([]), at(1.0), "no feasible motion")
    assert clear.action is Action.KEEP_GOING and clear.level == Level.WARN
    blocked = monitor.on_replan_failed(timeline, ahead(plan, 3.0), at(1.5), "no feasible motion")
    assert blocked.action in (Action.STOP, Action.EMERGENCY_STOP)


def test_at_rest_nothing_is_replanned(setup):
    _, plan, timeline, monitor = setup
    verdict = monitor.on_obstacles(timeline, ahead(plan, 1.0), at(10.0), at(11.0))
    assert verdict.action is Action.IDLE and verdict.level == Level.OK
    on_robot = monitor.on_obstacles(timeline, ahead(plan, plan.duration, 0.4), at(10.0), None)
    assert on_robot.action is Action.IDLE and on_robot.level == Level.ERROR


def test_a_detour_is_admitted_only_when_clear_and_on_time(setup):
    _, plan, timeline, monitor = setup
    wheels = np.zeros((plan.t.size, 2))
    obstacles = ahead(plan, 3.8)
    deadline = at(1.8)
    on_time_blocked = PublishedPlan(at(2.0), plan, wheels, wheels, wheels)
    assert not monitor.on_detour_published(on_time_blocked, obstacles, deadline)
    assert monitor.on_detour_published(on_time_blocked, ObstacleSet([]), deadline)
    late = PublishedPlan(at(3.0), plan, wheels, wheels, wheels)
    assert not monitor.on_detour_published(late, ObstacleSet([]), deadline)


def test_stop_of_a_plan_not_started_holds(setup):
    _, plan, timeline, monitor = setup
    stop = monitor.stop_at(timeline, STAMP - NS)
    assert stop.plan.t.size == 2 and np.all(stop.plan.qd == 0.0)
    np.testing.assert_allclose(stop.rest_pose, plan.q[0])


def test_the_detour_follows_the_rest_of_the_end_effector_path(setup):
    _, plan, timeline, monitor = setup
    waypoints, times = monitor.rest_of_path(timeline, at(2.0))
    assert times[0] == 0.0 and times[-1] == pytest.approx(plan.duration - 2.0)
    assert np.all(np.diff(times) > 0.0)
    k = int(np.argmin(np.abs(plan.t - 2.0)))
    np.testing.assert_allclose(waypoints[0], plan.ee_ref[k], atol=1e-9)
    np.testing.assert_allclose(waypoints[-1], plan.ee_ref[-1], atol=1e-12)
