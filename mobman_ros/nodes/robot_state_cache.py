"""The planner's view of the robot: the latest ``odom`` and ``joint_states`` and whether a
plan may start from them (ROS-free: messages in, arrays out; the node only reports).

A state is *usable* when both messages are in ``frame_id``, name the arm joints and hold
finite values; it is *fresh* when both arrived (receive time, ns) within ``state_timeout``.
"""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from mobman_ros.core.errors import PlanningInputError
from mobman_ros.nodes import conversions as cv

NS = 1_000_000_000


class RobotStateCache:
    """The latest odom and joint_states with their receive times (ns)."""

    def __init__(self) -> None:
        self._odom: tuple[Odometry, int] | None = None
        self._joints: tuple[JointState, int] | None = None

    def on_odom(self, msg: Odometry, received_ns: int) -> None:
        self._odom = (msg, received_ns)

    def on_joints(self, msg: JointState, received_ns: int) -> None:
        self._joints = (msg, received_ns)

    @property
    def heard(self) -> bool:
        """Both topics have been heard at least once."""
        return self._odom is not None and self._joints is not None

    def pose(self) -> np.ndarray | None:
        """``[x, y, heading]`` (3,) of the last odom [m, rad], or None before both are heard."""
        return cv.odometry_pose(self._odom[0]) if self.heard else None

    def problem(self, frame_id: str) -> str | None:
        """Why the latest messages cannot start a plan (wrong frame, wrong joint names,
        non-finite values), or None when they can (or are not both heard yet)."""
        return self._converted(frame_id)[1]

    def fresh(
        self, now_ns: int, timeout_s: float, frame_id: str
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """``q`` (6,) and wheel angles (2,) when both messages arrived within ``timeout_s`` of
        ``now_ns`` and are usable; else None."""
        if not self.heard:
            return None
        if min(self._odom[1], self._joints[1]) < now_ns - timeout_s * NS:
            return None
        return self._converted(frame_id)[0]

    def _converted(self, frame_id: str) -> tuple[tuple[np.ndarray, np.ndarray] | None, str | None]:
        """The latest messages as ``(q, wheel angles)`` and None, or None and the reason they
        cannot be used; ``(None, None)`` before both are heard."""
        if not self.heard:
            return None, None
        odom, joints = self._odom[0], self._joints[0]
        if odom.header.frame_id != frame_id:
            return None, f"odom is in frame '{odom.header.frame_id}'; expected '{frame_id}'"
        try:
            return cv.robot_state(odom, joints), None
        except PlanningInputError as exc:
            return None, str(exc)
