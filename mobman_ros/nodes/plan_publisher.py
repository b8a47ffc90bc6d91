"""A plan's four latched messages (msg_docs/trajectories.md): built, stamped, published.

``base_trajectory``, ``planned_path``, ``arm_trajectory`` and ``wheel_trajectory`` carry one
stamp; the fake robot and the recorder take the four with that stamp as one plan. Messages
are built before the stamp is known (building takes milliseconds) and stamped just before
they go out, in that order, base first.
"""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import Path
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from mobman_ros.core.plan import Plan
from mobman_ros.core.robot import RobotParams
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.qos import LATCHED


class PlanPublisher:
    """The four plan publishers of a node, in publishing order."""

    def __init__(self, node: Node) -> None:
        self._base = node.create_publisher(MultiDOFJointTrajectory, "base_trajectory", LATCHED)
        self._path = node.create_publisher(Path, "planned_path", LATCHED)
        self._arm = node.create_publisher(JointTrajectory, "arm_trajectory", LATCHED)
        self._wheels = node.create_publisher(JointTrajectory, "wheel_trajectory", LATCHED)

    def build(
        self, plan: Plan, robot: RobotParams, frame_id: str, wheel_angles: np.ndarray, stamp_ns: int
    ) -> tuple[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The ``(publisher, message)`` pairs of ``plan`` stamped ``stamp_ns`` (restamped by
        :meth:`publish`), and its wheel motion (angles, rates, accelerations (S, 2)) from
        ``wheel_angles`` (2,) [rad]."""
        messages = (
            (self._base, cv.base_trajectory_msg(plan, stamp_ns, frame_id)),
            (self._path, cv.planned_path_msg(plan, stamp_ns, frame_id)),
            (self._arm, cv.arm_trajectory_msg(plan, stamp_ns, frame_id)),
            (
                self._wheels,
                cv.wheel_trajectory_msg(plan, robot, stamp_ns, frame_id, wheel_angles),
            ),
        )
        return messages, cv.wheel_motion(plan, robot, wheel_angles)

    @staticmethod
    def publish(messages: tuple, stamp_ns: int) -> None:
        """Stamp the built messages ``stamp_ns`` and publish them in order."""
        for publisher, msg in messages:
            cv.restamp(msg, stamp_ns)
            publisher.publish(msg)
