"""What the robot did, as recorded: odometry, joint states and the end-effector pose as
arrays in header-stamp order (ns since the epoch)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES, RobotParams
from mobman_ros.nodes import conversions as cv
from mobman_ros.review.bag_reader import BagContents, BagMessage
from mobman_ros.review.stamps import message_time_ns
from mobman_ros.review.topics import TOPIC_EE_POSE, TOPIC_JOINT_STATES, TOPIC_ODOM


@dataclass
class Executed:
    """The robot as recorded; each series None when its topic is missing.

    odom_t (E,) ns, odom_pose (E, 3) ``[x, y, heading]`` (heading unwrapped), odom_twist
    (E, 3) ``[v, lateral, yaw rate]`` (body frame); joints_t (J,) ns, arm (J, 3) theta4..6,
    wheels (J, 2) or None, effort (J, 5) ``[right, left, theta4, theta5, theta6]`` or None;
    ee_t (K,) ns, ee (K, 3) in map and ee_source ('/ee_pose' or 'forward kinematics').
    """

    odom_t: np.ndarray | None = None
    odom_pose: np.ndarray | None = None
    odom_twist: np.ndarray | None = None
    joints_t: np.ndarray | None = None
    arm: np.ndarray | None = None
    wheels: np.ndarray | None = None
    effort: np.ndarray | None = None
    ee_t: np.ndarray | None = None
    ee: np.ndarray | None = None
    ee_source: str = ""

    def last_ns(self) -> int | None:
        """The time of the last recorded sample of any series, or None without one."""
        ends = [
            int(t[-1]) for t in (self.odom_t, self.joints_t, self.ee_t) if t is not None and t.size
        ]
        return max(ends) if ends else None


def executed_motion(contents: BagContents, robot: RobotParams, notes: list[str]) -> Executed:
    """The recorded motion, each series in header-stamp order; without ``/ee_pose`` the
    end-effector is forward kinematics of ``/odom`` (interpolated) and ``/joint_states``."""
    out = Executed()
    odom = _by_stamp(contents.find(TOPIC_ODOM))
    if odom:
        out.odom_t = np.array([message_time_ns(m) for m in odom], dtype=np.int64)
        out.odom_pose = np.array(
            [
                [
                    m.msg.pose.pose.position.x,
                    m.msg.pose.pose.position.y,
                    cv.quaternion_yaw(m.msg.pose.pose.orientation),
                ]
                for m in odom
            ]
        )
        out.odom_pose[:, 2] = np.unwrap(out.odom_pose[:, 2])
        out.odom_twist = np.array(
            [
                [
                    m.msg.twist.twist.linear.x,
                    m.msg.twist.twist.linear.y,
                    m.msg.twist.twist.angular.z,
                ]
                for m in odom
            ]
        )
    joints = [
        m
        for m in _by_stamp(contents.find(TOPIC_JOINT_STATES))
        if all(n in m.msg.name for n in ARM_JOINT_NAMES)
    ]
    if joints:
        out.joints_t = np.array([message_time_ns(m) for m in joints], dtype=np.int64)
        out.arm = np.array([_named(m.msg, m.msg.position, ARM_JOINT_NAMES) for m in joints])
        if all(all(n in m.msg.name for n in WHEEL_JOINT_NAMES) for m in joints):
            out.wheels = np.array(
                [_named(m.msg, m.msg.position, WHEEL_JOINT_NAMES) for m in joints]
            )
        names = WHEEL_JOINT_NAMES + ARM_JOINT_NAMES
        if all(
            len(m.msg.effort) == len(m.msg.name) and all(n in m.msg.name for n in names)
            for m in joints
        ):
            out.effort = np.array([_named(m.msg, m.msg.effort, names) for m in joints])
    elif contents.find(TOPIC_JOINT_STATES):
        notes.append(f"{TOPIC_JOINT_STATES} has no {list(ARM_JOINT_NAMES)}: not used")
    ee = _by_stamp(contents.find(TOPIC_EE_POSE))
    if ee:
        out.ee_t = np.array([message_time_ns(m) for m in ee], dtype=np.int64)
        out.ee = np.array(
            [[m.msg.pose.position.x, m.msg.pose.position.y, m.msg.pose.position.z] for m in ee]
        )
        out.ee_source = TOPIC_EE_POSE
    elif out.odom_t is not None and out.joints_t is not None:
        pose = np.stack(
            [np.interp(out.joints_t, out.odom_t, out.odom_pose[:, j]) for j in range(3)], axis=-1
        )
        out.ee_t = out.joints_t
        out.ee = forward_kinematics(robot, np.hstack((pose, out.arm)))
        out.ee_source = "forward kinematics of /odom + /joint_states"
    return out


def _by_stamp(messages: list[BagMessage]) -> list[BagMessage]:
    return sorted(messages, key=message_time_ns)


def _named(msg: Any, values: Sequence[float], names: Sequence[str]) -> list[float]:
    index = {n: i for i, n in enumerate(msg.name)}
    return [float(values[index[n]]) if index[n] < len(values) else math.nan for n in names]
