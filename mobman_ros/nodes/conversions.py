"""Every conversion between ROS messages and the core's objects (the nodes' one such module).

Frames: positions in the planning frame (``frame_id``, default ``map``), m; angles rad; the
base twist in the platform (body) frame ``base_link``: x along the heading, y to the left.
Times: plan stamps are integer nanoseconds of the ROS clock (``stamp_ns``), so equal stamps
compare exactly; ``time_from_start`` and sample times are float seconds.

Trajectory layout (msg_docs/trajectories.md): one plan is published as an arm
``JointTrajectory`` (theta4..6), a wheel ``JointTrajectory`` (right_wheel, left_wheel) and a
base ``MultiDOFJointTrajectory`` (joint ``base``) with the same ``header.stamp``, the time
the plan starts, and the same ``time_from_start`` grid, the plan's samples. Every
``JointTrajectoryPoint`` carries positions, velocities, accelerations and effort.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import (
    Point,
    Point32,
    Polygon,
    PolygonInstance,
    PolygonInstanceStamped,
    PoseStamped,
    Quaternion,
    Transform,
    Twist,
    Vector3,
)
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Header
from trajectory_msgs.msg import (
    JointTrajectory,
    JointTrajectoryPoint,
    MultiDOFJointTrajectory,
    MultiDOFJointTrajectoryPoint,
)
from visualization_msgs.msg import Marker

from mobman_ros.core.errors import PolygonError, ScenarioError
from mobman_ros.core.geometry import footprint_corners, validate_polygon
from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.optimizers.base import GenerationRecord
from mobman_ros.core.plan import Plan
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES, RobotParams

BASE_JOINT_NAME = "base"

# -- time ---------------------------------------------------------------------------------


def time_msg(stamp_ns: int) -> Time:
    """``builtin_interfaces/Time`` of integer nanoseconds."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def time_ns(stamp: Time) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def duration_msg(seconds: float) -> Duration:
    """``builtin_interfaces/Duration`` of float seconds (>= 0), rounded to the nanosecond."""
    sec, nanosec = divmod(int(round(seconds * 1e9)), 1_000_000_000)
    return Duration(sec=sec, nanosec=nanosec)


def duration_seconds(duration: Duration) -> float:
    """Float seconds of a ``builtin_interfaces/Duration``."""
    return duration.sec + duration.nanosec * 1e-9


def stamp_text(stamp_ns: int) -> str:
    """A plan's identity as text, ``sec.nanosec`` with 9 digits (as ``ros2 topic echo``)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return f"{sec}.{nanosec:09d}"


def _header(stamp_ns: int, frame_id: str) -> Header:
    return Header(stamp=time_msg(stamp_ns), frame_id=frame_id)


# -- orientation ----------------------------------------------------------------------------


def yaw_quaternion(yaw: float) -> Quaternion:
    """Rotation by ``yaw`` (rad) about z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def quaternion_yaw(q: Quaternion) -> float:
    """Yaw (rad, in (-pi, pi]) of a quaternion: the heading of its rotated x axis."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _yaw_pitch_quaternion(yaw: float, elevation: float) -> Quaternion:
    """Rotation whose x axis has heading ``yaw`` and points ``elevation`` above horizontal."""
    cy, sy = math.cos(yaw / 2.0), math.sin(yaw / 2.0)
    cp, sp = math.cos(-elevation / 2.0), math.sin(-elevation / 2.0)  # pitch about y
    return Quaternion(x=-sy * sp, y=cy * sp, z=sy * cp, w=cy * cp)


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Angles wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, float), 2.0 * np.pi)


# -- inputs: the end-effector path and obstacles ---------------------------------------------


def path_waypoints(msg: Path, frame_id: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Waypoints (K, 3) [m, ``frame_id``] and times (K,) [s from the first] of an ee path.

    The times are the pose stamps relative to the first one when they strictly increase,
    else None (the planner then uses its ``duration`` with rest-to-rest timing). Orientation
    is ignored. Raises ScenarioError for a frame other than ``frame_id``, no poses, or a
    non-finite position.
    """
    if msg.header.frame_id != frame_id:
        raise ScenarioError(
            f"ee_path is in frame '{msg.header.frame_id}'; expected the planning frame '{frame_id}'"
        )
    if not msg.poses:
        raise ScenarioError("ee_path has no poses; expected at least one [x, y, z] pose")
    points = np.array(
        [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses]
    )
    bad = np.flatnonzero(~np.all(np.isfinite(points), axis=1))
    if bad.size:
        raise ScenarioError(
            f"ee_path pose {int(bad[0])} has a non-finite position {points[bad[0]].tolist()}; "
            "expected finite x, y, z in metres"
        )
    stamps = np.array([time_ns(p.header.stamp) for p in msg.poses], dtype=np.int64)
    times = None
    if stamps.size >= 2 and np.all(np.diff(stamps) > 0):
        times = (stamps - stamps[0]) * 1e-9
    return points, times


def path_msg(
    waypoints: np.ndarray, frame_id: str, stamp_ns: int = 0, times: np.ndarray | None = None
) -> Path:
    """An ee path ``Path`` of waypoints (K, 3); pose stamps ``stamp_ns + times`` (else all
    ``stamp_ns``, i.e. untimed); identity orientation."""
    points = np.atleast_2d(np.asarray(waypoints, float))
    msg = Path(header=_header(stamp_ns, frame_id))
    for k, point in enumerate(points):
        offset = 0 if times is None else int(round(float(times[k]) * 1e9))
        pose = PoseStamped(header=_header(stamp_ns + offset, frame_id))
        pose.pose.position = Point(x=float(point[0]), y=float(point[1]), z=float(point[2]))
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def polygon_points(msg: PolygonInstanceStamped, frame_id: str) -> tuple[int, np.ndarray | None]:
    """Obstacle ``id`` and its validated vertices (k, 2) [m], or None for fewer than 3 points
    (which removes that id). Raises PolygonError (naming the id) for another frame, a
    non-finite, degenerate or self-intersecting polygon."""
    obstacle_id = int(msg.polygon.id)
    if msg.header.frame_id != frame_id:
        raise PolygonError(
            f"obstacle polygon id {obstacle_id} is in frame '{msg.header.frame_id}'; expected "
            f"the planning frame '{frame_id}'"
        )
    points = np.array([[p.x, p.y] for p in msg.polygon.polygon.points], dtype=float)
    if len(points) < 3:
        return obstacle_id, None
    return obstacle_id, validate_polygon(points, name=f"id {obstacle_id}")


def polygon_msg(
    points: np.ndarray, obstacle_id: int, frame_id: str, stamp_ns: int = 0
) -> PolygonInstanceStamped:
    """A ``PolygonInstanceStamped`` of vertices (k, 2) [m]; k < 3 (or empty) removes the id."""
    polygon = Polygon(
        points=[Point32(x=float(x), y=float(y), z=0.0) for x, y in np.reshape(points, (-1, 2))]
    )
    return PolygonInstanceStamped(
        header=_header(stamp_ns, frame_id),
        polygon=PolygonInstance(polygon=polygon, id=int(obstacle_id)),
    )


def parse_polygons(text: str, name: str = "static_obstacles") -> tuple[np.ndarray, ...]:
    """Polygons from Nav2's string form ``"[[[x, y], [x, y], ...], ...]"`` (m), validated.

    An empty string or ``"[]"`` is no polygon. Raises PolygonError for text that is not a
    list of lists of [x, y] pairs, or for an invalid polygon (named ``name[i]``).
    """
    if not text.strip():
        return ()
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        raise PolygonError(
            f"{name} is not a list of polygons; expected '[[[x, y], [x, y], [x, y]], ...]', "
            f"got {text!r}"
        ) from None
    if not isinstance(data, list) or not all(isinstance(p, list) for p in data):
        raise PolygonError(
            f"{name} must be a list of polygons '[[[x, y], [x, y], [x, y]], ...]', got {text!r}"
        )
    polygons = []
    for i, polygon in enumerate(data):
        if not all(
            isinstance(v, list)
            and len(v) == 2
            and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in v)
            for v in polygon
        ):
            raise PolygonError(f"{name}[{i}] must be a list of [x, y] number pairs, got {polygon}")
        polygons.append(validate_polygon(np.array(polygon, dtype=float), name=f"{name}[{i}]"))
    return tuple(polygons)


# -- plan -> trajectories ------------------------------------------------------------------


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
    msg = JointTrajectory(header=_header(stamp_ns, frame_id), joint_names=list(names))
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
    msg = MultiDOFJointTrajectory(header=_header(stamp_ns, frame_id), joint_names=[BASE_JOINT_NAME])
    for k in range(plan.t.size):
        x, y, heading = (float(v) for v in plan.q[k, :3])
        transform = Transform(
            translation=Vector3(x=x, y=y, z=0.0), rotation=yaw_quaternion(heading)
        )
        msg.points.append(
            MultiDOFJointTrajectoryPoint(
                transforms=[transform],
                velocities=[_twist(twist[k])],
                accelerations=[_twist(rate[k])],
                time_from_start=duration_msg(float(plan.t[k])),
            )
        )
    return msg


def _twist(values: np.ndarray) -> Twist:
    return Twist(
        linear=Vector3(x=float(values[0]), y=float(values[1]), z=0.0),
        angular=Vector3(x=0.0, y=0.0, z=float(values[2])),
    )


def planned_path_msg(plan: Plan, stamp_ns: int, frame_id: str) -> Path:
    """The platform's path: pose of P (z = 0, heading) at each sample, stamped
    ``stamp + t``."""
    msg = Path(header=_header(stamp_ns, frame_id))
    for k in range(plan.t.size):
        pose = PoseStamped(header=_header(stamp_ns + int(round(plan.t[k] * 1e9)), frame_id))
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


# -- trajectories -> arrays ----------------------------------------------------------------


@dataclass
class JointTrajectoryArrays:
    """A checked ``JointTrajectory``: t (S,) [s from the stamp]; positions, velocities,
    accelerations, effort (S, D) in the order of ``joint_names``."""

    stamp_ns: int
    joint_names: tuple[str, ...]
    t: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    effort: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1])


def joint_trajectory_arrays(
    msg: JointTrajectory, joint_names: Sequence[str], label: str = "trajectory"
) -> JointTrajectoryArrays:
    """Arrays of a trajectory for exactly ``joint_names`` (any order in the message).

    Raises ScenarioError for other joint names, no points, time_from_start not strictly
    increasing, missing positions, velocities or accelerations (effort may be empty: zeros),
    or non-finite values.
    """
    names = list(msg.joint_names)
    if sorted(names) != sorted(joint_names) or len(set(names)) != len(names):
        raise ScenarioError(f"{label} has joints {names}; expected {list(joint_names)}")
    if not msg.points:
        raise ScenarioError(f"{label} has no points")
    order = [names.index(n) for n in joint_names]
    t = np.array([duration_seconds(p.time_from_start) for p in msg.points])
    if t[0] < 0 or np.any(np.diff(t) <= 0):
        raise ScenarioError(f"{label} time_from_start must start >= 0 and increase strictly")
    columns = []
    for field in ("positions", "velocities", "accelerations", "effort"):
        rows = [list(getattr(p, field)) for p in msg.points]
        if field == "effort" and all(len(r) == 0 for r in rows):
            rows = [[0.0] * len(names) for _ in rows]
        lengths = {len(r) for r in rows}
        if lengths != {len(names)}:
            raise ScenarioError(
                f"{label} points must each have {len(names)} {field}; got lengths {sorted(lengths)}"
            )
        array = np.array(rows, dtype=float)[:, order]
        if not np.all(np.isfinite(array)):
            raise ScenarioError(f"{label} has non-finite {field}")
        columns.append(array)
    return JointTrajectoryArrays(time_ns(msg.header.stamp), tuple(joint_names), t, *columns)


@dataclass
class BaseTrajectoryArrays:
    """A checked base ``MultiDOFJointTrajectory``: t (S,); pose (S, 3) ``[x, y, heading]``
    (heading unwrapped along the trajectory); twist and twist_rate (S, 3) ``[v, lateral,
    yaw rate]`` in the body frame and their time derivatives."""

    stamp_ns: int
    t: np.ndarray
    pose: np.ndarray
    twist: np.ndarray
    twist_rate: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def world_motion(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``[x, y, heading]`` positions, rates and accelerations (S, 3) in the world frame."""
        c, s = np.cos(self.pose[:, 2]), np.sin(self.pose[:, 2])
        (v, lat, w), (vd, latd, wd) = self.twist.T, self.twist_rate.T
        rates = np.stack((v * c - lat * s, v * s + lat * c, w), axis=-1)
        accelerations = np.stack(
            (
                vd * c - v * w * s - latd * s - lat * w * c,
                vd * s + v * w * c + latd * c - lat * w * s,
                wd,
            ),
            axis=-1,
        )
        return self.pose.copy(), rates, accelerations


def base_trajectory_arrays(
    msg: MultiDOFJointTrajectory, label: str = "base_trajectory"
) -> BaseTrajectoryArrays:
    """Arrays of the base trajectory; raises ScenarioError for another joint than ``base``,
    no points, non-increasing times, missing velocities/accelerations or non-finite values."""
    if list(msg.joint_names) != [BASE_JOINT_NAME]:
        raise ScenarioError(
            f"{label} has joints {list(msg.joint_names)}; expected ['{BASE_JOINT_NAME}']"
        )
    if not msg.points:
        raise ScenarioError(f"{label} has no points")
    if any(
        len(p.transforms) != 1 or len(p.velocities) != 1 or len(p.accelerations) != 1
        for p in msg.points
    ):
        raise ScenarioError(
            f"{label} points must each have one transform, one velocity and one acceleration"
        )
    t = np.array([duration_seconds(p.time_from_start) for p in msg.points])
    if t[0] < 0 or np.any(np.diff(t) <= 0):
        raise ScenarioError(f"{label} time_from_start must start >= 0 and increase strictly")
    pose = np.array(
        [
            [
                p.transforms[0].translation.x,
                p.transforms[0].translation.y,
                quaternion_yaw(p.transforms[0].rotation),
            ]
            for p in msg.points
        ]
    )
    twist = np.array([_twist_values(p.velocities[0]) for p in msg.points])
    rate = np.array([_twist_values(p.accelerations[0]) for p in msg.points])
    if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(twist)) and np.all(np.isfinite(rate))):
        raise ScenarioError(f"{label} has non-finite values")
    pose[:, 2] = np.unwrap(pose[:, 2])
    return BaseTrajectoryArrays(time_ns(msg.header.stamp), t, pose, twist, rate)


def _twist_values(twist: Twist) -> list[float]:
    return [twist.linear.x, twist.linear.y, twist.angular.z]


def whole_body_motion(
    base: BaseTrajectoryArrays, arm: JointTrajectoryArrays
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q, qd, qdd`` (S, 6) of a plan from its base and arm trajectories (same time grid)."""
    if base.t.shape != arm.t.shape or np.max(np.abs(base.t - arm.t)) > 1e-9:
        raise ScenarioError("base and arm trajectories must share their time_from_start grid")
    pose, rates, accelerations = base.world_motion()
    return (
        np.hstack((pose, arm.positions)),
        np.hstack((rates, arm.velocities)),
        np.hstack((accelerations, arm.accelerations)),
    )


# -- robot state -----------------------------------------------------------------------------


def odometry_msg(
    stamp_ns: int,
    frame_id: str,
    child_frame_id: str,
    pose: Sequence[float],
    twist: Sequence[float],
) -> Odometry:
    """Odometry of the platform: pose ``[x, y, heading]`` in ``frame_id``, twist ``[v, w]``
    (forward m/s, yaw rate rad/s) in ``child_frame_id``."""
    msg = Odometry(header=_header(stamp_ns, frame_id), child_frame_id=child_frame_id)
    msg.pose.pose.position = Point(x=float(pose[0]), y=float(pose[1]), z=0.0)
    msg.pose.pose.orientation = yaw_quaternion(float(pose[2]))
    msg.twist.twist = _twist(np.array([twist[0], 0.0, twist[1]], float))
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
        header=_header(stamp_ns, ""),
        name=list(names),
        position=[float(v) for v in positions],
        velocity=[float(v) for v in velocities],
        effort=[float(v) for v in effort],
    )


def joint_positions(msg: JointState, names: Sequence[str]) -> np.ndarray:
    """Positions (len(names),) of the named joints; ScenarioError when one is missing."""
    index = {n: i for i, n in enumerate(msg.name)}
    missing = [n for n in names if n not in index or index[n] >= len(msg.position)]
    if missing:
        raise ScenarioError(f"joint_states lacks positions of {missing}")
    values = np.array([msg.position[index[n]] for n in names], dtype=float)
    if not np.all(np.isfinite(values)):
        raise ScenarioError(f"joint_states has non-finite positions for {list(names)}")
    return values


def robot_state(odom: Odometry, joints: JointState) -> tuple[np.ndarray, np.ndarray]:
    """The robot's ``q`` (6,) ``[x, y, heading, theta4, theta5, theta6]`` and its wheel angles
    (2,) ``[right, left]`` (zeros when joint_states has no wheel joints)."""
    pose = odometry_pose(odom)
    if not np.all(np.isfinite(pose)):
        raise ScenarioError("odom has a non-finite pose")
    q = np.concatenate((pose, joint_positions(joints, ARM_JOINT_NAMES)))
    try:
        wheels = joint_positions(joints, WHEEL_JOINT_NAMES)
    except ScenarioError:
        wheels = np.zeros(2)
    return q, wheels


def ee_pose_msg(robot: RobotParams, q: np.ndarray, stamp_ns: int, frame_id: str) -> PoseStamped:
    """End-effector pose from forward kinematics (eqs 43-45); its x axis along the forearm."""
    ee = forward_kinematics(robot, q)
    msg = PoseStamped(header=_header(stamp_ns, frame_id))
    msg.pose.position = Point(x=float(ee[0]), y=float(ee[1]), z=float(ee[2]))
    msg.pose.orientation = _yaw_pitch_quaternion(float(q[2] + q[3]), float(q[4] + q[5]))
    return msg


# -- diagnostics -----------------------------------------------------------------------------

LEVELS = {
    "OK": DiagnosticStatus.OK,
    "WARN": DiagnosticStatus.WARN,
    "ERROR": DiagnosticStatus.ERROR,
    "STALE": DiagnosticStatus.STALE,
}


def diagnostic_status(
    name: str, level: str, message: str, values: Mapping[str, Any], hardware_id: str = ""
) -> DiagnosticStatus:
    """A ``DiagnosticStatus``; level one of OK, WARN, ERROR, STALE; floats with 6
    significant digits, everything else as ``str``."""
    pairs = [
        KeyValue(key=str(k), value=f"{v:.6g}" if isinstance(v, float) else str(v))
        for k, v in values.items()
    ]
    return DiagnosticStatus(
        level=LEVELS[level], name=name, message=message, hardware_id=hardware_id, values=pairs
    )


def history_values(history: Sequence[GenerationRecord]) -> dict[str, str]:
    """The whole per-generation cost history for an outcome status (progress statuses are
    throttled): ``history_best_cost``, ``history_mean_cost``, ``history_best_so_far`` as
    ``"[c0, c1, ...]"`` (6 significant digits, ``nan`` for a generation with no valid
    individual)."""
    fields = {
        "history_best_cost": "best_cost",
        "history_mean_cost": "mean_cost",
        "history_best_so_far": "best_so_far",
    }
    return {
        key: "[" + ", ".join(f"{getattr(r, name):.6g}" for r in history) + "]"
        for key, name in fields.items()
    }


def diagnostic_array(stamp_ns: int, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    return DiagnosticArray(header=_header(stamp_ns, ""), status=list(statuses))


def status_values(status: DiagnosticStatus) -> dict[str, str]:
    """The key/value pairs of a status as a dict."""
    return {kv.key: kv.value for kv in status.values}


# -- markers ---------------------------------------------------------------------------------

_COLORS = {
    "obstacle": (0.85, 0.2, 0.2, 1.0),
    "footprint": (0.2, 0.4, 0.9, 0.6),
    "ee_path": (0.1, 0.7, 0.2, 1.0),
    "platform_path": (0.3, 0.3, 0.3, 1.0),
    "arm": (0.95, 0.6, 0.1, 0.9),
    "robot": (0.1, 0.1, 0.6, 1.0),
}


def _marker(
    ns: str, marker_id: int, kind: int, stamp_ns: int, frame_id: str, color: str, width: float
) -> Marker:
    marker = Marker(header=_header(stamp_ns, frame_id), ns=ns, id=marker_id, type=kind)
    marker.action = Marker.ADD
    marker.pose.orientation.w = 1.0
    marker.scale.x = width
    r, g, b, a = _COLORS[color]
    marker.color = ColorRGBA(r=r, g=g, b=b, a=a)
    return marker


def _points(xyz: np.ndarray) -> list[Point]:
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in xyz]


def _ground(xy: np.ndarray, z: float = 0.0) -> np.ndarray:
    return np.column_stack((xy, np.full(len(xy), z)))


def footprint_outline(robot: RobotParams, q: np.ndarray) -> np.ndarray:
    """Closed outline (5, 3) of the platform footprint at ``q`` (z = platform height)."""
    corners = footprint_corners(q[:2], q[2], robot.platform_length, robot.platform_width)
    return _ground(np.vstack((corners, corners[:1])), robot.platform_height)


def arm_outline(robot: RobotParams, q: np.ndarray) -> np.ndarray:
    """Points (4, 3) P on the ground, shoulder, elbow, end-effector of the arm at ``q``."""
    direction, shoulder = q[2] + q[3], q[4]
    c, s = math.cos(direction), math.sin(direction)
    top = np.array([q[0], q[1], robot.column_length])
    reach = robot.upper_arm_length * math.cos(shoulder)
    elbow = top + np.array([c * reach, s * reach, robot.upper_arm_length * math.sin(shoulder)])
    return np.vstack(([q[0], q[1], 0.0], top, elbow, forward_kinematics(robot, q)))


def obstacle_markers(
    polygons: Mapping[str, np.ndarray], frame_id: str, stamp_ns: int
) -> list[Marker]:
    """One closed LINE_STRIP per obstacle (ns ``obstacles``, ids in key order)."""
    markers = []
    for k, (_, polygon) in enumerate(sorted(polygons.items())):
        marker = _marker("obstacles", k, Marker.LINE_STRIP, stamp_ns, frame_id, "obstacle", 0.04)
        marker.points = _points(_ground(np.vstack((polygon, polygon[:1]))))
        markers.append(marker)
    return markers


def plan_markers(
    plan: Plan, robot: RobotParams, frame_id: str, stamp_ns: int, every_s: float = 0.5
) -> list[Marker]:
    """Footprints (LINE_LIST) and arm poses (LINE_LIST) every ``every_s``, the end-effector
    path and the platform path (LINE_STRIP)."""
    step = max(1, int(round(every_s / max(plan.t[1] - plan.t[0], 1e-9)))) if plan.t.size > 1 else 1
    picks = sorted(set(range(0, plan.t.size, step)) | {plan.t.size - 1})
    footprints = _marker(
        "plan_footprints", 0, Marker.LINE_LIST, stamp_ns, frame_id, "footprint", 0.02
    )
    arms = _marker("plan_arm", 0, Marker.LINE_LIST, stamp_ns, frame_id, "arm", 0.03)
    for k in picks:
        outline = footprint_outline(robot, plan.q[k])
        footprints.points += _points(np.repeat(outline, 2, axis=0)[1:-1])
        arm = arm_outline(robot, plan.q[k])
        arms.points += _points(np.repeat(arm, 2, axis=0)[1:-1])
    ee_path = _marker("plan_ee_path", 0, Marker.LINE_STRIP, stamp_ns, frame_id, "ee_path", 0.03)
    ee_path.points = _points(forward_kinematics(robot, plan.q))
    platform = _marker(
        "plan_platform_path", 0, Marker.LINE_STRIP, stamp_ns, frame_id, "platform_path", 0.02
    )
    platform.points = _points(_ground(plan.q[:, :2]))
    return [footprints, arms, ee_path, platform]


def robot_markers(robot: RobotParams, q: np.ndarray, frame_id: str, stamp_ns: int) -> list[Marker]:
    """The robot now: footprint and arm (LINE_STRIPs, ns ``robot``)."""
    footprint = _marker("robot", 0, Marker.LINE_STRIP, stamp_ns, frame_id, "robot", 0.03)
    footprint.points = _points(footprint_outline(robot, q))
    arm = _marker("robot", 1, Marker.LINE_STRIP, stamp_ns, frame_id, "arm", 0.05)
    arm.points = _points(arm_outline(robot, q))
    return [footprint, arm]


def deleted_markers(
    previous: Iterable[tuple[str, int]], current: Iterable[Marker], frame_id: str, stamp_ns: int
) -> list[Marker]:
    """DELETE markers for the (ns, id) pairs of ``previous`` that ``current`` lacks."""
    keep = {(m.ns, m.id) for m in current}
    out = []
    for ns, marker_id in sorted(set(previous) - keep):
        marker = Marker(header=_header(stamp_ns, frame_id), ns=ns, id=marker_id)
        marker.action = Marker.DELETE
        out.append(marker)
    return out
