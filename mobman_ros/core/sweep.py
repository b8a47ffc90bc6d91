"""The platform footprint swept between poses, against obstacle polygons (ground plane, m).

Between two consecutive poses the footprint rectangle (grown by ``margin``) sweeps, to first
order, the union of the footprint at both poses and of the four quadrilaterals each edge
traces (its two ends moving on straight segments). That union is exactly the region swept
by a translation; a rotation by ``dtheta`` between the poses bends the corners' paths into
arcs whose sagitta is at most ``R (1 - cos(dtheta / 2))``, R the corner radius, and a
curved path of P adds its sagitta ``|dP| |dtheta| / 8``. :func:`swept_collisions`
therefore sub-samples a trajectory (quintic Hermite, as the followers interpolate it) until
both together are below ``SWEEP_TOLERANCE`` per step and grows the footprint by that much:
the test is conservative by at most ``SWEEP_TOLERANCE`` (1e-4 m) plus ``margin``.

The polygon test is exact (:mod:`mobman_ros.core.geometry`'s closed-set predicates): a step
collides when either footprint touches an obstacle (eqs 22-27 plus containment), when a
corner's segment meets an obstacle edge, or when an obstacle vertex lies inside a traced
quadrilateral (an obstacle wholly inside the swept band).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mobman_ros.core.geometry import ObstacleSet, footprint_corners, segments_intersect
from mobman_ros.core.trajectories import interpolate_quintic

SWEEP_TOLERANCE = 1e-4  # m: what the sub-sampled sweep may leave out, added to the margin
MAX_SUBSTEPS = 200  # per plan interval


def swept_step_collisions(
    obstacles: ObstacleSet,
    poses: np.ndarray,
    length: float,
    width: float,
    margin: float = 0.0,
) -> np.ndarray:
    """Whether the footprint swept from pose k to pose k + 1 touches an obstacle.

    poses: (S, 3) ``[x, y, heading]`` [m, m, rad] in ``map``, S >= 1; length, width, margin
    [m] as in :func:`mobman_ros.core.geometry.footprint_corners`. Returns bool (S - 1,) (for
    S == 1, one entry: the footprint at that pose). No sub-sampling: the caller keeps steps
    small (:func:`swept_collisions` does).
    """
    poses = np.asarray(poses, float)
    if poses.ndim != 2 or poses.shape[1] != 3:
        raise ValueError(f"poses must be (S, 3) [x, y, heading], got {poses.shape}")
    at_pose = obstacles.collides(poses[:, :2], poses[:, 2], length, width, margin)
    if poses.shape[0] == 1 or len(obstacles) == 0:
        return at_pose if poses.shape[0] == 1 else np.zeros(poses.shape[0] - 1, bool)
    hit = at_pose[:-1] | at_pose[1:]
    corners = footprint_corners(poses[:, :2], poses[:, 2], length, width, margin)  # (S, 4, 2)
    a, b = corners[:-1], corners[1:]  # (S-1, 4, 2): each corner's segment
    for polygon in obstacles.polygons:
        start, end = polygon, np.roll(polygon, -1, axis=0)  # (k, 2)
        meets = segments_intersect(
            a[:, :, None, :], b[:, :, None, :], start[None, None], end[None, None]
        )  # (S-1, 4, k)
        hit |= meets.any(axis=(1, 2))
        hit |= _inside_traced_quads(a, b, polygon[0])
    return hit


def _inside_traced_quads(a: np.ndarray, b: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Whether ``point`` (2,) lies in a quadrilateral traced by a footprint edge: corners
    i, i+1 at step start ``a`` (S-1, 4, 2) and at step end ``b``. Returns bool (S-1,)."""
    a_next, b_next = np.roll(a, -1, axis=1), np.roll(b, -1, axis=1)
    quad = np.stack((a, a_next, b_next, b), axis=2)  # (S-1, 4 edges, 4 vertices, 2)
    edge = np.roll(quad, -1, axis=2) - quad
    rel = point - quad
    cross = edge[..., 0] * rel[..., 1] - edge[..., 1] * rel[..., 0]  # (S-1, 4, 4)
    inside = np.all(cross >= 0.0, axis=-1) | np.all(cross <= 0.0, axis=-1)
    return inside.any(axis=1)


def substeps_needed(poses: np.ndarray, length: float, width: float, margin: float) -> int:
    """Sub-steps per interval so that the arc sagitta of the corners plus that of P's path
    stays below SWEEP_TOLERANCE for every interval of ``poses`` (S, 3)."""
    if poses.shape[0] < 2:
        return 1
    radius = math.hypot(length / 2 + margin, width / 2 + margin)
    turn = float(np.max(np.abs(np.diff(poses[:, 2]))))
    move = float(np.max(np.hypot(*np.diff(poses[:, :2], axis=0).T)))
    n = 1
    while n < MAX_SUBSTEPS:
        d_theta, d_move = turn / n, move / n
        if radius * (1.0 - math.cos(d_theta / 2.0)) + d_move * d_theta / 8.0 <= SWEEP_TOLERANCE:
            break
        n *= 2
    return min(n, MAX_SUBSTEPS)


class Sweep(NamedTuple):
    """A trajectory's footprint swept step by step: the sub-sample times ``times`` (M,) s
    and whether the sweep from each to the next touches an obstacle, ``hits`` (M - 1,)."""

    times: np.ndarray
    hits: np.ndarray

    def first_contact(self) -> float | None:
        """Start time (s, on the trajectory's clock) of the first swept step that touches an
        obstacle, or None when the whole trajectory is clear."""
        if not self.hits.any():
            return None
        return float(self.times[int(np.argmax(self.hits))])


def swept_collisions(
    obstacles: ObstacleSet,
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    length: float,
    width: float,
    margin: float = 0.0,
) -> Sweep:
    """The footprint swept along a sampled trajectory, sub-sampled to SWEEP_TOLERANCE.

    t: (S,) s; q, qd, qdd: (S, 6) (only x, y, heading are used), interpolated with quintic
    Hermite between samples. Returns the :class:`Sweep` of the sub-samples, the footprint
    grown by ``margin + SWEEP_TOLERANCE``; its :meth:`~Sweep.first_contact` is when the
    footprint first touches an obstacle.
    """
    t = np.asarray(t, float)
    base = np.asarray(q, float)[:, :3]
    n = substeps_needed(base, length, width, margin)
    if n > 1:
        fine = (t[:-1, None] + np.diff(t)[:, None] * np.arange(n)[None, :] / n).ravel()
        fine = np.append(fine, t[-1])
        base, _, _ = interpolate_quintic(
            t, np.asarray(q)[:, :3], np.asarray(qd)[:, :3], np.asarray(qdd)[:, :3], fine
        )
    else:
        fine = t
    hits = swept_step_collisions(obstacles, base, length, width, margin + SWEEP_TOLERANCE)
    return Sweep(fine, hits)
