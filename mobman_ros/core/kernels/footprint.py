"""The footprint against the obstacles (section 3e), one pose at a time.

:func:`footprint_hits` is ``ObstacleSet.collides`` (eqs 22-27 plus containment) with the
same tolerance, :data:`mobman_ros.core.geometry.TOLERANCE`; :func:`overlap_depth` grades a
hit for the general method's violation.
"""

from __future__ import annotations

import math

import numpy as np

from mobman_ros.core.geometry import TOLERANCE
from mobman_ros.core.kernels.constants import (
    END_Y,
    HALF_LEN,
    HALF_X,
    HALF_Y,
    INV_SLOPE,
    MID_X,
    MID_Y,
    POLYGON,
    START_X,
    START_Y,
    Obstacles,
)
from mobman_ros.core.kernels.jit import jit


@jit(inline=True)
def footprint_hits(
    cx: float, cy: float, heading: float, a: float, b: float, edges: np.ndarray, scale: float
) -> bool:
    """ObstacleSet.collides for one pose: box |x| <= a, |y| <= b in the footprint frame.

    edges, scale: :class:`Obstacles`. An edge meets the box unless the box's x axis, its
    y axis or the edge's normal separates them (eqs 22-27's edge tests, touching
    included); a footprint clear of every edge is inside an obstacle when its centre is
    (crossing number, one parity per polygon). Non-finite poses collide (every separation
    test is False).
    """
    count = edges.shape[0]
    if count == 0:
        return False
    c, s = math.cos(heading), math.sin(heading)
    tol = TOLERANCE * (scale + a + b)
    for e in range(count):
        rx = edges[e, MID_X] - cx
        ry = edges[e, MID_Y] - cy
        hx, hy = edges[e, HALF_X], edges[e, HALF_Y]
        along = abs(rx * c - ry * -s)  # (rel * exp(-i heading)).real
        across = abs(rx * -s + ry * c)
        half_along = abs(hx * c - hy * -s)
        half_across = abs(hx * -s + hy * c)
        normal_offset = abs(hx * ry + -hy * rx)  # |(conj(half) * rel).imag|
        apart = (
            along - half_along > a + tol
            or across - half_across > b + tol
            or normal_offset > a * half_across + b * half_along + tol * edges[e, HALF_LEN]
        )
        if not apart:
            return True
    inside = False  # crossing number of a ray from the centre towards +x
    for e in range(count):
        if e > 0 and edges[e, POLYGON] != edges[e - 1, POLYGON]:
            if inside:
                return True
            inside = False
        sy = edges[e, START_Y]
        straddle = (sy > cy) != (edges[e, END_Y] > cy)
        if straddle and cx < edges[e, START_X] + (cy - sy) * edges[e, INV_SLOPE]:
            inside = not inside
    return inside


@jit(inline=True)
def overlap_depth(
    cx: float, cy: float, heading: float, a: float, b: float, edges: np.ndarray
) -> float:
    """How deep the box |x| <= a, |y| <= b of a footprint pose reaches into the obstacles, m.

    Per polygon, the least overlap of the two shapes' projections onto the box's two axes
    and the polygon's edge normals (separating axes): positive whenever they intersect (two
    intersecting shapes overlap in every projection), the depth of the least translation
    that separates them for a convex polygon, a lower bound of it otherwise. Returns the
    largest over the polygons, 0 when every polygon is apart along some axis.
    """
    count = edges.shape[0]
    c, s = math.cos(heading), math.sin(heading)
    deepest = 0.0
    first = 0
    while first < count:
        last = first
        while last + 1 < count and edges[last + 1, POLYGON] == edges[first, POLYGON]:
            last += 1
        least = math.inf
        for axis in range(last - first + 3):
            if axis == 0:
                wx, wy = c, s
            elif axis == 1:
                wx, wy = -s, c
            else:
                e = first + axis - 2
                hx, hy = edges[e, HALF_X], edges[e, HALF_Y]
                norm = math.sqrt(hx * hx + hy * hy)
                if norm == 0.0:
                    continue
                wx, wy = -hy / norm, hx / norm
            centre = wx * cx + wy * cy
            radius = a * abs(wx * c + wy * s) + b * abs(-wx * s + wy * c)
            low, high = math.inf, -math.inf
            for v in range(first, last + 1):
                projection = wx * edges[v, START_X] + wy * edges[v, START_Y]
                low, high = min(low, projection), max(high, projection)
            least = min(least, min(high, centre + radius) - max(low, centre - radius))
        deepest = max(deepest, least)
        first = last + 1
    return deepest


@jit
def footprints_collide(
    centers: np.ndarray, headings: np.ndarray, half_length: float, half_width: float,
    obstacles: Obstacles,
) -> np.ndarray:  # fmt: skip
    """Whether each footprint touches an obstacle: centers (B, 2) m, headings (B,) rad,
    half extents (margin included) m. Returns (B,) bool, as ObstacleSet.collides."""
    out = np.empty(centers.shape[0], dtype=np.bool_)
    edges, scale = obstacles.edges, obstacles.scale
    for b in range(centers.shape[0]):
        out[b] = footprint_hits(
            centers[b, 0], centers[b, 1], headings[b], half_length, half_width, edges, scale
        )
    return out


@jit
def obstacle_circles(edges: np.ndarray) -> np.ndarray:
    """A circle round each polygon of an edge table: (J, 3) centre x, y (the mean of its
    edge midpoints) and radius (to its farthest vertex), m."""
    polygons = int(edges[-1, POLYGON]) + 1 if edges.shape[0] else 0
    circles = np.zeros((polygons, 3))
    counts = np.zeros(polygons)
    for e in range(edges.shape[0]):
        j = int(edges[e, POLYGON])
        circles[j, 0] += edges[e, MID_X]
        circles[j, 1] += edges[e, MID_Y]
        counts[j] += 1.0
    for j in range(polygons):
        circles[j, 0] /= counts[j]
        circles[j, 1] /= counts[j]
    for e in range(edges.shape[0]):
        j = int(edges[e, POLYGON])
        for sign in (-1.0, 1.0):
            vx = edges[e, MID_X] + sign * edges[e, HALF_X] - circles[j, 0]
            vy = edges[e, MID_Y] + sign * edges[e, HALF_Y] - circles[j, 1]
            circles[j, 2] = max(circles[j, 2], math.sqrt(vx * vx + vy * vy))
    return circles
