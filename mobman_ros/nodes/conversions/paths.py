"""The end-effector path in and out (``nav_msgs/Path`` on ``ee_path``).

Positions in the planning frame (``frame_id``, default ``map``), m; pose stamps integer ns.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path

from mobman_ros.core.errors import MessageError
from mobman_ros.nodes.conversions.stamps import header_msg, time_ns


def path_waypoints(msg: Path, frame_id: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Waypoints (K, 3) [m, ``frame_id``] and times (K,) [s from the first] of an ee path.

    The times are the pose stamps relative to the first one when they strictly increase,
    else None (the planner then uses its ``duration`` with rest-to-rest timing). Orientation
    is ignored. Raises MessageError for a frame other than ``frame_id``, no poses, or a
    non-finite position.
    """
    if msg.header.frame_id != frame_id:
        raise MessageError(
            f"ee_path is in frame '{msg.header.frame_id}'; expected the planning frame '{frame_id}'"
        )
    if not msg.poses:
        raise MessageError("ee_path has no poses; expected at least one [x, y, z] pose")
    points = np.array(
        [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses]
    )
    bad = np.flatnonzero(~np.all(np.isfinite(points), axis=1))
    if bad.size:
        raise MessageError(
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
    """An ee path ``Path`` of waypoints (K, 3) [m]; pose stamps ``stamp_ns + times`` (times
    (K,) s, else all ``stamp_ns``, i.e. untimed); identity orientation."""
    points = np.atleast_2d(np.asarray(waypoints, float))
    msg = Path(header=header_msg(stamp_ns, frame_id))
    for k, point in enumerate(points):
        offset = 0 if times is None else int(round(float(times[k]) * 1e9))
        pose = PoseStamped(header=header_msg(stamp_ns + offset, frame_id))
        pose.pose.position = Point(x=float(point[0]), y=float(point[1]), z=float(point[2]))
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg
