"""The general method's platform pass: the platform stepped along the sub-step grid, and
the footprint of every sample against the obstacles (``general.GeneralMotion.platform_pass``).

The step is :func:`mobman_ros.core.inverse_kinematics.step_along`, compiled as it is; the
footprint tests are :mod:`.footprint`'s. Both planning backends use this pass (there is no
second, numpy, implementation of it).
"""

from __future__ import annotations

import numpy as np

from mobman_ros.core.inverse_kinematics import step_along
from mobman_ros.core.kernels.constants import Obstacles
from mobman_ros.core.kernels.footprint import footprint_hits, obstacle_circles, overlap_depth
from mobman_ros.core.kernels.jit import jit

_step_along = jit(inline=True)(step_along)


@jit(inline=True)
def step_one(
    start: np.ndarray, heading: np.ndarray, ee_xy: np.ndarray, reach: np.ndarray,
    half_diagonal: float, substeps: int, positions: np.ndarray, stepped: np.ndarray,
    motion: np.ndarray,
) -> None:  # fmt: skip
    """One individual's platform pass (see :func:`step_platforms`): heading, reach (F,) on
    the sub-step grid; fills positions (S, 2), stepped (S,) and motion (S,), the path
    length ``sum |dP| + half_diagonal |d heading|`` of each sample interval (into k)."""
    count = positions.shape[0]
    px, py = start[0], start[1]
    positions[0, 0], positions[0, 1] = px, py
    for k in range(count):
        stepped[k] = True
        motion[k] = 0.0
    for f in range(1, heading.shape[0]):
        k = (f + substeps - 1) // substeps  # the sample interval (k - 1, k] holding f
        mid = 0.5 * (heading[f - 1] + heading[f])
        px, py, step, real = _step_along(px, py, mid, ee_xy[f, 0], ee_xy[f, 1], reach[f])
        if not real:
            stepped[k] = False
        if f % substeps == 0:
            positions[k, 0], positions[k, 1] = px, py
        motion[k] += abs(step) + half_diagonal * abs(heading[f] - heading[f - 1])


@jit(inline=True)
def sample_hits(
    positions: np.ndarray, heading: np.ndarray, motion: np.ndarray, edges: np.ndarray,
    scale: float, circles: np.ndarray, half_length: float, half_width: float, margin: float,
    half_diagonal: float, substeps: int, hits: np.ndarray, depth: np.ndarray,
) -> None:  # fmt: skip
    """Footprint hits (S,) and their depth (S,) m at the samples of one platform pass (see
    :func:`step_platforms`); heading (F,) on the sub-step grid."""
    count = positions.shape[0]
    for k in range(count):
        hits[k] = False
        depth[k] = 0.0
    if edges.shape[0] == 0:
        return
    for k in range(count):
        sweep = motion[k]
        if k + 1 < count and motion[k + 1] > sweep:
            sweep = motion[k + 1]
        grow = margin + 0.5 * sweep
        # a footprint whose centre is farther from every polygon's circle than its grown
        # half diagonal (<= half_diagonal + sqrt(2) grow) touches none
        near = False
        for j in range(circles.shape[0]):
            dx = positions[k, 0] - circles[j, 0]
            dy = positions[k, 1] - circles[j, 1]
            limit = circles[j, 2] + half_diagonal + 1.5 * grow + 1e-9 * (1.0 + scale)
            if dx * dx + dy * dy <= limit * limit:
                near = True
                break
        if not near:
            continue
        cx, cy, th = positions[k, 0], positions[k, 1], heading[k * substeps]
        a, b = half_length + grow, half_width + grow
        hits[k] = footprint_hits(cx, cy, th, a, b, edges, scale)
        if hits[k]:
            depth[k] = overlap_depth(cx, cy, th, a, b, edges)


@jit
def _step_platforms(
    start: np.ndarray, heading: np.ndarray, ee_xy: np.ndarray, reach: np.ndarray,
    obstacles: Obstacles, half_length: float, half_width: float, margin: float,
    half_diagonal: float, substeps: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    pop, fine_count = heading.shape
    count = (fine_count - 1) // substeps + 1
    positions = np.empty((pop, count, 2))
    stepped = np.ones((pop, count), dtype=np.bool_)
    hits = np.zeros((pop, count), dtype=np.bool_)
    depth = np.zeros((pop, count))
    motion = np.zeros(count)
    edges, scale = obstacles.edges, obstacles.scale
    circles = obstacle_circles(edges)
    for p in range(pop):
        step_one(
            start, heading[p], ee_xy, reach[p], half_diagonal, substeps, positions[p],
            stepped[p], motion,
        )  # fmt: skip
        sample_hits(
            positions[p], heading[p], motion, edges, scale, circles, half_length, half_width,
            margin, half_diagonal, substeps, hits[p], depth[p],
        )  # fmt: skip
    return positions, stepped, hits, depth


def step_platforms(
    start: np.ndarray, heading: np.ndarray, ee_xy: np.ndarray, reach: np.ndarray,
    obstacles: Obstacles, half_length: float, half_width: float, margin: float,
    half_diagonal: float, substeps: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Platform positions (P, S, 2), stepped (P, S), footprint hits (P, S) and their depth
    (P, S) m of a population.

    start: (2,) m; heading, reach: (P, F) rad, m and ee_xy: (F, 2) m on the sub-step grid,
    ``substeps`` steps per sample interval (F = (S - 1) substeps + 1). Each step goes along
    the mean heading of its two points to the root of ``|P + d u - E| = rho`` nearest to P
    (inverse_kinematics.step_along, as track_platform). Sample k's footprint is tested
    grown by ``margin`` plus half the largest path length ``sum |dP| + half_diagonal |d
    heading|`` of its two neighbouring sample intervals: every point of the footprint moving
    between two samples stays within that distance of its place at one of them (to second
    order in the step). A hit's depth is :func:`.footprint.overlap_depth` of the grown
    footprint.
    """
    return _step_platforms(
        *(np.ascontiguousarray(a, dtype=float) for a in (start, heading, ee_xy, reach)),
        obstacles, float(half_length), float(half_width), float(margin),
        float(half_diagonal), int(substeps),
    )  # fmt: skip
