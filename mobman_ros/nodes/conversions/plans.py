"""A core ``Plan`` out as its four messages (msg_docs/trajectories.md).

One plan is published as an arm ``JointTrajectory`` (theta4..6), a wheel
``JointTrajectory`` (right_wheel, left_wheel), a base ``MultiDOFJointTrajectory`` (joint
``base``) and the platform's ``Path`` (``planned_path``), with the same ``header.stamp``,
the time the plan starts (integer ns), and the plan's samples as ``time_from_start`` (s).
Every ``JointTrajectoryPoint`` carries positions, velocities, accelerations and effort.
Poses in the planning frame ``frame_id`` (m, rad); the base twist in the body frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import Point, PoseStamped, Transform, Vector3
from nav_msgs.msg import Path
from trajectory_msgs.msg import (
    JointTrajectory,
    JointTrajectoryPoint,
    MultiDOFJointTrajectory,
    MultiDOFJointTrajectoryPoint,
)

from mobman_ros.core.plan import Plan
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES, RobotParams
from mobman_ros.nodes.conversions.poses import twist_msg, yaw_quaternion
from mobman_ros.nodes.conversions.stamps import duration_msg, header_msg, time_msg, time_ns

BASE_JOINT_NAME = "base"


def base_twist(plan: Plan) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame twist (S, 3) ``[v, lateral, yaw rate]`` and its time derivative (S, 3).

    ``v = xd cos(theta3) + yd sin(theta3)`` (forward, m/s), ``lateral = -xd sin(theta3) +
    yd cos(theta3)`` (the slip of eq 46, zero for a valid plan), yaw rate theta3d (rad/s);
    derivatives ``v_d = xdd cos + ydd sin + theta3d lateral``, ``lateral_d = -xdd sin + ydd
    cos - theta3d v``, theta3dd.
    """
    c, s = np.cos(plan.q[:, 2]), np.sin(plan.q[:, 2])
    xd, yd, wd = plan.qd[:, 0], plan.qd[:, 1], plan.qd[:, 2]
    xdd, ydd, wdd = plan.qdd[:, 0], plan.qdd[:, 1], plan.qdd[:, 2]
    forward = xd * c + yd * s
    lateral = -xd * s + yd * c
    twist = np.stack((forward, lateral, wd), axis=-1)
    rate = np.stack((xdd * c + ydd * s + wd * lateral, -xdd * s + ydd * c - wd * forward, wdd), -1)
    return twist, rate


def wheel_motion(
    plan: Plan, robot: RobotParams, start_angles: Sequence[float] = (0.0, 0.0)
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wheel angles, rates and accelerations (S, 2) ``[right, left]`` [rad, rad/s, rad/s^2].

    Rates ``w_r = (v + w track/2) / r``, ``w_l = (v - w track/2) / r`` (v forward speed, w
    yaw rate; the right wheel is at -y), accelerations likewise from ``v_d``, ``w_d``. Angles
    integrate the rates from ``start_angles`` with the trapezoid rule plus the end
    correction ``h^2 (a_0 - a_1) / 12``, which is exact for the quintic Hermite interpolant
    of (angle, rate, acceleration) that a follower uses between samples.
    """
    twist, rate = base_twist(plan)
    half, r = robot.track / 2.0, robot.wheel_radius
    rates = np.stack(
        ((twist[:, 0] + half * twist[:, 2]) / r, (twist[:, 0] - half * twist[:, 2]) / r), -1
    )
    accelerations = np.stack(
        ((rate[:, 0] + half * rate[:, 2]) / r, (rate[:, 0] - half * rate[:, 2]) / r), -1
    )
    h = np.diff(plan.t)[:, None]
    steps = (
        h * (rates[:-1] + rates[1:]) / 2.0 + h**2 * (accelerations[:-1] - accelerations[1:]) / 12.0
    )
    angles = np.vstack((np.zeros(2), np.cumsum(steps, axis=0))) + np.asarray(start_angles, float)
    return angles, rates, accelerations


def _joint_trajectory(
    names: Sequence[str],
    t: np.ndarray,
    columns: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    stamp_ns: int,
    frame_id: str,
) -> JointTrajectory:
    msg = JointTrajectory(header=header_msg(stamp_ns, frame_id), joint_names=list(names))
    pos, vel, acc, eff = (np.asarray(c, float) for c in columns)
    msg.points = [
        JointTrajectoryPoint(
            positions=pos[k].tolist(),
            velocities=vel[k].tolist(),
            accelerations=acc[k].tolist(),
            effort=eff[k].tolist(),
            time_from_start=duration_msg(float(t[k])),
        )
        for k in range(t.size)
    ]
    return msg


def arm_trajectory_msg(plan: Plan, stamp_ns: int, frame_id: str) -> JointTrajectory:
    """theta4..6 positions, rates, accelerations and Newton-Euler torques (N m) of a plan."""
    columns = (plan.q[:, 3:6], plan.qd[:, 3:6], plan.qdd[:, 3:6], plan.tau[:, 2:5])
    return _joint_trajectory(ARM_JOINT_NAMES, plan.t, columns, stamp_ns, frame_id)


def wheel_trajectory_msg(
    plan: Plan,
    robot: RobotParams,
    stamp_ns: int,
    frame_id: str,
    start_angles: Sequence[float] = (0.0, 0.0),
) -> JointTrajectory:
    """Right and left wheel angle, rate, acceleration (:func:`wheel_motion`) and torque."""
    angles, rates, accelerations = wheel_motion(plan, robot, start_angles)
    columns = (angles, rates, accelerations, plan.tau[:, 0:2])
    return _joint_trajectory(WHEEL_JOINT_NAMES, plan.t, columns, stamp_ns, frame_id)


def base_trajectory_msg(plan: Plan, stamp_ns: int, frame_id: str) -> MultiDOFJointTrajectory:
    """Platform pose in ``frame_id`` (z = 0, yaw quaternion), body twist and its derivative."""
    twist, rate = base_twist(plan)
    msg = MultiDOFJointTrajectory(
        header=header_msg(stamp_ns, frame_id), joint_names=[BASE_JOINT_NAME]
    )
    for k in range(plan.t.size):
        x, y, heading = (float(v) for v in plan.q[k, :3])
        transform = Transform(
            translation=Vector3(x=x, y=y, z=0.0), rotation=yaw_quaternion(heading)
        )
        msg.points.append(
            MultiDOFJointTrajectoryPoint(
                transforms=[transform],
                velocities=[twist_msg(twist[k])],
                accelerations=[twist_msg(rate[k])],
                time_from_start=duration_msg(float(plan.t[k])),
            )
        )
    return msg


def planned_path_msg(plan: Plan, stamp_ns: int, frame_id: str) -> Path:
    """The platform's path: pose of P (z = 0, heading) at each sample, stamped
    ``stamp + t``."""
    msg = Path(header=header_msg(stamp_ns, frame_id))
    for k in range(plan.t.size):
        pose = PoseStamped(header=header_msg(stamp_ns + int(round(plan.t[k] * 1e9)), frame_id))
        pose.pose.position = Point(x=float(plan.q[k, 0]), y=float(plan.q[k, 1]), z=0.0)
        pose.pose.orientation = yaw_quaternion(float(plan.q[k, 2]))
        msg.poses.append(pose)
    return msg


def restamp(msg: JointTrajectory | MultiDOFJointTrajectory | Path, stamp_ns: int) -> None:
    """Set a plan message's stamp in place; a Path's pose stamps move with it."""
    shift = stamp_ns - time_ns(msg.header.stamp)
    msg.header.stamp = time_msg(stamp_ns)
    if isinstance(msg, Path):
        for pose in msg.poses:
            pose.header.stamp = time_msg(time_ns(pose.header.stamp) + shift)
