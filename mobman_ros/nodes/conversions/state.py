"""The robot's state in and out (``nav_msgs/Odometry`` on ``odom``, ``sensor_msgs/JointState``
on ``joint_states``, the end-effector ``PoseStamped`` on ``ee_pose``).

``q`` (6,) is ``[x, y, heading, theta4, theta5, theta6]`` [m, m, rad, rad, rad, rad], the
pose in the planning frame; the odometry twist ``[v, w]`` (forward m/s, yaw rate rad/s) is
in the child (body) frame; wheel angles (2,) ``[right, left]`` rad.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from mobman_ros.core.errors import MessageError
from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES, RobotParams
from mobman_ros.nodes.conversions.poses import (
    quaternion_yaw,
    twist_msg,
    yaw_pitch_quaternion,
    yaw_quaternion,
)
from mobman_ros.nodes.conversions.stamps import header_msg


def odometry_msg(
    stamp_ns: int,
    frame_id: str,
    child_frame_id: str,
    pose: Sequence[float],
    twist: Sequence[float],
) -> Odometry:
    """Odometry of the platform: pose ``[x, y, heading]`` in ``frame_id``, twist ``[v, w]``
    (forward m/s, yaw rate rad/s) in ``child_frame_id``."""
    msg = Odometry(header=header_msg(stamp_ns, frame_id), child_frame_id=child_frame_id)
    msg.pose.pose.position = Point(x=float(pose[0]), y=float(pose[1]), z=0.0)
    msg.pose.pose.orientation = yaw_quaternion(float(pose[2]))
    msg.twist.twist = twist_msg(np.array([twist[0], 0.0, twist[1]], float))
    return msg


def odometry_pose(msg: Odometry) -> np.ndarray:
    """``[x, y, heading]`` (3,) of an Odometry (heading in (-pi, pi])."""
    p = msg.pose.pose
    return np.array([p.position.x, p.position.y, quaternion_yaw(p.orientation)])


def joint_state_msg(
    stamp_ns: int,
    names: Sequence[str],
    positions: Iterable[float],
    velocities: Iterable[float],
    effort: Iterable[float],
) -> JointState:
    """A ``JointState`` with all three arrays filled."""
    return JointState(
        header=header_msg(stamp_ns, ""),
        name=list(names),
        position=[float(v) for v in positions],
        velocity=[float(v) for v in velocities],
        effort=[float(v) for v in effort],
    )


def joint_positions(msg: JointState, names: Sequence[str]) -> np.ndarray:
    """Positions (len(names),) of the named joints; MessageError when one is missing."""
    index = {n: i for i, n in enumerate(msg.name)}
    missing = [n for n in names if n not in index or index[n] >= len(msg.position)]
    if missing:
        raise MessageError(f"joint_states lacks positions of {missing}")
    values = np.array([msg.position[index[n]] for n in names], dtype=float)
    if not np.all(np.isfinite(values)):
        raise MessageError(f"joint_states has non-finite positions for {list(names)}")
    return values


def robot_state(odom: Odometry, joints: JointState) -> tuple[np.ndarray, np.ndarray]:
    """The robot's ``q`` (6,) ``[x, y, heading, theta4, theta5, theta6]`` and its wheel angles
    (2,) ``[right, left]`` (zeros when joint_states has no wheel joints)."""
    pose = odometry_pose(odom)
    if not np.all(np.isfinite(pose)):
        raise MessageError("odom has a non-finite pose")
    q = np.concatenate((pose, joint_positions(joints, ARM_JOINT_NAMES)))
    try:
        wheels = joint_positions(joints, WHEEL_JOINT_NAMES)
    except MessageError:
        wheels = np.zeros(2)
    return q, wheels


def ee_pose_msg(robot: RobotParams, q: np.ndarray, stamp_ns: int, frame_id: str) -> PoseStamped:
    """End-effector pose from forward kinematics (eqs 43-45); its x axis along the forearm."""
    ee = forward_kinematics(robot, q)
    msg = PoseStamped(header=header_msg(stamp_ns, frame_id))
    msg.pose.position = Point(x=float(ee[0]), y=float(ee[1]), z=float(ee[2]))
    msg.pose.orientation = yaw_pitch_quaternion(float(q[2] + q[3]), float(q[4] + q[5]))
    return msg
