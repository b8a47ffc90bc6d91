"""Platform footprint against obstacle polygons in the ground plane (paper section 3e).

Everything here is in the world frame ``map``, ground plane ``(x, y)``, metres; headings
are radians from +x. The footprint is the platform rectangle centred on P (MODEL.md),
``length`` along the heading and ``width`` across it, optionally grown by a safety margin.

The paper's test (eqs 22-27): the footprint collides with an obstacle polygon when any
footprint edge meets any obstacle edge (both line parameters ``s`` and ``t`` of eqs 26-27
in ``[0, 1]``) or when one encloses the other. Boundaries are closed: touching counts.

Tolerance: ``TOLERANCE = 1e-12``, relative. Line parameters may leave ``[0, 1]`` by
``TOLERANCE``; two segments are parallel when ``|sin(angle)| <= TOLERANCE``; a point lies on
a line or a box side when its offset is at most ``TOLERANCE`` times the size of the
figures involved. This makes exactly-touching inputs (shared endpoints, collinear edges,
a T on an edge) count as touching despite rounding, and shifts every decision by at most
about 1e-12 of the scene size (1e-12 m for a scene of a metre).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from mobman_ros.core.errors import PolygonError, ScenarioError

TOLERANCE = 1e-12
# validate_polygon refuses a polygon whose area is below this fraction of the square of
# its bounding-box diagonal (e.g. 1e-9 m^2 for a 1 m obstacle): a sliver, not an obstacle.
MIN_AREA_RATIO = 1e-9


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z component of the 2-D cross product: a (..., 2), b (..., 2) -> (...)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def segments_intersect(p1: ArrayLike, p2: ArrayLike, q1: ArrayLike, q2: ArrayLike) -> np.ndarray:
    """Whether the closed segments p1p2 and q1q2 share at least one point.

    p1, p2, q1, q2: (..., 2) [m, m], broadcast together; returns bool (...).
    Eqs 26-27 with K=p1, L=p2, M=q1, N=q2: the segments meet when both ``s`` and ``t`` are
    in ``[0, 1]`` (within ``TOLERANCE``). Parallel pairs (zero denominator in eqs 26-27)
    are decided explicitly: collinear ones meet when their extents overlap or touch,
    others never. A zero-length segment is a point: it meets the other segment when it
    lies on it; two points meet when they coincide (within ``TOLERANCE`` of their size).
    """
    p1, p2, q1, q2 = (np.asarray(v, dtype=np.float64) for v in (p1, p2, q1, q2))
    d = p2 - p1  # L - K
    e = q2 - q1  # N - M
    w = q1 - p1  # M - K
    len_d = np.hypot(d[..., 0], d[..., 1])
    len_e = np.hypot(e[..., 0], e[..., 1])
    denom = _cross(e, d)  # eqs 26-27 denominator
    s_num = _cross(e, w)  # eq 26 numerator
    t_num = _cross(d, w)  # eq 27 numerator
    sign = np.where(denom < 0.0, -1.0, 1.0)
    span = np.abs(denom)
    s_num = s_num * sign
    t_num = t_num * sign
    crossing = (
        (s_num >= -TOLERANCE * span)
        & (s_num <= (1.0 + TOLERANCE) * span)
        & (t_num >= -TOLERANCE * span)
        & (t_num <= (1.0 + TOLERANCE) * span)
    )
    parallel = span <= TOLERANCE * len_d * len_e

    # Parallel or degenerate: measure the other segment along the longer one ("ref").
    d_longer = (len_d >= len_e)[..., None]
    ref0 = np.where(d_longer, p1, q1)
    ref_dir = np.where(d_longer, d, e)
    ref_len = np.maximum(len_d, len_e)
    b1 = np.where(d_longer, q1, p1) - ref0
    b2 = np.where(d_longer, q2, p2) - ref0
    size = len_d + len_e + np.hypot(w[..., 0], w[..., 1])
    on_line = (np.abs(_cross(ref_dir, b1)) <= TOLERANCE * ref_len * size) & (
        np.abs(_cross(ref_dir, b2)) <= TOLERANCE * ref_len * size
    )
    ref_len2 = np.where(ref_len > 0.0, ref_len * ref_len, 1.0)
    r1 = np.sum(b1 * ref_dir, axis=-1) / ref_len2
    r2 = np.sum(b2 * ref_dir, axis=-1) / ref_len2
    overlap = (np.maximum(r1, r2) >= -TOLERANCE) & (np.minimum(r1, r2) <= 1.0 + TOLERANCE)
    points_meet = np.hypot(w[..., 0], w[..., 1]) <= TOLERANCE * np.maximum(
        np.hypot(p1[..., 0], p1[..., 1]), np.hypot(q1[..., 0], q1[..., 1])
    )
    collinear_meet = np.where(ref_len > 0.0, on_line & overlap, points_meet)
    return np.where(parallel, collinear_meet, crossing)


def point_in_polygon(points: ArrayLike, polygon: ArrayLike) -> np.ndarray:
    """Whether each point is inside a simple polygon, by crossing number.

    points: (..., 2) [m, m]; polygon: (k, 2) [m, m] vertices (as from ``validate_polygon``);
    returns bool (...). Points exactly on the boundary may go either way: callers that
    need closed sets test the boundary separately (as ``ObstacleSet.collides`` does).
    """
    points = np.asarray(points, dtype=np.float64)
    polygon = np.asarray(polygon, dtype=np.float64)
    if polygon.ndim != 2 or polygon.shape[1] != 2 or polygon.shape[0] < 3:
        raise PolygonError(f"polygon must be a (k, 2) array with k >= 3, got {polygon.shape}")
    if points.ndim == 0 or points.shape[-1] != 2:
        raise ScenarioError(f"points must be (..., 2) [x, y], got shape {points.shape}")
    flat = points.reshape(-1, 2)
    return _EdgeTable([polygon]).contains(flat[:, 0], flat[:, 1]).reshape(points.shape[:-1])


def footprint_corners(
    center: ArrayLike, heading: ArrayLike, length: float, width: float, margin: float = 0.0
) -> np.ndarray:
    """Corners of the platform rectangle grown by ``margin`` on every side.

    center: (..., 2) [m, m] point P in ``map``; heading: (...) [rad] from +x (broadcast with
    ``center[..., 0]``); length along the heading, width across it, margin [m].
    Returns (..., 4, 2) [m, m], counter-clockwise: front-right, front-left, back-left,
    back-right.
    """
    center = _as_centers(center)
    heading = np.asarray(heading, dtype=np.float64)
    half_length, half_width = _half_extents(length, width, margin)
    local = np.array(
        [
            [half_length, -half_width],
            [half_length, half_width],
            [-half_length, half_width],
            [-half_length, -half_width],
        ]
    )
    cos = np.cos(heading)[..., None]
    sin = np.sin(heading)[..., None]
    x = center[..., 0, None] + cos * local[:, 0] - sin * local[:, 1]
    y = center[..., 1, None] + sin * local[:, 0] + cos * local[:, 1]
    return np.stack([x, y], axis=-1)


def validate_polygon(points: ArrayLike, name: str | None = None) -> np.ndarray:
    """Check an obstacle polygon and return it as (k, 2) float64, counter-clockwise.

    points: (k, 2) [m, m] vertices in ``map``, in order, either orientation; an explicit
    closing vertex equal to the first is dropped. Raises ``PolygonError`` (naming ``name``)
    for non-numeric or mis-shaped input, fewer than 3 vertices, non-finite values,
    repeated consecutive vertices, (near-)zero area and self-intersection (non-adjacent
    edges that meet, or adjacent edges that fold back over each other), checked in that
    order with ``TOLERANCE``; near-zero area means below ``MIN_AREA_RATIO`` of the squared
    bounding-box diagonal. The self-intersection test is O(k^2) in time and memory.
    """
    label = f"obstacle polygon {name}" if name is not None else "obstacle polygon"
    try:
        raw = np.asarray(points)
    except (TypeError, ValueError) as exc:
        raise PolygonError(f"{label}: expected a (k, 2) array of numbers [x, y]: {exc}") from exc
    if raw.dtype.kind not in "iuf":
        raise PolygonError(
            f"{label}: expected a (k, 2) array of numbers [x, y], got dtype {raw.dtype}"
        )
    if raw.ndim != 2 or raw.shape[1] != 2:
        raise PolygonError(f"{label}: expected a (k, 2) array of [x, y] rows, got {raw.shape}")
    poly = raw.astype(np.float64)
    if not np.all(np.isfinite(poly)):
        raise PolygonError(f"{label}: vertices must be finite, got {poly.tolist()}")
    size = float(np.hypot(*np.ptp(poly, axis=0))) if len(poly) else 0.0
    same = TOLERANCE * size
    if len(poly) > 1 and np.hypot(*(poly[-1] - poly[0])) <= same:
        poly = poly[:-1]  # explicit closing vertex
    if len(poly) < 3:
        raise PolygonError(f"{label}: needs at least 3 distinct vertices, got {len(poly)}")
    step = np.roll(poly, -1, axis=0) - poly
    step_len = np.hypot(step[:, 0], step[:, 1])
    repeated = np.flatnonzero(step_len <= same)
    if repeated.size:
        i = int(repeated[0])
        raise PolygonError(
            f"{label}: vertices {i} and {(i + 1) % len(poly)} coincide at {poly[i].tolist()}; "
            "expected distinct consecutive vertices"
        )
    spread = np.linalg.svd(poly - poly.mean(axis=0), compute_uv=False)
    if spread[1] <= TOLERANCE * spread[0]:
        raise PolygonError(
            f"{label}: vertices are collinear (zero area); expected a polygon with area"
        )
    _check_simple(poly, step, step_len, label)
    area = 0.5 * float(np.sum(_cross(poly, np.roll(poly, -1, axis=0))))  # shoelace
    if abs(area) <= MIN_AREA_RATIO * size * size:
        raise PolygonError(f"{label}: area {area} m^2 is near zero; expected a polygon with area")
    if area < 0.0:
        poly = poly[::-1]
    return np.ascontiguousarray(poly)


def _check_simple(poly: np.ndarray, step: np.ndarray, step_len: np.ndarray, label: str) -> None:
    """Raise PolygonError if the closed polyline ``poly`` (k, 2) crosses or folds on itself."""
    k = len(poly)
    # Adjacent edges i-1, i share vertex i; they overlap only when they fold back.
    prev = np.roll(step, 1, axis=0)
    fold = (np.abs(_cross(prev, step)) <= TOLERANCE * np.roll(step_len, 1) * step_len) & (
        np.sum(prev * step, axis=1) < 0.0
    )
    if np.any(fold):
        i = int(np.flatnonzero(fold)[0])
        raise PolygonError(
            f"{label}: edges {(i - 1) % k} and {i} fold back over each other at vertex {i} "
            f"{poly[i].tolist()}; expected a simple polygon"
        )
    start = poly
    end = np.roll(poly, -1, axis=0)
    i, j = np.triu_indices(k, 2)
    keep = (j - i) != k - 1  # edges 0 and k-1 are adjacent too
    i, j = i[keep], j[keep]
    hit = segments_intersect(start[i], end[i], start[j], end[j])
    if np.any(hit):
        a, b = int(i[hit][0]), int(j[hit][0])
        raise PolygonError(
            f"{label}: edges {a} and {b} intersect (self-intersecting); expected a simple polygon"
        )


def _half_extents(length: float, width: float, margin: float) -> tuple[float, float]:
    """Half length and half width [m] of the grown footprint, after checking the inputs."""
    try:
        length, width, margin = float(length), float(width), float(margin)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(
            f"footprint length, width and margin must be numbers [m], got {length!r}, "
            f"{width!r}, {margin!r}"
        ) from exc
    if not (length > 0.0 and width > 0.0 and math.isfinite(length) and math.isfinite(width)):
        raise ScenarioError(
            f"footprint length and width must be finite and > 0 m, got {length}, {width}"
        )
    if not (margin >= 0.0 and math.isfinite(margin)):
        raise ScenarioError(f"footprint margin must be finite and >= 0 m, got {margin}")
    return 0.5 * length + margin, 0.5 * width + margin


def _as_centers(center: ArrayLike) -> np.ndarray:
    """center as float64 (..., 2), or ScenarioError."""
    center = np.asarray(center, dtype=np.float64)
    if center.ndim == 0 or center.shape[-1] != 2:
        raise ScenarioError(f"footprint center must be (..., 2) [x, y], got shape {center.shape}")
    return center


class _EdgeTable:
    """The edges of one or more polygons, concatenated, as (E, 1) columns for batched tests.

    Edge e runs from vertex i to vertex i + 1 of its polygon. Points are complex numbers
    ``x + 1j y`` in the batched tests, so one multiply rotates into a footprint frame.
    """

    def __init__(self, polygons: Sequence[np.ndarray]) -> None:
        starts = np.concatenate(polygons)
        ends = np.concatenate([np.roll(p, -1, axis=0) for p in polygons])
        self.offsets = np.cumsum([0] + [len(p) for p in polygons[:-1]])
        rise = ends[:, 1] - starts[:, 1]
        # dx/dy of each edge (0 for horizontal edges, which never straddle a ray).
        inv_slope = np.divide(
            ends[:, 0] - starts[:, 0], rise, out=np.zeros_like(rise), where=rise != 0.0
        )
        start = starts[:, 0] + 1j * starts[:, 1]
        end = ends[:, 0] + 1j * ends[:, 1]
        self.start_x = starts[:, 0, None].copy()
        self.start_y = starts[:, 1, None].copy()
        self.end_y = ends[:, 1, None].copy()
        self.inv_slope = inv_slope[:, None]
        self.mid = (0.5 * (start + end))[:, None]
        self.half = (0.5 * (end - start))[:, None]
        self.half_conj = np.conj(self.half)
        self.half_len = np.abs(self.half)
        self.scale = float(np.max(np.abs(starts)))

    def contains(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Point (px, py), each (B,), inside any of the polygons -> bool (B,).

        Crossing number: count the edges a ray from the point towards +x crosses.
        """
        straddle = (self.start_y > py) != (self.end_y > py)
        crossed = straddle & (px < self.start_x + (py - self.start_y) * self.inv_slope)
        if len(self.offsets) == 1:
            return np.logical_xor.reduce(crossed, axis=0)
        parity = np.logical_xor.reduceat(crossed, self.offsets, axis=0)
        return np.logical_or.reduce(parity, axis=0)


class ObstacleSet:
    """Obstacle polygons in the ground plane, checked against the platform footprint.

    polygons: sequence of (k_i, 2) [m, m] vertex lists in ``map`` (each validated by
    ``validate_polygon``; stored counter-clockwise). Obstacles may overlap.
    """

    def __init__(self, polygons: Sequence[ArrayLike] = ()) -> None:
        if isinstance(polygons, np.ndarray) and polygons.ndim == 2:
            raise PolygonError(
                f"obstacles: expected a sequence of polygons, got one {polygons.shape} array; "
                "wrap a single polygon in a list"
            )
        polys = []
        for i, points in enumerate(polygons):
            poly = validate_polygon(points, name=f"#{i}")
            poly.flags.writeable = False
            polys.append(poly)
        self._polygons = tuple(polys)
        self._edges = _EdgeTable(polys) if polys else None

    @property
    def polygons(self) -> tuple[np.ndarray, ...]:
        """The validated polygons, each (k, 2) [m, m], counter-clockwise, read-only."""
        return self._polygons

    def __len__(self) -> int:
        return len(self._polygons)

    def __repr__(self) -> str:
        return f"ObstacleSet({self.to_list()!r})"

    def to_list(self) -> list[list[list[float]]]:
        """The polygons as nested lists ``[[[x, y], ...], ...]`` for JSON."""
        return [poly.tolist() for poly in self._polygons]

    def collides(
        self,
        center: ArrayLike,
        heading: ArrayLike,
        length: float,
        width: float,
        margin: float = 0.0,
    ) -> np.ndarray:
        """Whether the footprint touches or overlaps any obstacle.

        center: (..., 2) [m, m] point P in ``map``; heading: (...) [rad] (broadcast with
        ``center[..., 0]``); length, width, margin [m] as in ``footprint_corners``.
        Returns bool of the broadcast batch shape. A non-finite pose counts as colliding.

        Same predicate as section 3e (a footprint edge meets an obstacle edge, eqs 22-27,
        or one encloses the other), evaluated in each footprint's own frame, where the
        grown rectangle is the box ``|x| <= a, |y| <= b``: an obstacle edge meets the closed
        box unless the box's x axis, its y axis or the edge's normal separates them. That
        covers edges crossing, touching, and obstacles inside the footprint. A footprint
        clear of every edge is inside an obstacle exactly when its centre is (crossing
        number). One pass over all batch elements and all obstacle edges.
        """
        center = _as_centers(center)
        heading = np.asarray(heading, dtype=np.float64)
        a, b = _half_extents(length, width, margin)
        batch = center.shape[:-1]
        if heading.shape != batch:
            try:
                batch = np.broadcast_shapes(batch, heading.shape)
            except ValueError as exc:
                raise ScenarioError(
                    f"footprint centers {center.shape} and headings {heading.shape} do not "
                    "broadcast; expected center (..., 2) and heading (...)"
                ) from exc
        edges = self._edges
        if edges is None:
            return np.zeros(batch, dtype=bool)
        if center.shape[:-1] != batch:
            center = np.broadcast_to(center, batch + (2,))
        if heading.shape != batch:
            heading = np.broadcast_to(heading, batch)
        pose = np.ascontiguousarray(center.reshape(-1, 2)).view(np.complex128)[:, 0]  # (B,)
        unturn = np.exp(-1j * heading.reshape(-1))  # rotates map into the footprint frame
        tol = TOLERANCE * (edges.scale + a + b)
        rel = edges.mid - pose  # (E, B) edge midpoints relative to P, map axes
        mid_local = rel * unturn
        half_local = edges.half * unturn
        along, across = np.abs(mid_local.real), np.abs(mid_local.imag)
        half_along, half_across = np.abs(half_local.real), np.abs(half_local.imag)
        normal_offset = np.abs((edges.half_conj * rel).imag)  # |cross(half, rel)|
        apart = along - half_along > a + tol
        apart |= across - half_across > b + tol
        apart |= normal_offset > a * half_across + b * half_along + tol * edges.half_len
        touching = ~np.logical_and.reduce(apart, axis=0)
        inside = edges.contains(pose.real, pose.imag)
        return (touching | inside).reshape(batch)
