"""The fake robot's motion (mobman_ros.nodes.execution), driven from messages, no ROS graph."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mobman_ros.core.handover import scenario_from_state, state_at
from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES
from mobman_ros.core.scenario import load_scenario
from mobman_ros.core.trajectory_set import JointSamples
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.executable_plan import ExecutablePlan
from mobman_ros.nodes.execution import PlanFollower, drive_arc
from mobman_ros.nodes.timeline import PublishedPlan
from mobman_ros.protocol.levels import Level

NS = 1_000_000_000
T0 = 1_700_000_000 * NS
TICK = NS // 50


@pytest.fixture(scope="module")
def paper(config_dir):
    scenario = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")
    return scenario, plan_scenario(scenario).plan


def executable(plan, robot, stamp, wheels=(0.0, 0.0), base=True) -> ExecutablePlan:
    """The plan as the fake robot receives it: through the three messages."""
    arm = cv.joint_trajectory_arrays(cv.arm_trajectory_msg(plan, stamp, "map"), ARM_JOINT_NAMES)
    wheel = cv.joint_trajectory_arrays(
        cv.wheel_trajectory_msg(plan, robot, stamp, "map", wheels), WHEEL_JOINT_NAMES
    )
    reference = cv.base_trajectory_arrays(cv.base_trajectory_msg(plan, stamp, "map"))
    return ExecutablePlan(stamp, arm, wheel, reference if base else None)


def run(follower: PlanFollower, until_ns: int, log: list | None = None) -> None:
    t = follower.time_ns
    while t < until_ns:
        t += TICK
        follower.step(t)
        if log is not None:
            log.append((t, follower.state.q.copy(), follower.state.wheel_angles.copy()))


def test_the_robot_and_the_planner_hold_one_reference_of_a_published_plan(paper):
    """The fake robot's plan (read back from the messages) and the planner's record of it
    (from the core plan) are one trajectory set: the same reference at every time, also
    at absolute times, where the robot's late-delivery shift moves it."""
    scenario, plan = paper
    wheels = (0.3, -0.2)
    robot_side = executable(plan, scenario.robot, T0, wheels)
    planner_side = PublishedPlan(T0, plan, *cv.wheel_motion(plan, scenario.robot, wheels))
    assert robot_side.end_ns == planner_side.end_ns == T0 + round(plan.duration * NS)
    times = np.linspace(-0.2, plan.duration + 0.2, 41)
    a, b = robot_side.reference_at(times), planner_side.trajectory.reference_at(times)
    for got, want in ((a.q, b.q), (a.qd, b.qd), (a.qdd, b.qdd), (a.wheel_angles, b.wheel_angles)):
        np.testing.assert_allclose(got, want, atol=1e-9)
    robot_side.shift_ns = NS // 4
    later = robot_side.reference_at_ns(T0 + NS // 4 + int(1.5 * NS)).q
    np.testing.assert_allclose(later, planner_side.trajectory.reference_at(1.5).q, atol=1e-9)
    assert robot_side.end_ns == planner_side.end_ns + NS // 4


def test_drive_arc_hand_values():
    np.testing.assert_allclose(
        drive_arc(np.zeros(3), math.pi / 2, math.pi / 2), [1, 1, math.pi / 2]
    )
    np.testing.assert_allclose(drive_arc(np.array([1.0, 2.0, math.pi]), 2.0, 0.0), [-1, 2, math.pi])


def test_constant_wheel_rates_drive_a_circle(paper):
    scenario, _ = paper
    robot = scenario.robot
    # w_r = 25, w_l = 15 rad/s: v = r (w_r + w_l) / 2 = 1 m/s, w = r (w_r - w_l) / track = 0.5
    t = np.linspace(0.0, 2 * math.pi / 0.5, 50)
    names = WHEEL_JOINT_NAMES
    wheels = JointSamples(
        t,
        np.outer(t, [25.0, 15.0]),
        np.tile([25.0, 15.0], (50, 1)),
        np.zeros((50, 2)),
        np.zeros((50, 2)),
        names,
    )
    arm = JointSamples(
        t,
        np.zeros((50, 3)),
        np.zeros((50, 3)),
        np.zeros((50, 3)),
        np.zeros((50, 3)),
        ARM_JOINT_NAMES,
    )
    follower = PlanFollower(robot, np.zeros(6), T0 - TICK)
    follower.offer(ExecutablePlan(T0, arm, wheels))
    log = []
    run(follower, T0 + int(t[-1] / 2 * NS), log)  # about half a turn
    end_time, q, _ = log[-1]
    turn = 0.5 * (end_time - T0) / NS  # radius v / w = 2 m about (0, 2)
    np.testing.assert_allclose(q[:3], [2 * math.sin(turn), 2 - 2 * math.cos(turn), turn], atol=1e-9)
    assert turn == pytest.approx(math.pi, abs=0.011)
    radius = np.hypot(np.array([s[1][0] for s in log]), np.array([s[1][1] for s in log]) - 2.0)
    np.testing.assert_allclose(radius, 2.0, atol=1e-9)


def test_the_paper_plan_is_tracked_within_a_centimetre_without_slip(paper):
    scenario, plan = paper
    follower = PlanFollower(scenario.robot, plan.q[0], T0 - 5 * TICK)
    follower.offer(executable(plan, scenario.robot, T0))
    run(follower, T0 + 6 * NS)
    done = [e for e in follower.events if e.state == "done"]
    assert len(done) == 1 and follower.current is None
    values = done[0].values
    assert values["ee_error_max_m"] < 0.01
    assert values["slip_max_m_s"] < 1e-3
    assert values["tracking_samples"] == pytest.approx(250, abs=2)
    ee = forward_kinematics(scenario.robot, follower.state.q)
    np.testing.assert_allclose(ee, [-2.0, 2.0, 2.0], atol=0.01)
    np.testing.assert_allclose(follower.state.arm, plan.q[-1, 3:], atol=1e-12)
    assert np.all(follower.state.twist == 0.0)


def test_a_start_beyond_tolerance_is_refused_and_the_robot_stays(paper):
    scenario, plan = paper
    q0 = plan.q[0].copy()
    q0[0] += 0.2
    follower = PlanFollower(scenario.robot, q0, T0 - TICK, tolerance=0.05)
    follower.offer(executable(plan, scenario.robot, T0))
    run(follower, T0 + NS)
    refused = [e for e in follower.events if e.state == "refused"]
    assert len(refused) == 1 and "0.2000 from the robot's" in refused[0].message
    np.testing.assert_array_equal(follower.state.q, q0)


def test_a_late_plan_from_rest_starts_on_arrival_behind_its_stamps(paper):
    """Late delivery (msg_docs/trajectories.md): the robot at rest at the plan's first state
    runs a plan from rest that arrives 1.5 s after its stamp from its arrival, whole."""
    scenario, plan = paper
    late = int(1.5 * NS)
    follower = PlanFollower(scenario.robot, plan.q[0], T0 + late - TICK // 2)
    follower.offer(executable(plan, scenario.robot, T0), T0 + late)
    queued = follower.events[-1]
    assert queued.level == Level.WARN and "1.500 s after its stamp" in queued.message
    assert queued.values["shift_s"] == pytest.approx(1.5)
    run(follower, T0 + late + int(plan.duration * NS) + NS)
    executing = next(e for e in follower.events if e.state == "executing")
    assert executing.values["joined_at_s"] == 0.0
    assert executing.values["shift_s"] == pytest.approx(1.5)
    done = [e for e in follower.events if e.state == "done"]
    assert len(done) == 1 and done[0].values["ee_error_max_m"] < 0.01
    np.testing.assert_allclose(follower.state.arm, plan.q[-1, 3:], atol=1e-12)


def test_a_late_plan_from_rest_is_refused_when_the_robot_is_elsewhere(paper):
    scenario, plan = paper
    q0 = plan.q[0].copy()
    q0[1] += 0.2
    follower = PlanFollower(scenario.robot, q0, T0 + NS)
    follower.offer(executable(plan, scenario.robot, T0), T0 + NS)
    run(follower, T0 + 2 * NS)
    refused = [e for e in follower.events if e.state == "refused"]
    assert len(refused) == 1 and "after its start" in refused[0].message
    np.testing.assert_array_equal(follower.state.q, q0)


def test_a_plan_that_is_over_is_refused(paper):
    """Later than max_delivery_delay, a plan from rest keeps its stamps: over, refused."""
    scenario, plan = paper
    follower = PlanFollower(scenario.robot, plan.q[0], T0 + 6 * NS, max_delivery_delay=5.0)
    with pytest.raises(Exception, match="ended"):
        follower.offer(executable(plan, scenario.robot, T0))


def test_handover_switches_at_the_stamp_without_a_jump(paper):
    """A plan from the state at t_h (positions and velocities) continues the motion."""
    scenario, first = paper
    robot = scenario.robot
    handover = T0 + int(2.0 * NS) + 7 * NS // 1000  # between ticks
    q, qd, _ = state_at(first, (handover - T0) / NS)
    waypoints = np.array([[-2.0, 2.3, 1.8]])  # joined to the current ee
    second = plan_scenario(scenario_from_state(scenario, q, waypoints, qd=qd)).plan
    assert second is not None
    np.testing.assert_allclose(second.q[0], q, atol=1e-9)
    follower = PlanFollower(robot, first.q[0], T0 - TICK)
    follower.offer(executable(first, robot, T0))
    log = []
    run(follower, T0 + NS, log)
    first_exec = executable(first, robot, T0)
    wheels = first_exec.wheels_at(np.array([(handover - T0) / NS]))[0][0]
    follower.offer(executable(second, robot, handover, wheels=wheels))
    run(follower, handover + int(second.duration * NS) + NS, log)
    states = [e.state for e in follower.events]
    assert states.count("preempted") == 1 and states[-1] == "done"
    assert follower.events[-1].values["ee_error_max_m"] < 0.01
    q_log = np.array([s[1] for s in log])
    dt = TICK / NS
    # no position or velocity jump: second differences stay within what the planned
    # accelerations allow (a 1 cm jump would give 1e-2)
    peak_qdd = np.max(np.abs(np.vstack((first.qdd, second.qdd))), axis=0)
    second_difference = np.abs(np.diff(q_log, n=2, axis=0))
    assert np.all(second_difference <= 1.5 * peak_qdd * dt**2 + 2e-4)
    times = np.array([s[0] for s in log])
    k = int(np.searchsorted(times, handover))  # the first tick after the switch
    elapsed = (times[k] - handover) / NS
    assert 0 < elapsed <= dt
    np.testing.assert_allclose(q_log[k], state_at(second, elapsed)[0], atol=2e-3)
    np.testing.assert_allclose(q_log[k], state_at(first, (times[k] - T0) / NS)[0], atol=2e-3)
    np.testing.assert_allclose(
        forward_kinematics(robot, follower.state.q), waypoints[-1], atol=0.01
    )


def test_a_stop_plan_is_executed_and_reported_stopping_then_stopped(paper):
    from mobman_ros.core.stopping import stop_plan

    scenario, plan = paper
    robot = scenario.robot
    follower = PlanFollower(robot, plan.q[0], T0)
    follower.offer(executable(plan, robot, T0 + TICK))
    run(follower, T0 + TICK + 2 * NS)
    # the planner's stop of the running plan, 2 s in, with the wheel angles the robot has then
    stop = stop_plan(plan, robot, 2.0, scenario.output_dt, 0.9)
    wheels = follower.state.wheel_angles.copy()
    stamp = T0 + TICK + 2 * NS
    assert follower.time_ns == stamp
    stopping = executable(stop.plan, robot, stamp, wheels)
    stopping.stop = True
    follower.events.clear()
    follower.offer(stopping)
    run(follower, stamp + NS)
    states = [e.state for e in follower.events]
    assert states[:3] == ["queued", "preempted", "stopping"], states
    assert states[-1] == "stopped"
    final = follower.events[-1]
    assert final.values["x"] == pytest.approx(stop.rest_pose[0], abs=1e-3)
    assert final.values["y"] == pytest.approx(stop.rest_pose[1], abs=1e-3)
    assert np.all(follower.state.twist == 0.0) and follower.current is None
    assert follower.status().state == "stopped"


def test_a_stop_announced_after_the_plan_started_still_reports_stopping(paper):
    from mobman_ros.core.stopping import stop_plan

    scenario, plan = paper
    robot = scenario.robot
    follower = PlanFollower(robot, plan.q[0], T0)
    follower.offer(executable(plan, robot, T0 + TICK))
    run(follower, T0 + TICK + NS)
    stop = stop_plan(plan, robot, 1.0, scenario.output_dt, 0.9)
    stamp = follower.time_ns
    follower.offer(executable(stop.plan, robot, stamp, follower.state.wheel_angles.copy()))
    run(follower, stamp + TICK)
    follower.events.clear()
    follower.mark_stop(stamp)
    assert [e.state for e in follower.events] == ["stopping"]
    run(follower, stamp + NS)
    assert follower.events[-1].state == "stopped"


def test_a_handover_after_a_late_start_keeps_the_shift_and_joins_without_a_jump(paper):
    """The planner plans the handover from its own timeline (the stamps); the robot, 1.5 s
    behind them, runs the new plan 1.5 s behind too: it switches in the planned state."""
    scenario, first = paper
    robot = scenario.robot
    late = int(1.5 * NS)
    handover = T0 + 2 * NS
    q, qd, _ = state_at(first, (handover - T0) / NS)
    second = plan_scenario(scenario_from_state(scenario, q, np.array([[-2.0, 2.3, 1.8]]), qd=qd))
    assert second.plan is not None
    follower = PlanFollower(robot, first.q[0], T0 + late - TICK // 2)
    follower.offer(executable(first, robot, T0), T0 + late)
    log = []
    run(follower, T0 + late + NS, log)
    wheels = executable(first, robot, T0).wheels_at(np.array([(handover - T0) / NS]))[0][0]
    follower.offer(executable(second.plan, robot, handover, wheels=wheels))
    queued = follower.events[-1]
    assert queued.values["shift_s"] == pytest.approx(1.5) and "as the plan it replaces" in (
        queued.message
    )
    run(follower, handover + late + int(second.plan.duration * NS) + NS, log)
    states = [e.state for e in follower.events]
    assert "refused" not in states and states.count("preempted") == 1 and states[-1] == "done"
    switch = next(
        e
        for e in follower.events
        if e.state == "executing" and e.values["plan"] == cv.stamp_text(handover)
    )
    assert switch.values["start_mismatch"] < 1e-3 and switch.values["joined_at_s"] == 0.0
    q_log = np.array([s[1] for s in log])
    peak_qdd = np.max(np.abs(np.vstack((first.qdd, second.plan.qdd))), axis=0)
    assert np.all(np.abs(np.diff(q_log, n=2, axis=0)) <= 1.5 * peak_qdd * (TICK / NS) ** 2 + 2e-4)


def test_a_late_handover_joins_under_way_or_is_refused(paper):
    """A handover plan that arrives after its start joins at ``now - start`` when the robot
    is then in the plan's state (within start_tolerance), else it is refused with the
    reason and the running plan goes on."""
    scenario, first = paper
    robot = scenario.robot
    handover = T0 + 2 * NS
    q, qd, _ = state_at(first, 2.0)
    second = plan_scenario(scenario_from_state(scenario, q, np.array([[-2.0, 2.3, 1.8]]), qd=qd))
    wheels = executable(first, robot, T0).wheels_at(np.array([2.0]))[0][0]
    for delay, joins in ((2 * TICK, True), (int(1.5 * NS), False)):
        follower = PlanFollower(robot, first.q[0], T0 - TICK)
        follower.offer(executable(first, robot, T0))
        run(follower, handover + delay)
        follower.offer(executable(second.plan, robot, handover, wheels=wheels))
        run(follower, handover + delay + 2 * TICK)
        states = [e.state for e in follower.events]
        if joins:
            assert follower.current.stamp_ns == handover and "refused" not in states
            executing = [e for e in follower.events if e.state == "executing"][-1]
            assert executing.values["joined_at_s"] == pytest.approx(delay / NS, abs=TICK / NS)
        else:
            refused = [e for e in follower.events if e.state == "refused"]
            assert len(refused) == 1 and "joined under way" in refused[0].message
            assert follower.current.stamp_ns == T0


def test_a_plan_at_the_end_of_a_shifted_plan_inherits_the_shift(paper):
    """make demo under load: the first plan ran 1.6 s behind its stamps, and the planner's
    handover time fell just past that plan's end by its stamps, so the new plan starts at
    rest at the first plan's end state. Arriving while the robot still runs the first plan,
    it takes that plan's shift and starts where the robot stops."""
    scenario, first = paper
    robot = scenario.robot
    late = int(1.6 * NS)
    end_state = first.q[-1]
    second = plan_scenario(
        scenario_from_state(scenario, end_state, np.array([[-2.4, 2.6, 1.6]]))
    ).plan
    assert second is not None
    follower = PlanFollower(robot, first.q[0], T0 + late - TICK // 2)
    follower.offer(executable(first, robot, T0), T0 + late)
    run(follower, T0 + late + int(3.5 * NS))
    stamp = T0 + int(first.duration * NS) + int(0.12 * NS)
    wheels = executable(first, robot, T0).wheels_at(np.array([first.duration]))[0][0]
    follower.offer(executable(second, robot, stamp, wheels=wheels), T0 + late + int(3.5 * NS))
    assert follower.events[-1].values["shift_s"] == pytest.approx(1.6)
    run(follower, stamp + late + int(second.duration * NS) + NS)
    states = [e.state for e in follower.events]
    assert "refused" not in states and states.count("done") == 2
