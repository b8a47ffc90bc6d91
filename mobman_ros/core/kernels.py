"""Compiled kernels for the planning problem's hot path (numba), with a pure-Python fallback.

:meth:`PlanningProblem.evaluate <mobman_ros.core.problem.PlanningProblem.evaluate>` spends
its time in a sequential pass over the via-points (platform stepping, eq-41 regeneration,
bound and collision checks) that numpy can only vectorise across the population, at some
fifty small array operations per via-point. The kernels here run the same arithmetic one
individual at a time, scalar by scalar, in machine code: the via-point pass, the rates at
the via-points, the Newton-Euler pass of :mod:`mobman_ros.core.dynamics`, the cost of eq 21
and the footprint test of :mod:`mobman_ros.core.geometry` (eqs 22-27 plus containment).

Every formula mirrors its numpy reference operation for operation (same order, same
guards), so results agree to rounding: the numpy path stays the reference and
``test/core/test_kernels.py`` checks the two against each other. The one known source of
difference is ``arcsin``, which numpy evaluates with its own SIMD routine and the kernel
with the C library: 1 ulp at most.

numba is optional: without it :data:`AVAILABLE` is False, the functions below are plain
Python (correct, slow) and the core uses its numpy path. :data:`ENABLED` (False when the
environment sets ``MOBMAN_ROS_KERNELS=0``) is what the problem consults on every call.
Compiled code is cached next to this module (``cache=True``; numba falls back to a user
cache directory, or ``NUMBA_CACHE_DIR``, where the package is read-only), so only the first
process after an install pays the compilation (about 10 s here); later processes pay the
numba import and the cache load once (about 0.6 s here). :func:`warm_up` does either on
demand, e.g. when a node starts. The kernels release the GIL (``nogil``), so a planning
worker thread does not stall an executor thread.

Units and frames as in the rest of the core: ``map`` frame, metres, radians, seconds.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

try:  # pragma: no cover - which branch runs depends on the environment
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover
    numba = None
    AVAILABLE = False

ENABLED = AVAILABLE and os.environ.get("MOBMAN_ROS_KERNELS", "1") != "0"


def _jit(function=None, *, inline: bool = False):
    """``numba.njit`` with numpy's floating-point error semantics (inf/nan, no exceptions).

    ``inline=True`` for the helpers called per via-point: inlined at numba's level, a call
    costs nothing, whereas a real call passing :class:`Constants` costs about 0.2 us in
    reference counting of its arrays (measured), more than the arithmetic of a via-point.
    """
    if function is None:
        return lambda f: _jit(f, inline=inline)
    if numba is None:  # pragma: no cover
        return function
    options = {"inline": "always"} if inline else {}
    return numba.njit(cache=True, nogil=True, error_model="numpy", **options)(function)


# Same values as mobman_ros.core.geometry.TOLERANCE and the inverse_kinematics thresholds;
# test_kernels checks they agree.
TOLERANCE = 1e-12
MIN_FOREARM_COSINE = 0.02
MIN_ALONG_HEADING_COSINE = 0.05
MIN_REACH = 0.05
# The violation of a sample whose footprint hits an obstacle: this plus the depth of the hit
# (_overlap_depth) per general.BOUND_SCALE, so the search sees how far a motion is from clear.
HIT_FLOOR = 0.1


# Columns of the obstacle edge table (one row per polygon edge, polygons in order).
_MID_X, _MID_Y, _HALF_X, _HALF_Y, _HALF_LEN = 0, 1, 2, 3, 4  # midpoint, half edge, |half| [m]
_START_X, _START_Y, _END_Y, _INV_SLOPE, _POLYGON = 5, 6, 7, 8, 9  # crossing-number test
EDGE_COLUMNS = 10


class Obstacles(NamedTuple):
    """The edges of the obstacle polygons as one table, as geometry's edge table.

    edges: (E, EDGE_COLUMNS): midpoint x, y, half edge vector x, y and its length [m];
    start x, y, end y [m] and dx/dy (0 for a horizontal edge) for the crossing-number test;
    index of the edge's polygon. scale: largest |vertex coordinate| [m] (sets the touching
    tolerance). One array rather than several: every array an inlined kernel receives is
    reference-counted (atomically) per call.
    """

    edges: np.ndarray
    scale: float


def obstacle_edges(polygons: Sequence[np.ndarray]) -> Obstacles:
    """Edge table of validated polygons (each (k, 2), counter-clockwise), as geometry's."""
    if len(polygons) == 0:
        return Obstacles(np.zeros((0, EDGE_COLUMNS)), 0.0)
    starts = np.concatenate([np.asarray(p, float) for p in polygons])
    ends = np.concatenate([np.roll(np.asarray(p, float), -1, axis=0) for p in polygons])
    rise = ends[:, 1] - starts[:, 1]
    inv_slope = np.divide(
        ends[:, 0] - starts[:, 0], rise, out=np.zeros_like(rise), where=rise != 0.0
    )
    half = 0.5 * (ends - starts)
    table = np.empty((len(starts), EDGE_COLUMNS))
    table[:, [_MID_X, _MID_Y]] = 0.5 * (starts + ends)
    table[:, [_HALF_X, _HALF_Y]] = half
    table[:, _HALF_LEN] = np.hypot(half[:, 0], half[:, 1])
    table[:, [_START_X, _START_Y]] = starts
    table[:, _END_Y] = ends[:, 1]
    table[:, _INV_SLOPE] = inv_slope
    table[:, _POLYGON] = np.repeat(np.arange(len(polygons)), [len(p) for p in polygons])
    return Obstacles(table, float(np.max(np.abs(starts))))


class Constants(NamedTuple):
    """Everything the evaluation kernel needs that does not change between calls.

    Robot (SI): l4, l5, l6; inertial constants of the Newton-Euler pass as in
    ``dynamics._Chain``; bounds (3, 2) of [yaw, shoulder, elbow] (rad); torque_limits (5,)
    N m. Problem: via_times (N,) s; ee_pos, ee_vel, ee_acc (N, 3) the path at the
    via-points; start_xy (2,) m; branch +-1 (eq 45's branch); heading_step, shoulder_step
    (rad), max_multiple, attempts: eq 41's regeneration; margin (m) and half extents of the
    footprint (m); eps, lam, max_manipulability: eq 21; obstacles: :class:`Obstacles`;
    duration T (s), start and goal values (rad) and start rates (rad/s) of heading and
    shoulder: the quintics of eqs 29-39; repair_seed: mixed into eq 41's draws.
    """

    l4: float
    l5: float
    l6: float
    platform_inertia: float
    base_mass: float
    upper_arm_com: float
    upper_arm_mass: float
    upper_arm_inertia: float
    forearm_com: float
    forearm_mass: float
    forearm_inertia: float
    gravity: float
    wheel_radius: float
    track: float
    bounds: np.ndarray
    torque_limits: np.ndarray
    via_times: np.ndarray
    ee_pos: np.ndarray
    ee_vel: np.ndarray
    ee_acc: np.ndarray
    start_xy: np.ndarray
    branch: float
    heading_step: float
    shoulder_step: float
    max_multiple: int
    attempts: int
    half_length: float
    half_width: float
    margin: float
    eps: float
    lam: float
    max_manipulability: float
    obstacles: Obstacles
    duration: float
    heading_start: float
    heading_goal: float
    heading_rate: float
    shoulder_start: float
    shoulder_goal: float
    shoulder_rate: float
    repair_seed: int


# --- angles ---------------------------------------------------------------------------
@_jit
def _wrap(angle: float) -> float:
    """Wrap to (-pi, pi] exactly as ``pi - np.mod(pi - angle, 2 pi)`` (numpy's divmod)."""
    period = 2.0 * math.pi
    a = math.pi - angle
    m = a if -period < a < period else np.fmod(a, period)  # fmod is exact: a itself there
    if m != 0.0:
        if m < 0.0:
            m += period
    else:
        m = 0.0
    return math.pi - m


# --- eq 41's draws ----------------------------------------------------------------------
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_SALT_B = np.uint64(0xD1B54A32D192ED03)


@_jit
def _mix64(v: np.uint64) -> np.uint64:
    """SplitMix64 finaliser (wrapping uint64 arithmetic), as problem._mix64."""
    v = (v ^ (v >> np.uint64(30))) * _M1
    v = (v ^ (v >> np.uint64(27))) * _M2
    return v ^ (v >> np.uint64(31))


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


@_jit
def individual_key(x: np.ndarray, seed: int) -> np.uint64:
    """problem._individual_keys for one parameter vector x (D,): a hash of its exact bits."""
    bits = x.view(np.uint64)
    key = np.uint64(seed) * _GOLDEN + np.uint64(1)
    for d in range(bits.shape[0]):
        key = _mix64(key ^ bits[d])
    return key


@_jit
def draw_multiples(key: np.uint64, j: int, attempt: int, max_multiple: int) -> tuple[int, int]:
    """The integers (r_heading, r_shoulder) in [-max_multiple, max_multiple] of eq 41 for one
    individual's key, via-point j and attempt number: problem._draw_multiples, one entry."""
    span = np.uint64(2 * max_multiple + 1)
    salt = np.uint64(j * 1_000_003) + np.uint64(attempt) * np.uint64(7_919)
    a = _mix64(key ^ (salt * np.uint64(2) + np.uint64(1)))
    b = _mix64(a ^ _SALT_B)
    return np.int64(a % span) - max_multiple, np.int64(b % span) - max_multiple


# --- footprint against obstacles (section 3e) -------------------------------------------
@_jit(inline=True)
def _footprint_hits(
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
        rx = edges[e, _MID_X] - cx
        ry = edges[e, _MID_Y] - cy
        hx, hy = edges[e, _HALF_X], edges[e, _HALF_Y]
        along = abs(rx * c - ry * -s)  # (rel * exp(-i heading)).real
        across = abs(rx * -s + ry * c)
        half_along = abs(hx * c - hy * -s)
        half_across = abs(hx * -s + hy * c)
        normal_offset = abs(hx * ry + -hy * rx)  # |(conj(half) * rel).imag|
        apart = (
            along - half_along > a + tol
            or across - half_across > b + tol
            or normal_offset > a * half_across + b * half_along + tol * edges[e, _HALF_LEN]
        )
        if not apart:
            return True
    inside = False  # crossing number of a ray from the centre towards +x
    for e in range(count):
        if e > 0 and edges[e, _POLYGON] != edges[e - 1, _POLYGON]:
            if inside:
                return True
            inside = False
        sy = edges[e, _START_Y]
        straddle = (sy > cy) != (edges[e, _END_Y] > cy)
        if straddle and cx < edges[e, _START_X] + (cy - sy) * edges[e, _INV_SLOPE]:
            inside = not inside
    return inside


@_jit(inline=True)
def _overlap_depth(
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
        while last + 1 < count and edges[last + 1, _POLYGON] == edges[first, _POLYGON]:
            last += 1
        least = math.inf
        for axis in range(last - first + 3):
            if axis == 0:
                wx, wy = c, s
            elif axis == 1:
                wx, wy = -s, c
            else:
                e = first + axis - 2
                hx, hy = edges[e, _HALF_X], edges[e, _HALF_Y]
                norm = math.sqrt(hx * hx + hy * hy)
                if norm == 0.0:
                    continue
                wx, wy = -hy / norm, hx / norm
            centre = wx * cx + wy * cy
            radius = a * abs(wx * c + wy * s) + b * abs(-wx * s + wy * c)
            low, high = math.inf, -math.inf
            for v in range(first, last + 1):
                projection = wx * edges[v, _START_X] + wy * edges[v, _START_Y]
                low, high = min(low, projection), max(high, projection)
            least = min(least, min(high, centre + radius) - max(low, centre - radius))
        deepest = max(deepest, least)
        first = last + 1
    return deepest


@_jit
def footprints_collide(
    centers: np.ndarray, headings: np.ndarray, half_length: float, half_width: float,
    obstacles: Obstacles,
) -> np.ndarray:  # fmt: skip
    """Whether each footprint touches an obstacle: centers (B, 2) m, headings (B,) rad,
    half extents (margin included) m. Returns (B,) bool, as ObstacleSet.collides."""
    out = np.empty(centers.shape[0], dtype=np.bool_)
    edges, scale = obstacles.edges, obstacles.scale
    for b in range(centers.shape[0]):
        out[b] = _footprint_hits(
            centers[b, 0], centers[b, 1], headings[b], half_length, half_width, edges, scale
        )
    return out


# --- the general method's platform pass (general.step_platforms) ----------------------
@_jit
def obstacle_circles(edges: np.ndarray) -> np.ndarray:
    """A circle round each polygon of an edge table: (J, 3) centre x, y (the mean of its
    edge midpoints) and radius (to its farthest vertex), m."""
    polygons = int(edges[-1, _POLYGON]) + 1 if edges.shape[0] else 0
    circles = np.zeros((polygons, 3))
    counts = np.zeros(polygons)
    for e in range(edges.shape[0]):
        j = int(edges[e, _POLYGON])
        circles[j, 0] += edges[e, _MID_X]
        circles[j, 1] += edges[e, _MID_Y]
        counts[j] += 1.0
    for j in range(polygons):
        circles[j, 0] /= counts[j]
        circles[j, 1] /= counts[j]
    for e in range(edges.shape[0]):
        j = int(edges[e, _POLYGON])
        for sign in (-1.0, 1.0):
            vx = edges[e, _MID_X] + sign * edges[e, _HALF_X] - circles[j, 0]
            vy = edges[e, _MID_Y] + sign * edges[e, _HALF_Y] - circles[j, 1]
            circles[j, 2] = max(circles[j, 2], math.sqrt(vx * vx + vy * vy))
    return circles


@_jit(inline=True)
def _step_one(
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
        ux, uy = math.cos(mid), math.sin(mid)
        ox, oy = px - ee_xy[f, 0], py - ee_xy[f, 1]
        b = ux * ox + uy * oy
        c = ox * ox + oy * oy - reach[f] * reach[f]
        disc = b * b - c
        if disc < 0.0:
            stepped[k] = False
            disc = 0.0
        big = -(b + math.copysign(math.sqrt(disc), b if b != 0.0 else 1.0))
        step = c / big if big != 0.0 else 0.0
        px, py = px + step * ux, py + step * uy
        if f % substeps == 0:
            positions[k, 0], positions[k, 1] = px, py
        motion[k] += abs(step) + half_diagonal * abs(heading[f] - heading[f - 1])


@_jit(inline=True)
def _sample_hits(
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
        hits[k] = _footprint_hits(cx, cy, th, a, b, edges, scale)
        if hits[k]:
            depth[k] = _overlap_depth(cx, cy, th, a, b, edges)


@_jit
def step_platforms(
    start: np.ndarray, heading: np.ndarray, ee_xy: np.ndarray, reach: np.ndarray,
    obstacles: Obstacles, half_length: float, half_width: float, margin: float,
    half_diagonal: float, substeps: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Platform positions (P, S, 2), stepped (P, S), footprint hits (P, S) and their depth
    (P, S) m of a population.

    start: (2,) m; heading, reach: (P, F) rad, m and ee_xy: (F, 2) m on the sub-step grid,
    ``substeps`` steps per sample interval (F = (S - 1) substeps + 1). Each step goes along
    the mean heading of its two points to the root of ``|P + d u - E| = rho`` nearest to P
    (inverse_kinematics.track_platform, the same arithmetic). Sample k's footprint is tested
    grown by ``margin`` plus half the largest path length ``sum |dP| + half_diagonal |d
    heading|`` of its two neighbouring sample intervals: every point of the footprint moving
    between two samples stays within that distance of its place at one of them (to second
    order in the step). A hit's depth is :func:`_overlap_depth` of the grown footprint.
    """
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
        _step_one(
            start, heading[p], ee_xy, reach[p], half_diagonal, substeps, positions[p],
            stepped[p], motion,
        )  # fmt: skip
        _sample_hits(
            positions[p], heading[p], motion, edges, scale, circles, half_length, half_width,
            margin, half_diagonal, substeps, hits[p], depth[p],
        )  # fmt: skip
    return positions, stepped, hits, depth


@_jit(inline=True)
def _start_motion(rate: float, acc: float, settle: float, t: float) -> tuple[float, float, float]:
    """general.start_profile at one time: ``(v0 t + a0 t^2 / 2) w(t / settle)`` and rates."""
    if t >= settle:
        return 0.0, 0.0, 0.0
    u = t / settle
    w = 1.0 - u**4 * (35.0 - 84.0 * u + 70.0 * u * u - 20.0 * u**3)
    w_1 = -140.0 * u**3 * (1.0 - u) ** 3 / settle
    w_2 = -420.0 * u * u * (1.0 - u) ** 2 * (1.0 - 2.0 * u) / (settle * settle)
    p, p_1 = rate * t + 0.5 * acc * t * t, rate + acc * t
    return p * w, p_1 * w + p * w_1, acc * w + 2.0 * p_1 * w_1 + p * w_2


@_jit(inline=True)
def _encoded_value(
    start: np.ndarray, goal: float, x: np.ndarray, first: int, terms: int, settle: float,
    t: float, sigma: float, basis: np.ndarray, i: int,
) -> float:  # fmt: skip
    """An encoded joint's value at fine point i (general.GeneralMotion.encoded, position)."""
    value = start[0] + (goal - start[0]) * sigma + _start_motion(start[1], start[2], settle, t)[0]
    for j in range(terms):
        value += x[first + j] * basis[0, j, i]
    return value


@_jit
def general_population(
    k: Constants, times: np.ndarray, ee_pos: np.ndarray, ee_vel: np.ndarray,
    ee_acc: np.ndarray, heading_start: np.ndarray, shoulder_start: np.ndarray,
    basis: np.ndarray, x: np.ndarray, half_diagonal: float, bound_scale: float,
    via_z: np.ndarray, via_basis: np.ndarray, substeps: int, sigma: np.ndarray,
    via_sigma: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """general.GeneralMotion.rollout's figures, one individual at a time: the same arithmetic.

    times: (F,) the platform's sub-step grid (s), every ``substeps``-th point a sample;
    ee_pos, ee_vel, ee_acc: (F, 3) the path there;
    heading_start, shoulder_start: (3,) value, rate, acceleration at t = 0; basis: (3, K, F)
    the shape bumps and their two derivatives there; x: (P, 2 + 2K) genes; via_z: (N,) the
    path's height at the via-points k.via_times, via_basis: (K, N) the bumps there; sigma:
    (3, F) general.goal_profile on the grid, via_sigma: (N,) its value at the via-points (the
    encoded joints are general.GeneralMotion.encoded: start value, goal step, the start
    state's own motion dying out within the settle gene x[:, -1], shape bumps). Between the
    samples the platform pass needs only the heading and the reach rho, so only their values
    are computed there; at the samples every rate too. Returns cost (P,) (inf where
    invalid), valid, violation, total torque and the sum of w over the via-points (P,).
    """
    pop, fine_count = x.shape[0], times.shape[0]
    count = (fine_count - 1) // substeps + 1
    terms = basis.shape[1]
    l4, l5, l6, branch = k.l4, k.l5, k.l6, k.branch
    cost = np.empty(pop)
    valid = np.empty(pop, dtype=np.bool_)
    violation = np.empty(pop)
    total = np.empty(pop)
    w_sum = np.empty(pop)
    th = np.empty((3, count))  # heading, shoulder, elbow and rho with rates, at the samples
    sh = np.empty((3, count))
    el = np.empty((3, count))
    rho = np.empty((3, count))
    trig = np.empty((4, count))  # cos, sin of the shoulder and of the forearm, at the samples
    elbow_ok = np.empty(count, dtype=np.bool_)
    heading_f = np.empty(fine_count)  # heading and rho on the sub-step grid
    reach_f = np.empty(fine_count)
    platform = np.empty((count, 2))
    stepped = np.empty(count, dtype=np.bool_)
    hits = np.empty(count, dtype=np.bool_)
    depth = np.empty(count)
    motion = np.empty(count)
    edges, scale = k.obstacles.edges, k.obstacles.scale
    circles = obstacle_circles(edges)
    q, qd, qdd, tau = np.empty(6), np.empty(6), np.empty(6), np.empty(5)
    for p in range(pop):
        tau_s = x[p, 2 + 2 * terms]
        w_via = 0.0  # the paper's figure: w at the via-points (shoulder and elbow only)
        for i in range(k.via_times.shape[0]):
            th5 = shoulder_start[0] + (x[p, 1] - shoulder_start[0]) * via_sigma[i]
            th5 += _start_motion(shoulder_start[1], shoulder_start[2], tau_s, k.via_times[i])[0]
            for j in range(terms):
                th5 += x[p, 2 + terms + j] * via_basis[j, i]
            sine = min(max((via_z[i] - l4 - l5 * math.sin(th5)) / l6, -1.0), 1.0)
            forearm = math.asin(sine) if branch > 0 else math.pi - math.asin(sine)
            elbow = _wrap(forearm - th5)
            reach_via = l5 * math.cos(th5) + l6 * math.cos(th5 + elbow)
            w_via += abs(l5 * l6 * math.sin(elbow) * reach_via)
        w_sum[p] = w_via
        for i in range(fine_count):
            if i % substeps != 0:  # between samples: the heading and rho only
                heading_f[i] = _encoded_value(
                    heading_start, x[p, 0], x[p], 2, terms, tau_s, times[i], sigma[0, i],
                    basis, i,
                )  # fmt: skip
                th5 = _encoded_value(
                    shoulder_start, x[p, 1], x[p], 2 + terms, terms, tau_s, times[i],
                    sigma[0, i], basis, i,
                )  # fmt: skip
                sine = min(max((ee_pos[i, 2] - l4 - l5 * math.sin(th5)) / l6, -1.0), 1.0)
                # cos(theta5 + theta6) = cos(forearm), eq 45's branch: no arcsin needed
                reach_f[i] = l5 * math.cos(th5) + l6 * branch * math.sqrt(1.0 - sine * sine)
                continue
            n = i // substeps
            for joint in range(2):
                start = heading_start if joint == 0 else shoulder_start
                out = th if joint == 0 else sh
                span = x[p, joint] - start[0]
                first = 2 + joint * terms
                a = start[0] + span * sigma[0, i]
                b = span * sigma[1, i]
                c = span * sigma[2, i]
                own = _start_motion(start[1], start[2], tau_s, times[i])
                a, b, c = a + own[0], b + own[1], c + own[2]
                for j in range(terms):
                    amplitude = x[p, first + j]
                    a += amplitude * basis[0, j, i]
                    b += amplitude * basis[1, j, i]
                    c += amplitude * basis[2, j, i]
                out[0, n], out[1, n], out[2, n] = a, b, c
            # elbow_from_height (eq 45) and reach_profile
            th5, th5_d, th5_dd = sh[0, n], sh[1, n], sh[2, n]
            z, z_d, z_dd = ee_pos[i, 2], ee_vel[i, 2], ee_acc[i, 2]
            c5, s5 = math.cos(th5), math.sin(th5)
            sine = (z - l4 - l5 * s5) / l6
            sine_d = (z_d - l5 * c5 * th5_d) / l6
            sine_dd = (z_dd - l5 * (c5 * th5_dd - s5 * (th5_d * th5_d))) / l6
            clipped = min(max(sine, -1.0), 1.0)
            cosine = branch * math.sqrt(1.0 - clipped * clipped)
            elbow_ok[n] = abs(sine) <= 1.0 and abs(cosine) >= MIN_FOREARM_COSINE
            safe_cosine = cosine if elbow_ok[n] else 1.0
            forearm = math.asin(clipped) if branch > 0 else math.pi - math.asin(clipped)
            forearm_d = sine_d / safe_cosine
            forearm_dd = (sine_dd + clipped * (forearm_d * forearm_d)) / safe_cosine
            el[0, n] = _wrap(forearm - th5)
            el[1, n], el[2, n] = forearm_d - th5_d, forearm_dd - th5_dd
            th56_d, th56_dd = th5_d + el[1, n], th5_dd + el[2, n]
            # theta5 + theta6 is the forearm's angle (mod 2 pi): its cosine and sine are eq
            # 45's cosine and sine
            c56, s56 = cosine, clipped
            trig[0, n], trig[1, n], trig[2, n], trig[3, n] = c5, s5, c56, s56
            rho[0, n] = l5 * c5 + l6 * c56
            rho[1, n] = -l5 * s5 * th5_d - l6 * s56 * th56_d
            rho[2, n] = -l5 * (c5 * (th5_d * th5_d) + s5 * th5_dd) - l6 * (
                c56 * (th56_d * th56_d) + s56 * th56_dd
            )
            heading_f[i], reach_f[i] = th[0, n], rho[0, n]
        _step_one(
            k.start_xy, heading_f, ee_pos[:, :2], reach_f, half_diagonal, substeps, platform,
            stepped, motion,
        )  # fmt: skip
        _sample_hits(
            platform, heading_f, motion, edges, scale, circles, k.half_length, k.half_width,
            k.margin, half_diagonal, substeps, hits, depth,
        )  # fmt: skip
        bad_total = 0.0
        effort_total = 0.0
        deficit_total = 0.0
        previous_effort = 0.0
        previous_deficit = 0.0
        for n in range(count):
            i = n * substeps  # the sample's index on the sub-step grid
            t_h, t_hd, t_hdd = th[0, n], th[1, n], th[2, n]
            r, r_d, r_dd = rho[0, n], rho[1, n], rho[2, n]
            # platform_speed (eq 46)
            px, py = platform[n, 0], platform[n, 1]
            ex, ey = ee_pos[i, 0], ee_pos[i, 1]
            evx, evy = ee_vel[i, 0], ee_vel[i, 1]
            eax, eay = ee_acc[i, 0], ee_acc[i, 1]
            dx, dy = px - ex, py - ey
            ux, uy = math.cos(t_h), math.sin(t_h)
            along = dx * ux + dy * uy
            across = -dx * uy + dy * ux
            speed_ok = abs(along) >= MIN_ALONG_HEADING_COSINE * max(r, MIN_REACH)
            safe_along = along if speed_ok else 1.0
            v = (r * r_d + dx * evx + dy * evy) / safe_along
            ddx, ddy = v * ux - evx, v * uy - evy
            v_d = (
                r_d * r_d + r * r_dd - (ddx * ddx + ddy * ddy) - v * t_hd * across
                + dx * eax + dy * eay
            ) / safe_along  # fmt: skip
            pvx, pvy = v * ux, v * uy
            turn = v * t_hd
            pax, pay = v_d * ux + turn * -uy, v_d * uy + turn * ux
            # yaw_profile
            d0, d1 = ex - px, ey - py
            dv0, dv1 = evx - pvx, evy - pvy
            da0, da1 = eax - pax, eay - pay
            norm2 = d0 * d0 + d1 * d1
            cross = d0 * dv1 - d1 * dv0
            cross_d = d0 * da1 - d1 * da0
            norm2_d = 2 * (d0 * dv0 + d1 * dv1)
            yaw = _wrap(math.atan2(d1, d0) - t_h)
            distance = math.sqrt(norm2)  # phi = theta3 + theta4 is the direction of (d0, d1)
            yaw_d = cross / norm2 - t_hd
            yaw_dd = (cross_d * norm2 - cross * norm2_d) / (norm2 * norm2) - t_hdd
            q[0], q[1], q[2], q[3], q[4], q[5] = px, py, t_h, yaw, sh[0, n], el[0, n]
            qd[0], qd[1], qd[2], qd[3], qd[4], qd[5] = pvx, pvy, t_hd, yaw_d, sh[1, n], el[1, n]
            qdd[0], qdd[1], qdd[2] = pax, pay, t_hdd
            qdd[3], qdd[4], qdd[5] = yaw_dd, sh[2, n], el[2, n]
            # theta6 = forearm - theta5: its cosine and sine by the angle difference
            c5, s5, c56, s56 = trig[0, n], trig[1, n], trig[2, n], trig[3, n]
            c6, s6 = c56 * c5 + s56 * s5, s56 * c5 - c56 * s5
            c_phi, s_phi = d0 / distance, d1 / distance
            _actuator_torques(k, qd, qdd, ux, uy, c_phi, s_phi, c5, s5, c6, s6, tau)
            finite = True
            for m in range(6):
                finite = finite and math.isfinite(q[m]) and math.isfinite(qd[m])
                finite = finite and math.isfinite(qdd[m])
            for m in range(5):
                finite = finite and math.isfinite(tau[m])
            bad = 0.0
            bad += 0.0 if elbow_ok[n] else 1.0
            bad += 0.0 if stepped[n] else 1.0
            bad += 0.0 if speed_ok else 1.0
            bad += (HIT_FLOOR + depth[n] / bound_scale) if hits[n] else 0.0
            if finite:
                excess = 0.0
                for m in range(3):
                    excess += max(k.bounds[m, 0] - q[3 + m], 0.0)
                    excess += max(q[3 + m] - k.bounds[m, 1], 0.0)
                torque_excess = 0.0
                for m in range(5):
                    limit = k.torque_limits[m]
                    torque_excess += max(abs(tau[m]) - limit, 0.0) / limit
                bad += excess / bound_scale + torque_excess
            else:
                bad += 10.0
            bad_total += bad
            effort = 0.0
            for m in range(5):
                effort += tau[m] * tau[m]
            w = abs(l5 * l6 * s6 * r)
            deficit = k.max_manipulability - w
            if n > 0:
                h = times[i] - times[i - substeps]
                effort_total += h * (effort + previous_effort) / 2.0
                deficit_total += h * (deficit + previous_deficit) / 2.0
            previous_effort, previous_deficit = effort, deficit
        c = k.eps * effort_total + k.lam * deficit_total
        ok = bad_total == 0.0 and math.isfinite(c)
        valid[p] = ok
        violation[p] = bad_total if math.isfinite(bad_total) else 1e9
        cost[p] = c if ok else math.inf
        total[p] = effort_total
    return cost, valid, violation, total, w_sum


# --- one via-point (problem._via_point) -------------------------------------------------
@_jit(inline=True)
def _via_point(
    k: Constants, edges: np.ndarray, j: int, px: float, py: float, previous_heading: float,
    heading: float, shoulder: float,
) -> tuple[float, float, bool]:  # fmt: skip
    """Platform position at via-point j and whether every check passes.

    Eq 45 for the elbow on the start branch, bounds of shoulder and elbow, the reach rho,
    the step along the mean heading to distance rho (advance_platform), the arm yaw's bound
    and its angle to the heading, then the footprint against the obstacles (edges is
    ``k.obstacles.edges``, taken out once by the caller). Returns (x, y, ok); (x, y) is
    meaningful only when ok.
    """
    ex, ey, ez = k.ee_pos[j, 0], k.ee_pos[j, 1], k.ee_pos[j, 2]
    sine = (ez - k.l4 - k.l5 * math.sin(shoulder)) / k.l6
    if not abs(sine) <= 1.0:  # eq 45 reachable
        return px, py, False
    cosine = k.branch * math.sqrt(1.0 - min(sine * sine, 1.0))
    if not abs(cosine) >= MIN_FOREARM_COSINE:
        return px, py, False
    forearm = math.asin(min(max(sine, -1.0), 1.0))
    if k.branch < 0:
        forearm = math.pi - forearm
    elbow = forearm - shoulder
    if not (k.bounds[1, 0] <= shoulder <= k.bounds[1, 1]):
        return px, py, False
    if not (k.bounds[2, 0] <= elbow <= k.bounds[2, 1]):
        return px, py, False
    rho = k.l5 * math.cos(shoulder) + k.l6 * cosine
    if not rho >= MIN_REACH:
        return px, py, False
    # advance_platform: |P + d u - E| = rho, root of smallest magnitude (stable form)
    mid = 0.5 * (previous_heading + heading)
    ux, uy = math.cos(mid), math.sin(mid)
    ox, oy = px - ex, py - ey
    b = ux * ox + uy * oy
    c = ox * ox + oy * oy - rho * rho
    disc = b * b - c
    if not disc >= 0.0:
        return px, py, False
    root = math.sqrt(disc)
    big = -(b + (root if b >= 0.0 else -root))
    step = c / big if big != 0.0 else 0.0
    nx, ny = px + step * ux, py + step * uy
    yaw = _wrap(math.atan2(ey - ny, ex - nx) - heading)
    if not (k.bounds[0, 0] <= yaw <= k.bounds[0, 1]):
        return nx, ny, False
    if not abs(math.cos(yaw)) >= MIN_ALONG_HEADING_COSINE:
        return nx, ny, False
    half_length, half_width = k.half_length + k.margin, k.half_width + k.margin
    hit = _footprint_hits(nx, ny, heading, half_length, half_width, edges, k.obstacles.scale)
    return nx, ny, not hit


@_jit
def _quintic(
    start: float, goal: float, tf: float, acc0: float, accf: float, v0: float, out: np.ndarray
) -> None:
    """trajectories.quintic_coefficients (eqs 34-39) with zero goal velocity, into out (6,)."""
    vf = 0.0
    out[0] = start + 0.0 * (goal + v0 + vf + acc0 + accf)  # eq 34
    out[1] = v0 + 0.0 * out[0]  # eq 35
    out[2] = acc0 / 2.0 + 0.0 * out[0]  # eq 36
    t2, t3, t4, t5 = tf * tf, math.pow(tf, 3.0), math.pow(tf, 4.0), math.pow(tf, 5.0)
    out[3] = (20 * goal - 20 * start - (8 * vf + 12 * v0) * tf - (3 * acc0 - accf) * t2) / (
        2 * t3
    )  # eq 37
    out[4] = (30 * start - 30 * goal + (14 * vf + 16 * v0) * tf + (3 * acc0 - 2 * accf) * t2) / (
        2 * t4
    )  # eq 38
    out[5] = (12 * goal - 12 * start - (6 * vf + 6 * v0) * tf - (acc0 - accf) * t2) / (
        2 * t5
    )  # eq 39


@_jit
def _encoded_quintics(k: Constants, x: np.ndarray, heading: np.ndarray, shoulder: np.ndarray):
    """Heading and shoulder quintic coefficients (6,) each of one parameter vector x (4,)."""
    _quintic(k.heading_start, k.heading_goal, k.duration, x[0], x[1], k.heading_rate, heading)
    _quintic(k.shoulder_start, k.shoulder_goal, k.duration, x[2], x[3], k.shoulder_rate, shoulder)


@_jit
def _quintic_at(c: np.ndarray, t: float) -> tuple[float, float, float]:
    """Eq 29 and its two derivatives at t for coefficients c (6,), as evaluate_quintic."""
    a0, a1, a2, a3, a4, a5 = c[0], c[1], c[2], c[3], c[4], c[5]
    pos = a0 + t * (a1 + t * (a2 + t * (a3 + t * (a4 + t * a5))))
    vel = a1 + t * (2 * a2 + t * (3 * a3 + t * (4 * a4 + t * 5 * a5)))
    acc = 2 * a2 + t * (6 * a3 + t * (12 * a4 + t * 20 * a5))
    return pos, vel, acc


@_jit
def _rollout_one(
    k: Constants, heading_coeffs: np.ndarray, shoulder_coeffs: np.ndarray, key: np.uint64,
    heading: np.ndarray, shoulder: np.ndarray, platform: np.ndarray,
) -> tuple[bool, int]:  # fmt: skip
    """problem._via_rollout for one individual: fills heading, shoulder (N,), platform (N, 2).

    Via-points in order from the start; an invalid one of a still-valid individual is
    regenerated by eq 41 (attempts in order, the first valid wins). Returns (valid,
    number of regenerated via-points).
    """
    n = k.via_times.shape[0]
    for j in range(n):
        heading[j] = _quintic_at(heading_coeffs, k.via_times[j])[0]
        shoulder[j] = _quintic_at(shoulder_coeffs, k.via_times[j])[0]
    platform[0, 0], platform[0, 1] = k.start_xy[0], k.start_xy[1]
    valid = True
    repaired = 0
    edges = k.obstacles.edges
    for j in range(1, n):
        px, py = platform[j - 1, 0], platform[j - 1, 1]
        x, y, ok = _via_point(k, edges, j, px, py, heading[j - 1], heading[j], shoulder[j])
        if not ok and valid:
            for attempt in range(k.attempts):
                r_heading, r_shoulder = draw_multiples(key, j, attempt, k.max_multiple)
                new_heading = heading[j - 1] + r_heading * k.heading_step
                new_shoulder = shoulder[j - 1] + r_shoulder * k.shoulder_step
                x, y, ok = _via_point(
                    k, edges, j, px, py, heading[j - 1], new_heading, new_shoulder
                )
                if ok:
                    heading[j], shoulder[j] = new_heading, new_shoulder
                    repaired += 1
                    break
        valid = valid and ok
        if ok:
            platform[j, 0], platform[j, 1] = x, y
        else:
            platform[j, 0], platform[j, 1] = px, py
    return valid, repaired


@_jit
def via_rollout(
    k: Constants, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """problem._via_rollout for a population x (P, 4) (C-contiguous).

    Returns heading (P, N), shoulder (P, N) rad, platform (P, N, 2) m, valid (P,),
    repaired (P,).
    """
    pop, n = x.shape[0], k.via_times.shape[0]
    heading = np.empty((pop, n))
    shoulder = np.empty((pop, n))
    platform = np.empty((pop, n, 2))
    valid = np.empty(pop, dtype=np.bool_)
    repaired = np.empty(pop, dtype=np.int64)
    heading_coeffs, shoulder_coeffs = np.empty(6), np.empty(6)
    for i in range(pop):
        _encoded_quintics(k, x[i], heading_coeffs, shoulder_coeffs)
        valid[i], repaired[i] = _rollout_one(
            k, heading_coeffs, shoulder_coeffs, individual_key(x[i], k.repair_seed), heading[i],
            shoulder[i], platform[i],
        )  # fmt: skip
    return heading, shoulder, platform, valid, repaired


# --- Newton-Euler (dynamics._newton_euler, one state) -----------------------------------
@_jit(inline=True)
def _newton_euler(
    k: Constants, rate: np.ndarray, acc: np.ndarray, c_phi: float, s_phi: float, c5: float,
    s5: float, c6: float, s6: float,
) -> tuple[float, float, float, float, float, float]:  # fmt: skip
    """``[Fx, Fy, tau_p, tau4, tau5, tau6]`` for rates and accelerations (6,) (eqs 3-14)."""
    phi_d = rate[2] + rate[3]
    phi_dd = acc[2] + acc[3]
    x_dd, y_dd = acc[0], acc[1]
    # outward pass: base (gravity folded in), shoulder, link 5, elbow, link 6
    bx, by, bz = c_phi * x_dd + s_phi * y_dd, c_phi * y_dd - s_phi * x_dd, k.gravity
    w5x, w5y, w5z = s5 * phi_d, -rate[4], c5 * phi_d
    a5x, a5y, a5z = s5 * phi_dd + w5z * rate[4], -acc[4], c5 * phi_dd - w5x * rate[4]
    sx, sy, sz = c5 * bx + s5 * bz, by, c5 * bz - s5 * bx
    p5x, p5y, p5z = -(w5y * w5y + w5z * w5z), a5z + w5x * w5y, w5x * w5z - a5y
    h5, l5 = k.upper_arm_com, k.l5
    c5x, c5y, c5z = sx + h5 * p5x, sy + h5 * p5y, sz + h5 * p5z
    e5x, e5y, e5z = sx + l5 * p5x, sy + l5 * p5y, sz + l5 * p5z
    w6x, w6y, w6z = c6 * w5x + s6 * w5z, w5y, c6 * w5z - s6 * w5x
    a6x, a6y, a6z = c6 * a5x + s6 * a5z, a5y, c6 * a5z - s6 * a5x
    w6y = w6y - rate[5]
    a6x, a6y, a6z = a6x + w6z * rate[5], a6y - acc[5], a6z - w6x * rate[5]
    ex, ey, ez = c6 * e5x + s6 * e5z, e5y, c6 * e5z - s6 * e5x
    p6x, p6y, p6z = -(w6y * w6y + w6z * w6z), a6z + w6x * w6y, w6x * w6z - a6y
    h6 = k.forearm_com
    g6x, g6y, g6z = ex + h6 * p6x, ey + h6 * p6y, ez + h6 * p6z
    # inward pass: link 6 about the elbow, link 5 about the shoulder, column and platform
    m6, j6 = k.forearm_mass, k.forearm_inertia
    f6x, f6y, f6z = m6 * g6x, m6 * g6y, m6 * g6z
    m6y, m6z = j6 * (a6y - w6x * w6z), j6 * (a6z + w6x * w6y)
    n6x, n6y, n6z = 0.0, m6y - h6 * f6z, m6z + h6 * f6y
    tau6 = -n6y
    f65x, f65y, f65z = c6 * f6x - s6 * f6z, f6y, s6 * f6x + c6 * f6z
    n65x, n65y, n65z = c6 * n6x - s6 * n6z, n6y, s6 * n6x + c6 * n6z
    m5, j5 = k.upper_arm_mass, k.upper_arm_inertia
    F5x, F5y, F5z = m5 * c5x, m5 * c5y, m5 * c5z
    M5y, M5z = j5 * (a5y - w5x * w5z), j5 * (a5z + w5x * w5y)
    f5x, f5y, f5z = f65x + F5x, f65y + F5y, f65z + F5z
    n5x = n65x
    n5y = M5y + n65y - h5 * F5z - l5 * f65z
    n5z = M5z + n65z + h5 * F5y + l5 * f65y
    tau5 = -n5y
    tau4 = s5 * n5x + c5 * n5z
    tau_p = tau4 + k.platform_inertia * acc[2]  # eq 6
    fx4 = c5 * f5x - s5 * f5z + k.base_mass * bx
    fy4 = f5y + k.base_mass * by
    return c_phi * fx4 - s_phi * fy4, s_phi * fx4 + c_phi * fy4, tau_p, tau4, tau5, tau6


@_jit(inline=True)
def _actuator_torques(
    k: Constants, qd: np.ndarray, qdd: np.ndarray, c3: float, s3: float, c_phi: float,
    s_phi: float, c5: float, s5: float, c6: float, s6: float, out: np.ndarray,
) -> None:  # fmt: skip
    """dynamics.actuator_torques for one state, ``[tau_r, tau_l, tau4, tau5, tau6]`` into out
    (5,), from qd, qdd (6,) and the cosines and sines of theta3, phi = theta3 + theta4,
    theta5 and theta6 (the caller has most of them already)."""
    fx, fy, tau_p, tau4, tau5, tau6 = _newton_euler(k, qd, qdd, c_phi, s_phi, c5, s5, c6, s6)
    half_sum = (0.5 * k.wheel_radius) * (fx * c3 + fy * s3)  # eqs 7-9
    half_diff = (k.wheel_radius / k.track) * tau_p
    out[0], out[1] = half_sum + half_diff, half_sum - half_diff
    out[2], out[3], out[4] = tau4, tau5, tau6


@_jit
def generalized_forces(k: Constants, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """dynamics.generalized_forces on (B, 6) states: (B, 6) ``[Fx, Fy, tau_p, tau4-6]``."""
    out = np.empty((q.shape[0], 6))
    for b in range(q.shape[0]):
        phi = q[b, 3] + q[b, 2]
        forces = _newton_euler(
            k, qd[b], qdd[b], math.cos(phi), math.sin(phi), math.cos(q[b, 4]),
            math.sin(q[b, 4]), math.cos(q[b, 5]), math.sin(q[b, 5]),
        )  # fmt: skip
        for m in range(6):
            out[b, m] = forces[m]
    return out


@_jit
def actuator_torques(k: Constants, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """dynamics.actuator_torques on (B, 6) states [m, m, rad, ...]: (B, 5) N m."""
    out = np.empty((q.shape[0], 5))
    for b in range(q.shape[0]):
        phi = q[b, 3] + q[b, 2]
        _actuator_torques(
            k, qd[b], qdd[b], math.cos(q[b, 2]), math.sin(q[b, 2]), math.cos(phi),
            math.sin(phi), math.cos(q[b, 4]), math.sin(q[b, 4]), math.cos(q[b, 5]),
            math.sin(q[b, 5]), out[b],
        )  # fmt: skip
    return out


# --- the whole evaluation (problem.evaluate) --------------------------------------------
@_jit
def _cost_one(
    k: Constants, heading_coeffs: np.ndarray, shoulder_coeffs: np.ndarray,
    heading_via: np.ndarray, shoulder_via: np.ndarray, platform: np.ndarray,
) -> tuple[float, bool, bool, float, float]:  # fmt: skip
    """Rates, torques and the cost of eq 21 at the via-points of one individual.

    As problem._motion at the via-times (encoded joints: quintic plus the eq-41 bump of
    each regenerated via-point; elbow from eq 45; platform speed along its heading; yaw
    closing the triangle; actuator torques), then eq 21 by the trapezoid rule. Returns
    (cost, samples_valid, torque_ok, total_torque, manipulability_sum).
    """
    n = k.via_times.shape[0]
    h = k.via_times[1] - k.via_times[0]
    bump_acc = -8.0 / (h * h)  # second derivative of correction_basis at its own knot
    l4, l5, l6, branch = k.l4, k.l5, k.l6, k.branch
    q, qd, qdd, tau = np.empty(6), np.empty(6), np.empty(6), np.empty(5)
    valid = True
    torque_ok = True
    total_torque = 0.0
    deficit = 0.0
    w_sum = 0.0
    previous_effort = 0.0
    previous_deficit = 0.0
    for j in range(n):
        t = k.via_times[j]
        th, th_d, th_dd = _quintic_at(heading_coeffs, t)
        residual = heading_via[j] - th
        th, th_dd = th + residual, th_dd + residual * bump_acc
        th5, th5_d, th5_dd = _quintic_at(shoulder_coeffs, t)
        residual = shoulder_via[j] - th5
        th5, th5_dd = th5 + residual, th5_dd + residual * bump_acc
        # elbow_from_height (eq 45)
        z, z_d, z_dd = k.ee_pos[j, 2], k.ee_vel[j, 2], k.ee_acc[j, 2]
        c5, s5 = math.cos(th5), math.sin(th5)
        sine = (z - l4 - l5 * s5) / l6
        sine_d = (z_d - l5 * c5 * th5_d) / l6
        sine_dd = (z_dd - l5 * (c5 * th5_dd - s5 * (th5_d * th5_d))) / l6
        clipped = min(max(sine, -1.0), 1.0)
        cosine = branch * math.sqrt(1.0 - clipped * clipped)
        elbow_ok = abs(sine) <= 1.0 and abs(cosine) >= MIN_FOREARM_COSINE
        safe_cosine = cosine if elbow_ok else 1.0
        forearm = math.asin(clipped) if branch > 0 else math.pi - math.asin(clipped)
        forearm_d = sine_d / safe_cosine
        forearm_dd = (sine_dd + clipped * (forearm_d * forearm_d)) / safe_cosine
        el, el_d, el_dd = forearm - th5, forearm_d - th5_d, forearm_dd - th5_dd
        # reach_profile
        th56, th56_d, th56_dd = th5 + el, th5_d + el_d, th5_dd + el_dd
        c56, s56 = math.cos(th56), math.sin(th56)
        rho = l5 * c5 + l6 * c56
        rho_d = -l5 * s5 * th5_d - l6 * s56 * th56_d
        rho_dd = -l5 * (c5 * (th5_d * th5_d) + s5 * th5_dd) - l6 * (
            c56 * (th56_d * th56_d) + s56 * th56_dd
        )
        # platform_speed: forward speed keeping |P - E| = rho along the heading (eq 46)
        px, py = platform[j, 0], platform[j, 1]
        ex, ey = k.ee_pos[j, 0], k.ee_pos[j, 1]
        evx, evy = k.ee_vel[j, 0], k.ee_vel[j, 1]
        eax, eay = k.ee_acc[j, 0], k.ee_acc[j, 1]
        dx, dy = px - ex, py - ey
        ux, uy = math.cos(th), math.sin(th)
        along = dx * ux + dy * uy
        across = -dx * uy + dy * ux
        speed_ok = abs(along) >= MIN_ALONG_HEADING_COSINE * max(rho, MIN_REACH)
        safe_along = along if speed_ok else 1.0
        v = (rho * rho_d + dx * evx + dy * evy) / safe_along
        ddx, ddy = v * ux - evx, v * uy - evy
        v_d = (
            rho_d * rho_d
            + rho * rho_dd
            - (ddx * ddx + ddy * ddy)
            - v * th_d * across
            + dx * eax
            + dy * eay
        ) / safe_along
        pvx, pvy = v * ux, v * uy
        turn = v * th_d
        pax, pay = v_d * ux + turn * -uy, v_d * uy + turn * ux
        # yaw_profile: direction from P to E minus the heading
        d0, d1 = ex - px, ey - py
        dv0, dv1 = evx - pvx, evy - pvy
        da0, da1 = eax - pax, eay - pay
        norm2 = d0 * d0 + d1 * d1
        cross = d0 * dv1 - d1 * dv0
        cross_d = d0 * da1 - d1 * da0
        norm2_d = 2 * (d0 * dv0 + d1 * dv1)
        yaw = _wrap(math.atan2(d1, d0) - th)
        yaw_d = cross / norm2 - th_d
        yaw_dd = (cross_d * norm2 - cross * norm2_d) / (norm2 * norm2) - th_dd
        q[0], q[1], q[2], q[3], q[4], q[5] = px, py, th, yaw, th5, el
        qd[0], qd[1], qd[2], qd[3], qd[4], qd[5] = pvx, pvy, th_d, yaw_d, th5_d, el_d
        qdd[0], qdd[1], qdd[2], qdd[3], qdd[4], qdd[5] = pax, pay, th_dd, yaw_dd, th5_dd, el_dd
        in_bounds = True
        for m in range(3):
            in_bounds = in_bounds and k.bounds[m, 0] <= q[3 + m] <= k.bounds[m, 1]
        finite = True
        for m in range(6):
            finite = finite and math.isfinite(qdd[m])
        valid = valid and elbow_ok and speed_ok and in_bounds and finite
        phi = yaw + th
        c6, s6 = math.cos(el), math.sin(el)
        _actuator_torques(k, qd, qdd, ux, uy, math.cos(phi), math.sin(phi), c5, s5, c6, s6, tau)
        effort = 0.0
        for m in range(5):
            effort += tau[m] * tau[m]
            torque_ok = torque_ok and abs(tau[m]) <= k.torque_limits[m]
        w = abs(l5 * l6 * s6 * rho)  # manipulability_of: rho is arm_reach(th5, el)
        w_sum += w
        short = k.max_manipulability - w
        if j > 0:  # trapezoid rule over the via-points
            dt = t - k.via_times[j - 1]
            total_torque += dt * (effort + previous_effort) / 2.0
            deficit += dt * (short + previous_deficit) / 2.0
        previous_effort, previous_deficit = effort, short
    cost = k.eps * total_torque + k.lam * deficit
    return cost, valid, torque_ok, total_torque, w_sum


@_jit
def evaluate_population(
    k: Constants, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """problem.evaluate for a population x (P, 4) (C-contiguous).

    Returns cost (P,) (inf where invalid), valid, torque_ok (P,) bool, total_torque (P,)
    N^2 m^2 s, manipulability_sum (P,), repaired (P,) int.
    """
    pop, n = x.shape[0], k.via_times.shape[0]
    cost = np.empty(pop)
    valid = np.empty(pop, dtype=np.bool_)
    torque_ok = np.empty(pop, dtype=np.bool_)
    total_torque = np.empty(pop)
    w_sum = np.empty(pop)
    repaired = np.empty(pop, dtype=np.int64)
    heading, shoulder, platform = np.empty(n), np.empty(n), np.empty((n, 2))
    heading_coeffs, shoulder_coeffs = np.empty(6), np.empty(6)
    for i in range(pop):
        _encoded_quintics(k, x[i], heading_coeffs, shoulder_coeffs)
        key = individual_key(x[i], k.repair_seed)
        ok, repaired[i] = _rollout_one(
            k, heading_coeffs, shoulder_coeffs, key, heading, shoulder, platform
        )
        c, samples_ok, torques_ok, total_torque[i], w_sum[i] = _cost_one(
            k, heading_coeffs, shoulder_coeffs, heading, shoulder, platform
        )
        ok = ok and samples_ok and math.isfinite(c)
        valid[i] = ok
        cost[i] = c if ok else np.inf
        torque_ok[i] = torques_ok and ok
    return cost, valid, torque_ok, total_torque, w_sum, repaired


def warm_up() -> None:
    """Compile (or load from the cache) every kernel on a tiny problem."""
    edges = obstacle_edges([np.array([[3.0, 3.0], [4.0, 3.0], [4.0, 4.0]])])
    times = np.linspace(0.0, 1.0, 3)
    ee = np.array([[1.0, 0.0, 1.5]] * 3)
    k = Constants(
        l4=1.0, l5=1.0, l6=1.0, platform_inertia=1.0, base_mass=50.0, upper_arm_com=0.5,
        upper_arm_mass=5.0, upper_arm_inertia=0.4, forearm_com=0.5, forearm_mass=4.0,
        forearm_inertia=0.3, gravity=9.81, wheel_radius=0.05, track=1.0,
        bounds=np.array([[-1.5, 1.5], [-1.5, 1.5], [-2.6, 2.6]]),
        torque_limits=np.full(5, 100.0), via_times=times, ee_pos=ee, ee_vel=np.zeros((3, 3)),
        ee_acc=np.zeros((3, 3)), start_xy=np.zeros(2), branch=1.0, heading_step=0.03,
        shoulder_step=0.03, max_multiple=3, attempts=2, half_length=0.7, half_width=0.5,
        margin=0.05, eps=1.0, lam=1.0, max_manipulability=1.0, obstacles=edges, duration=1.0,
        heading_start=0.0, heading_goal=0.0, heading_rate=0.0, shoulder_start=0.5,
        shoulder_goal=0.5, shoulder_rate=0.0, repair_seed=0,
    )  # fmt: skip
    x = np.zeros((1, 4))
    evaluate_population(k, x)
    via_rollout(k, x)
    footprints_collide(np.zeros((1, 2)), np.zeros(1), 0.7, 0.5, edges)
    general_population(
        k, times, ee, np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3), np.array([0.5, 0, 0]),
        np.zeros((3, 1, 3)), np.zeros((1, 5)), 0.86, 0.1, ee[:, 2], np.zeros((1, 3)), 1,
        np.zeros((3, 3)), np.zeros(3),
    )  # fmt: skip
    step_platforms(np.zeros(2), np.zeros((1, 3)), ee[:, :2], np.ones((1, 3)), edges, 0.7, 0.5,
                   0.05, 0.86, 1)  # fmt: skip
    actuator_torques(k, np.zeros((1, 6)), np.zeros((1, 6)), np.zeros((1, 6)))
    generalized_forces(k, np.zeros((1, 6)), np.zeros((1, 6)), np.zeros((1, 6)))


__all__ = [
    "AVAILABLE",
    "ENABLED",
    "Constants",
    "Obstacles",
    "actuator_torques",
    "draw_multiples",
    "evaluate_population",
    "footprints_collide",
    "general_population",
    "generalized_forces",
    "individual_key",
    "obstacle_edges",
    "step_platforms",
    "via_rollout",
    "warm_up",
]
