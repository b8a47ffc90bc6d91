"""Across processes (issue 9): a path that starts away from the end effector is joined,
planned from the robot's state and executed by the fake robot.

planner_node and fake_robot_node as two processes on their default parameter files (method
general). The robot rests; each path starts 5 cm, then 40 cm, from where its end effector
is. The planner publishes a plan that lasts the join plus the path's duration and starts at
the robot's state; the fake robot executes it to its end within a centimetre and without
slip.
"""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.robot import ARM_JOINT_NAMES, RobotParams
from mobman_ros.nodes import conversions as cv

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
