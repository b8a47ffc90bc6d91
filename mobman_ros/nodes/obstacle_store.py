"""The planner's obstacles: static ones from a parameter, others upserted by id from a topic.

Polygons are validated (k, 2) arrays in the planning frame (m). An update that leaves the set
unchanged reports no change, so a polygon heard twice (latched and volatile subscriptions)
replans once.
"""

from __future__ import annotations

import numpy as np


class ObstacleStore:
    """Static polygons plus polygons by id; :meth:`polygons` is what a plan must avoid."""

    def __init__(self, static: tuple[np.ndarray, ...] = ()) -> None:
        self._static = tuple(static)
        self._by_id: dict[int, np.ndarray] = {}

    def set_static(self, polygons: tuple[np.ndarray, ...]) -> bool:
        """Replace the static polygons; True when that changed them."""
        changed = not _same(self._static, polygons)
        self._static = tuple(polygons)
        return changed

    def upsert(self, obstacle_id: int, polygon: np.ndarray | None) -> bool:
        """Insert or replace polygon ``obstacle_id``; None removes it. True when changed."""
        old = self._by_id.get(obstacle_id)
        if polygon is None:
            return self._by_id.pop(obstacle_id, None) is not None
        self._by_id[obstacle_id] = np.array(polygon, dtype=float)
        return old is None or not _same((old,), (polygon,))

    def polygons(self) -> tuple[np.ndarray, ...]:
        """Static polygons first, then the topic's by increasing id."""
        return self._static + tuple(self._by_id[k] for k in sorted(self._by_id))

    def named(self) -> dict[str, np.ndarray]:
        """``{"static 0": ..., "id 5": ...}`` for markers and diagnostics."""
        out = {f"static {i}": p for i, p in enumerate(self._static)}
        out.update({f"id {k}": p for k, p in sorted(self._by_id.items())})
        return out


def _same(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> bool:
    return len(a) == len(b) and all(
        x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, b, strict=True)
    )
