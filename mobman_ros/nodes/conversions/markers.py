"""Drawings for RViz (``visualization_msgs/Marker`` on ``markers``): obstacles, a plan's
footprints, arm poses and paths, and the robot now.

Points in the planning frame ``frame_id`` (m); line widths (``scale.x``) m.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker

from mobman_ros.core.geometry import footprint_corners
from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.plan import Plan
from mobman_ros.core.robot import RobotParams
from mobman_ros.nodes.conversions.stamps import header_msg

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
    marker = Marker(header=header_msg(stamp_ns, frame_id), ns=ns, id=marker_id, type=kind)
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
        marker = Marker(header=header_msg(stamp_ns, frame_id), ns=ns, id=marker_id)
        marker.action = Marker.DELETE
        out.append(marker)
    return out
