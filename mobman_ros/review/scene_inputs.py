"""What the scene figure draws besides the plans: the obstacles and the requested
end-effector paths, read from the bag (positions in m, ``map`` frame)."""

from __future__ import annotations

import numpy as np

from mobman_ros.review.bag_reader import BagContents
from mobman_ros.review.topics import TOPIC_EE_PATH, TOPIC_MARKERS, TOPIC_OBSTACLES


def obstacle_polygons(contents: BagContents, notes: list[str]) -> list[np.ndarray]:
    """Obstacles (K, 2) [m]: the planner's last obstacle markers (ns 'obstacles', static
    ones included), else the final state of /obstacles (ids upserted, < 3 points removes)."""
    planner_arrays = [
        m
        for m in contents.find(TOPIC_MARKERS)
        if any(k.ns == "obstacles" or k.ns.startswith("plan_") for k in m.msg.markers)
    ]
    if planner_arrays:
        return [
            np.array([[p.x, p.y] for p in k.points[:-1]])
            for k in planner_arrays[-1].msg.markers
            if k.ns == "obstacles" and k.action == 0 and len(k.points) >= 4
        ]
    polygons: dict[int, np.ndarray] = {}
    for message in contents.find(TOPIC_OBSTACLES):
        points = np.array([[p.x, p.y] for p in message.msg.polygon.polygon.points]).reshape(-1, 2)
        if len(points) < 3:
            polygons.pop(int(message.msg.polygon.id), None)
        else:
            polygons[int(message.msg.polygon.id)] = points
    return [polygons[k] for k in sorted(polygons)]


def requested_paths(contents: BagContents) -> list[tuple[int, np.ndarray]]:
    """Each /ee_path message: (receive time ns, waypoints (K, 3) [m])."""
    return [
        (
            m.log_time_ns,
            np.array(
                [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in m.msg.poses]
            ).reshape(-1, 3),
        )
        for m in contents.find(TOPIC_EE_PATH)
    ]
