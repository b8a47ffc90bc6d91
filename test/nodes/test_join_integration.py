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
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from sensor_msgs.msg import JointState

from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.robot import ARM_JOINT_NAMES, RobotParams
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes import status_names as sn

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def graph(launch, config_dir):
    graph = launch(
        [
            ("mobman_ros.nodes.planner_node", ["--params-file", str(config_dir / "planner.yaml")]),
            (
                "mobman_ros.nodes.fake_robot_node",
                ["--params-file", str(config_dir / "fake_robot.yaml")],
            ),
        ]
    )
    graph.probe.subscribe("joint_states", JointState)
    graph.probe.subscribe("odom", Odometry)
    graph.path_pub = graph.probe.publisher("ee_path", PathMsg)
    graph.wait_status(lambda s: cv.status_values(s).get("robot_state") == "fresh")
    yield graph
    graph.close()


def robot_event(graph, state, plan, since=0, timeout=30.0):
    def match(s):
        values = cv.status_values(s)
        robot = sn.ROBOT_EXECUTION.matches(s.name)
        return robot and values.get("state") == state and plan in s.message

    return graph.wait_status(match, since, timeout)


def test_offset_paths_are_joined_planned_and_executed(graph):
    here = np.array([2.0, 0.0, 1.0])  # the start parameters' end effector (robot at rest)
    for offset, target in ((0.05, [-2.0, 2.0, 2.0]), (0.40, [1.0, 0.5, 1.2])):
        first = here + np.array([0.0, offset, 0.0])
        mark = graph.mark()
        graph.path_pub.publish(cv.path_msg(np.array([first, target]), "map"))
        status = graph.wait_status(
            lambda s: sn.PLANNER_PLANNING.matches(s.name)
            and "published" in s.message
            or s.level == DiagnosticStatus.ERROR,
            mark,
            timeout=30.0,
        )
        assert status.level == DiagnosticStatus.OK, status.message
        values = cv.status_values(status)
        assert values["start"] == "robot state"
        assert float(values["duration_s"]) > 5.0  # the join's time is added to the path's
        parts = graph.wait_plan(values["plan"])
        arm = cv.joint_trajectory_arrays(parts["arm_trajectory"], ARM_JOINT_NAMES)
        q, _, _ = cv.whole_body_motion(cv.base_trajectory_arrays(parts["base_trajectory"]), arm)
        robot = RobotParams()
        np.testing.assert_allclose(forward_kinematics(robot, q[0]), here, atol=2e-3)
        done = cv.status_values(robot_event(graph, "done", values["plan"], mark))
        assert float(done["ee_error_max_m"]) < 0.01
        assert float(done["slip_max_m_s"]) < 1e-3
        here = forward_kinematics(robot, q[-1])
        np.testing.assert_allclose(here, target, atol=1e-6)
