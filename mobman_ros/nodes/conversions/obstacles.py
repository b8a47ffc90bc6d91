"""Obstacle polygons in (``geometry_msgs/PolygonInstanceStamped`` on ``obstacles``, and the
Nav2 string form of the ``static_obstacles`` parameter) and out.

Vertices (k, 2) [m] in the planning frame (``frame_id``); every polygon that comes in is
validated by the core (:func:`mobman_ros.core.geometry.validate_polygon`).
"""

from __future__ import annotations

import numpy as np
import yaml
from geometry_msgs.msg import Point32, Polygon, PolygonInstance, PolygonInstanceStamped

from mobman_ros.core.errors import PolygonError
from mobman_ros.core.geometry import validate_polygon
from mobman_ros.nodes.conversions.stamps import header_msg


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
        header=header_msg(stamp_ns, frame_id),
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
