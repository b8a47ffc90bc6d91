"""Across processes (issue 9): a path that starts away from the end effector is joined,
planned from the robot's state and executed by the fake robot.

planner_node and fake_robot_node as two processes on their default parameter files (method
general). The robot rests; each path starts 5 cm, then 40 cm, from where its end effector
is. The planner publishes a plan that lasts the join plus the path's duration and starts at
the robot's state; the fake robot executes it to its end within a centimetre and without
slip. Then new paths at random moments of a running plan hand over, and the robot executes
them without a refusal.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.robot import ARM_JOINT_NAMES, RobotParams
from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol import names as sn

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def graph(planner_and_robot):
    graph = planner_and_robot()
    yield graph
    graph.close()


def test_offset_paths_are_joined_planned_and_executed(graph):
    here = np.array([2.0, 0.0, 1.0])  # the start parameters' end effector (robot at rest)
    for offset, target in ((0.05, [-2.0, 2.0, 2.0]), (0.40, [1.0, 0.5, 1.2])):
        first = here + np.array([0.0, offset, 0.0])
        mark = graph.mark()
        graph.path_pub.publish(cv.path_msg(np.array([first, target]), "map"))
        status = graph.plan_outcome(mark, timeout=30.0)
        assert status.level == DiagnosticStatus.OK, status.message
        values = cv.status_values(status)
        assert values["start"] == "robot state"
        assert float(values["duration_s"]) > 5.0  # the join's time is added to the path's
        parts = graph.wait_plan(values["plan"])
        arm = cv.joint_trajectory_arrays(parts["arm_trajectory"], ARM_JOINT_NAMES)
        q, _, _ = cv.whole_body_motion(cv.base_trajectory_arrays(parts["base_trajectory"]), arm)
        robot = RobotParams()
        np.testing.assert_allclose(forward_kinematics(robot, q[0]), here, atol=2e-3)
        done = cv.status_values(graph.robot_event("done", values["plan"], mark, timeout=30.0))
        assert float(done["ee_error_max_m"]) < 0.01
        assert float(done["slip_max_m_s"]) < 1e-3
        here = forward_kinematics(robot, q[-1])
        np.testing.assert_allclose(here, target, atol=1e-6)


def _robot_ee(graph) -> np.ndarray:
    """The fake robot's end-effector position (3,), from its latest odom and joint_states."""
    pose = cv.odometry_pose(graph.probe.messages("odom")[-1])
    joints = graph.probe.messages("joint_states")[-1]
    arm = [joints.position[list(joints.name).index(n)] for n in ARM_JOINT_NAMES]
    return forward_kinematics(RobotParams(), np.r_[pose, arm])


def _random_target(rng: np.random.Generator, here: np.ndarray) -> np.ndarray:
    """A point 0.8 to 1.8 m from ``here`` over the ground, at a height of 0.8 to 1.6 m."""
    angle, distance = rng.uniform(-np.pi, np.pi), rng.uniform(0.8, 1.8)
    ground = here[:2] + distance * np.array([np.cos(angle), np.sin(angle)])
    return np.r_[ground, rng.uniform(0.8, 1.6)]


def test_a_path_at_a_random_moment_hands_over_and_the_robot_executes_it(graph):
    """Issue 9: mid-execution, a new path at a random (seeded) moment plans a handover that the
    robot executes without a refusal. Where the planner finds no handover plan the running plan
    goes on (issue 10), also without a refusal; at least one of the three trials hands over."""
    rng = np.random.default_rng(20261215)
    handovers = 0
    for _trial in range(3):
        mark = graph.mark()
        graph.robot_state_is("idle", mark, timeout=60.0)  # at rest, whatever ran before
        here = _robot_ee(graph)
        target = _random_target(rng, here)
        graph.path_pub.publish(cv.path_msg(np.array([here, target]), "map"))
        status = graph.plan_outcome(mark, timeout=30.0)
        assert status.level == DiagnosticStatus.OK, status.message
        running = cv.status_values(status)
        stamp = cv.time_ns(graph.wait_plan(running["plan"])["arm_trajectory"].header.stamp)
        graph.robot_event("executing", running["plan"], mark, timeout=30.0)
        moment = rng.uniform(0.3, float(running["duration_s"]) - 2.5)  # s into the plan
        time.sleep(max(0.0, (stamp + int(moment * 1e9) - time.time_ns()) / 1e9))
        asked = graph.mark()
        graph.path_pub.publish(cv.path_msg(np.array([target, _random_target(rng, target)]), "map"))
        outcome = graph.plan_outcome(asked, timeout=30.0)
        ending = running["plan"]
        if outcome.level == DiagnosticStatus.OK:
            assert cv.status_values(outcome)["start"] == "handover"
            handovers += 1
            ending = cv.status_values(outcome)["plan"]
            handover = cv.time_ns(graph.wait_plan(ending)["arm_trajectory"].header.stamp)
            # on a loaded machine the handover retries may look past the running plan's end:
            # the new plan then starts from its final rest, and the running one ends done
            runs_to_end = handover >= stamp + int(float(running["duration_s"]) * 1e9)
            graph.robot_event("done" if runs_to_end else "preempted", running["plan"], mark, 30.0)
        graph.robot_event("done", ending, mark, timeout=60.0)
        refused = [
            s.message
            for s in graph.statuses(mark)
            if sn.ROBOT_EXECUTION.matches(s.name) and cv.status_values(s).get("state") == "refused"
        ]
        assert not refused
    assert handovers >= 1
