"""Time laws: the quintic of eqs 29-39, splines for paths and corrections, the join.

The paper's method times its path by cubic splines (section 5); the general method by C4
quintic splines and a septic rest-to-rest law, with a quintic join from where the end
effector is onto a path that starts elsewhere (README, "Model decisions"). Functions return
``(position, velocity, acceleration)`` triples (or lists of derivatives) and broadcast over
leading axes. Times in seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

Profile = tuple[np.ndarray, np.ndarray, np.ndarray]


def quintic_coefficients(
    start: np.ndarray,
    goal: np.ndarray,
    duration: float,
    start_acceleration: np.ndarray,
    goal_acceleration: np.ndarray,
    start_velocity: np.ndarray | float = 0.0,
    goal_velocity: np.ndarray | float = 0.0,
) -> np.ndarray:
    """Coefficients ``a0..a5`` of eq 29 from the six boundary conditions (eqs 30-39).

    All arguments (duration too) broadcast together; returns (..., 6), lowest power first.
    """
    th0, thf = np.asarray(start, float), np.asarray(goal, float)
    v0, vf = np.asarray(start_velocity, float), np.asarray(goal_velocity, float)
    acc0, accf = np.asarray(start_acceleration, float), np.asarray(goal_acceleration, float)
    tf = np.asarray(duration, float)
    a0 = th0 + 0.0 * (thf + v0 + vf + acc0 + accf)  # eq 34, broadcast to the common shape
    a1 = v0 + 0.0 * a0  # eq 35
    a2 = acc0 / 2.0 + 0.0 * a0  # eq 36
    a3 = (20 * thf - 20 * th0 - (8 * vf + 12 * v0) * tf - (3 * acc0 - accf) * tf**2) / (
        2 * tf**3
    )  # eq 37
    a4 = (30 * th0 - 30 * thf + (14 * vf + 16 * v0) * tf + (3 * acc0 - 2 * accf) * tf**2) / (
        2 * tf**4
    )  # eq 38
    a5 = (12 * thf - 12 * th0 - (6 * vf + 6 * v0) * tf - (acc0 - accf) * tf**2) / (
        2 * tf**5
    )  # eq 39
    return np.stack(np.broadcast_arrays(a0, a1, a2, a3, a4, a5), axis=-1)


def evaluate_quintic(coefficients: np.ndarray, t: np.ndarray) -> Profile:
    """Position, velocity and acceleration of eq 29 at times ``t``.

    coefficients: (..., 6); t: any shape broadcasting with ``coefficients[..., 0]``.
    """
    a = np.asarray(coefficients, float)
    t = np.asarray(t, float)
    a0, a1, a2, a3, a4, a5 = (a[..., k] for k in range(6))
    pos = a0 + t * (a1 + t * (a2 + t * (a3 + t * (a4 + t * a5))))
    vel = a1 + t * (2 * a2 + t * (3 * a3 + t * (4 * a4 + t * 5 * a5)))
    acc = 2 * a2 + t * (6 * a3 + t * (12 * a4 + t * 20 * a5))
    return pos, vel, acc


def interpolate_quintic(
    times: np.ndarray, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, t: np.ndarray
) -> Profile:
    """Quintic Hermite interpolation of sampled positions, velocities and accelerations.

    times: (S,) strictly increasing; pos, vel, acc: (S, D); t: (M,) query times, clamped to
    [times[0], times[-1]]. On each interval the quintic of eqs 29-39 matches position,
    velocity and acceleration at both ends. Returns three (M, D) arrays.
    """
    times = np.asarray(times, float)
    t = np.clip(np.asarray(t, float), times[0], times[-1])
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 2)
    h = (times[k + 1] - times[k])[:, None]
    coeffs = quintic_coefficients(pos[k], pos[k + 1], h, acc[k], acc[k + 1], vel[k], vel[k + 1])
    return evaluate_quintic(coeffs, (t - times[k])[:, None])


def clamped_spline_slopes(
    knots: np.ndarray, values: np.ndarray, start_slope: np.ndarray, end_slope: np.ndarray
) -> np.ndarray:
    """Knot slopes (N, D) of the C2 cubic spline through ``values`` (N, D) with given end slopes."""
    slopes = spline_slope_operator(knots, "clamped") @ values
    if np.any(start_slope) or np.any(end_slope):
        n = np.asarray(knots).size
        unit = np.zeros((n, 2))
        unit[0, 0] = unit[-1, 1] = 1.0
        # the slope operator's inverse applied to unit end-slope right-hand sides
        lhs = _clamped_lhs(np.asarray(knots, float))
        response = np.linalg.solve(lhs, unit)
        slopes = slopes + response @ np.stack((start_slope, end_slope))
    return slopes


def _clamped_lhs(knots: np.ndarray) -> np.ndarray:
    n, h = knots.size, np.diff(knots)
    lhs = np.zeros((n, n))
    lhs[0, 0] = lhs[-1, -1] = 1.0
    for j in range(1, n - 1):
        lhs[j, j - 1], lhs[j, j], lhs[j, j + 1] = 2 / h[j - 1], 4 / h[j - 1] + 4 / h[j], 2 / h[j]
    return lhs


def spline_slope_operator(knots: np.ndarray, ends: str = "clamped") -> np.ndarray:
    """Matrix ``S`` (N, N) with knot slopes ``m = S @ values`` of a C2 cubic spline.

    ends: ``"clamped"`` (zero slope at both ends) or ``"natural"`` (zero second derivative).
    knots: (N,) strictly increasing, N >= 2.
    """
    knots = np.asarray(knots, float)
    n = knots.size
    h = np.diff(knots)
    lhs, rhs = np.zeros((n, n)), np.zeros((n, n))
    if ends == "clamped":
        lhs[0, 0] = lhs[-1, -1] = 1.0
    elif ends == "natural":
        # second derivative zero at the left and right ends of the Hermite pieces
        lhs[0, 0], lhs[0, 1] = 4 / h[0], 2 / h[0]
        rhs[0, 0], rhs[0, 1] = -6 / h[0] ** 2, 6 / h[0] ** 2
        lhs[-1, -2], lhs[-1, -1] = 2 / h[-1], 4 / h[-1]
        rhs[-1, -2], rhs[-1, -1] = -6 / h[-1] ** 2, 6 / h[-1] ** 2
    else:
        raise ValueError(f"ends must be 'clamped' or 'natural', got {ends!r}")
    for j in range(1, n - 1):
        hl, hr = h[j - 1], h[j]
        # continuity of the second derivative at knot j
        lhs[j, j - 1], lhs[j, j], lhs[j, j + 1] = 2 / hl, 4 / hl + 4 / hr, 2 / hr
        rhs[j, j - 1] = -6 / hl**2
        rhs[j, j] = 6 / hl**2 - 6 / hr**2
        rhs[j, j + 1] = 6 / hr**2
    return np.linalg.solve(lhs, rhs)


def evaluate_hermite(
    knots: np.ndarray, values: np.ndarray, slopes: np.ndarray, t: np.ndarray
) -> Profile:
    """Piecewise cubic Hermite curve through ``values`` with ``slopes`` at ``knots``.

    knots: (N,); values, slopes: (..., N); t: (S,) inside [knots[0], knots[-1]].
    Returns three arrays of shape (..., S).
    """
    knots = np.asarray(knots, float)
    t = np.clip(np.asarray(t, float), knots[0], knots[-1])
    k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, knots.size - 2)
    h = knots[k + 1] - knots[k]
    s = (t - knots[k]) / h
    y0, y1 = values[..., k], values[..., k + 1]
    m0, m1 = slopes[..., k] * h, slopes[..., k + 1] * h
    s2, s3 = s * s, s * s * s
    pos = (
        (2 * s3 - 3 * s2 + 1) * y0
        + (s3 - 2 * s2 + s) * m0
        + (-2 * s3 + 3 * s2) * y1
        + (s3 - s2) * m1
    )
    vel = (
        (6 * s2 - 6 * s) * y0
        + (3 * s2 - 4 * s + 1) * m0
        + (-6 * s2 + 6 * s) * y1
        + (3 * s2 - 2 * s) * m1
    ) / h
    acc = ((12 * s - 6) * y0 + (6 * s - 4) * m0 + (-12 * s + 6) * y1 + (6 * s - 2) * m1) / h**2
    return pos, vel, acc


def correction_basis(knots: np.ndarray, t: np.ndarray) -> Profile:
    """Local bumps that add a correction ``r_j`` at knot ``j`` without touching other knots.

    Bump ``j`` is ``phi((t - t_j) / h)`` with ``phi(s) = (1 - s^2)^4`` on |s| < 1, h the
    (uniform) knot spacing: 1 at its knot, 0 with zero velocity, acceleration and jerk at the
    neighbouring knots (C3), zero velocity at its own knot. knots: (N,) uniform; t: (S,).
    Returns position, velocity, acceleration bases, each (N, S): ``correction = r @ basis``.
    """
    knots = np.asarray(knots, float)
    h = knots[1] - knots[0]
    s = (np.asarray(t, float)[None, :] - knots[:, None]) / h
    inside = np.abs(s) < 1.0
    g = np.where(inside, 1.0 - s * s, 0.0)  # 1 - s^2, zero outside the support
    pos = g**4
    vel = -8.0 * s * g**3 / h
    acc = (-8.0 * g**3 + 48.0 * s * s * g**2) / h**2
    return pos, vel, acc


def sample_times(duration: float, output_dt: float) -> np.ndarray:
    """Sample times 0, dt, 2 dt, ... and exactly ``duration`` at the end (s)."""
    count = int(np.floor(duration / output_dt + 1e-9))
    times = np.arange(count + 1) * output_dt
    if duration - times[-1] > 1e-9 * max(1.0, duration):
        times = np.append(times, duration)
    times[-1] = duration
    return times


def rest_to_rest(duration: float, t: np.ndarray) -> Profile:
    """Cubic time law ``sigma(t) = 3 tau^2 - 2 tau^3``, ``tau = t / duration`` (0 to 1 at rest).

    Outside [0, duration] it holds its end value at rest (zero rate and acceleration).
    """
    raw = np.asarray(t, float) / duration
    tau = np.clip(raw, 0.0, 1.0)
    inside = (raw >= 0.0) & (raw <= 1.0)
    return (
        3 * tau**2 - 2 * tau**3,
        (6 * tau - 6 * tau**2) / duration,
        np.where(inside, (6 - 12 * tau) / duration**2, 0.0),
    )


# -- the general method's path: C4 quintic splines, a septic time law and a smooth join ---


def polynomial_derivatives(coefficients: np.ndarray, t: np.ndarray, count: int) -> list[np.ndarray]:
    """Value and the first ``count`` derivatives of polynomials at local times ``t``.

    coefficients: (..., K) lowest power first; t: broadcasting with ``coefficients[..., 0]``.
    Returns ``count + 1`` arrays (order 0 first).
    """
    c = np.asarray(coefficients, float)
    t = np.asarray(t, float)
    out = []
    for order in range(count + 1):
        value = np.zeros(np.broadcast_shapes(c.shape[:-1], t.shape))
        for k in range(c.shape[-1] - 1, order - 1, -1):  # Horner on the differentiated series
            factor = math.perm(k, order)
            value = value * t + factor * c[..., k]
        out.append(value)
    return out


def septic_rest_to_rest(duration: float, t: np.ndarray, count: int = 4) -> list[np.ndarray]:
    """Septic smoothstep ``sigma = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7``, ``s = t / duration``.

    It goes from 0 to 1 with zero rate, acceleration and jerk at both ends, so a path timed
    by it starts and ends at rest with zero acceleration (MODEL.md, the general method).
    Returns sigma and its first ``count`` time derivatives (1/s^k); held outside [0, T].
    """
    t = np.asarray(t, float)
    s = np.clip(t / duration, 0.0, 1.0)
    inside = (t >= 0.0) & (t <= duration)
    coefficients = np.array([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0])
    values = polynomial_derivatives(coefficients, s, count)
    return [values[0]] + [
        np.where(inside, v / duration**k, 0.0) for k, v in enumerate(values[1:], start=1)
    ]


def quintic_spline_rates(
    knots: np.ndarray,
    values: np.ndarray,
    start: tuple[np.ndarray, np.ndarray],
    end: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Knot velocities and accelerations (N, D) of the C4 quintic spline through ``values``.

    knots: (N,) strictly increasing, N >= 2; values: (N, D); start, end: (velocity,
    acceleration) at the first and last knot, each (D,). Each interval is the quintic of eqs
    29-39 fixed by position, velocity and acceleration at its ends; continuity of jerk and
    snap at the N - 2 inner knots closes the 2N x 2N system (solved densely).
    """
    knots = np.asarray(knots, float)
    values = np.asarray(values, float)
    n, dims = values.shape
    size = 2 * n  # unknowns [v_0, a_0, v_1, a_1, ...]
    lhs = np.zeros((size, size))
    rhs = np.zeros((size, dims))
    lhs[0, 0] = lhs[1, 1] = lhs[-2, -2] = lhs[-1, -1] = 1.0
    rhs[0], rhs[1] = start
    rhs[-2], rhs[-1] = end
    h = np.diff(knots)
    delta = np.diff(values, axis=0)
    for j in range(1, n - 1):
        hl, hr = h[j - 1], h[j]
        jerk, snap = 2 * j, 2 * j + 1
        # jerk at the end of interval j-1 minus jerk at the start of interval j
        # end: (60 D - (24 v0 + 36 v1) h - (3 a0 - 9 a1) h^2) / h^3 (left interval)
        # start: (60 D - (36 v0 + 24 v1) h - (9 a0 - 3 a1) h^2) / h^3 (right interval)
        lhs[jerk, 2 * j - 2] = -24 / hl**2
        lhs[jerk, 2 * j - 1] = -3 / hl
        lhs[jerk, 2 * j] = -36 / hl**2 + 36 / hr**2
        lhs[jerk, 2 * j + 1] = 9 / hl + 9 / hr
        lhs[jerk, 2 * j + 2] = 24 / hr**2
        lhs[jerk, 2 * j + 3] = -3 / hr
        rhs[jerk] = -60 * delta[j - 1] / hl**3 + 60 * delta[j] / hr**3
        # snap: end (360 D - (168 v0 + 192 v1) h - (24 a0 - 36 a1) h^2) / h^4,
        # start (-360 D + (192 v0 + 168 v1) h + (36 a0 - 24 a1) h^2) / h^4
        lhs[snap, 2 * j - 2] = -168 / hl**3
        lhs[snap, 2 * j - 1] = -24 / hl**2
        lhs[snap, 2 * j] = -192 / hl**3 - 192 / hr**3
        lhs[snap, 2 * j + 1] = 36 / hl**2 - 36 / hr**2
        lhs[snap, 2 * j + 2] = -168 / hr**3
        lhs[snap, 2 * j + 3] = 24 / hr**2
        rhs[snap] = -360 * delta[j - 1] / hl**4 - 360 * delta[j] / hr**4
    solution = np.linalg.solve(lhs, rhs)
    return solution[0::2], solution[1::2]


@dataclass(frozen=True)
class QuinticSpline:
    """A C4 piecewise quintic through ``values`` (N, D) at ``knots`` (N,).

    start, end: (velocity, acceleration) at the ends (units of values per unit of knot and
    its square). Outside the knots it holds its end value at rest.
    """

    knots: np.ndarray
    values: np.ndarray
    start: tuple[np.ndarray, np.ndarray]
    end: tuple[np.ndarray, np.ndarray]

    def coefficients(self) -> np.ndarray:
        """Local coefficients (N - 1, D, 6) of every interval, lowest power first."""
        cached = self.__dict__.get("_coefficients")
        if cached is None:
            vel, acc = quintic_spline_rates(self.knots, self.values, self.start, self.end)
            h = np.diff(self.knots)[:, None]
            cached = quintic_coefficients(
                self.values[:-1], self.values[1:], h, acc[:-1], acc[1:], vel[:-1], vel[1:]
            )
            object.__setattr__(self, "_coefficients", cached)
        return cached

    def derivatives(self, t: np.ndarray, count: int = 4, side: str = "right") -> list[np.ndarray]:
        """Value and ``count`` derivatives at ``t`` (S,): ``count + 1`` arrays (S, D).

        side: at a knot, the interval to its ``"right"`` or its ``"left"`` (for one-sided
        limits in tests). Beyond the ends the value is held and the derivatives are zero.
        """
        knots = np.asarray(self.knots, float)
        t = np.asarray(t, float)
        clamped = np.clip(t, knots[0], knots[-1])
        k = np.searchsorted(knots, clamped, side="right" if side == "right" else "left") - 1
        k = np.clip(k, 0, knots.size - 2)
        local = (clamped - knots[k])[:, None]
        out = polynomial_derivatives(self.coefficients()[k], local, count)
        outside = ((t < knots[0]) | (t > knots[-1]))[:, None]
        return [out[0]] + [np.where(outside, 0.0, d) for d in out[1:]]


# The join matches the path proper's position, velocity and acceleration where it meets it
# (higher orders would make long joins swing: the end jerk's term grows as duration^3).
JOIN_MATCHED_ORDER = 2


def join_coefficients(
    start: tuple[np.ndarray, np.ndarray, np.ndarray],
    end: list[np.ndarray],
    duration: float,
) -> np.ndarray:
    """The join: the polynomial (3 + len(end), D) from a state to a path's start, lowest first.

    start: position, velocity, acceleration (D,) at local time 0 (the end effector now);
    end: position and its first ``len(end) - 1`` derivatives (D,) at ``duration`` (the
    path's start). With position, velocity and acceleration at both ends it is the quintic
    of eqs 29-39 in each coordinate: the joined path is continuous in acceleration at both
    ends of the join.
    """
    size = 3 + len(end)
    lhs = np.zeros((size, size))
    rhs = np.zeros((size, np.asarray(start[0]).size))
    for order in range(3):  # derivatives 0..2 at t = 0
        lhs[order, order] = math.factorial(order)
        rhs[order] = start[order]
    for order in range(len(end)):  # derivatives 0..len(end)-1 at t = duration
        for k in range(order, size):
            lhs[3 + order, k] = math.perm(k, order) * duration ** (k - order)
        rhs[3 + order] = end[order]
    return np.linalg.solve(lhs, rhs)


@dataclass(frozen=True)
class SmoothPath:
    """The general method's end-effector path (m, ``map``): C4 in time, see EndEffectorPath."""

    waypoints: np.ndarray
    duration: float
    times: np.ndarray | None
    start_velocity: np.ndarray
    start_acceleration: np.ndarray

    def derivatives(self, t: np.ndarray, count: int = 4) -> list[np.ndarray]:
        """Position and its first ``count`` (<= 4) time derivatives at ``t`` (S,), (S, 3) each."""
        t = np.asarray(t, float)
        spline, length = self._curve()
        if spline is None:  # a single point held
            held = np.broadcast_to(np.asarray(self.waypoints, float)[0], t.shape + (3,)).copy()
            return [held] + [np.zeros(t.shape + (3,)) for _ in range(count)]
        if length is None:  # a spline in time
            return spline.derivatives(t, count)
        sigma = septic_rest_to_rest(self.duration, t, count)
        s = [sigma[0] * length] + [d * length for d in sigma[1:]]
        g = spline.derivatives(s[0], count)
        return _compose(g, [d[:, None] for d in s], count)

    def _curve(self) -> tuple[QuinticSpline | None, float | None]:
        """The spline (built once) and, for an untimed path at rest, its chord length (m)."""
        cached = self.__dict__.get("_cached_curve")
        if cached is not None:
            return cached
        points = np.asarray(self.waypoints, float)
        zero = np.zeros(3)
        moving = bool(np.any(self.start_velocity) or np.any(self.start_acceleration))
        knots = None if self.times is None else np.asarray(self.times, float)
        if knots is None and moving:
            chord = np.linalg.norm(np.diff(points, axis=0), axis=1)
            knots = self.duration * np.concatenate(([0.0], np.cumsum(chord))) / chord.sum()
        if knots is not None:
            start = (np.asarray(self.start_velocity), np.asarray(self.start_acceleration))
            cached = (QuinticSpline(knots, points, start, (zero, zero)), None)
        else:
            steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
            chord = np.concatenate(([0.0], np.cumsum(steps)))
            if chord[-1] == 0.0:
                cached = (None, None)
            else:
                tangents = np.diff(points[[0, 1, -2, -1]], axis=0)[[0, 2]]
                tangents = tangents / np.linalg.norm(tangents, axis=1, keepdims=True)
                spline = QuinticSpline(chord, points, (tangents[0], zero), (tangents[1], zero))
                cached = (spline, float(chord[-1]))
        object.__setattr__(self, "_cached_curve", cached)
        return cached


def _compose(g: list[np.ndarray], s: list[np.ndarray], count: int) -> list[np.ndarray]:
    """Time derivatives of ``g(s(t))`` up to order ``count`` <= 4 (Faa di Bruno)."""
    out = [g[0]]
    if count >= 1:
        out.append(g[1] * s[1])
    if count >= 2:
        out.append(g[2] * s[1] ** 2 + g[1] * s[2])
    if count >= 3:
        out.append(g[3] * s[1] ** 3 + 3 * g[2] * s[1] * s[2] + g[1] * s[3])
    if count >= 4:
        out.append(
            g[4] * s[1] ** 4
            + 6 * g[3] * s[1] ** 2 * s[2]
            + g[2] * (3 * s[2] ** 2 + 4 * s[1] * s[3])
            + g[1] * s[4]
        )
    return out


@dataclass(frozen=True)
class EndEffectorPath:
    """The end-effector path the arm must follow, in ``map`` (m), ending at rest.

    waypoints: (K, 3) positions, K >= 2. times: optional (K,) strictly increasing stamps (s,
    first = 0). start_velocity, start_acceleration: optional (3,) end-effector velocity (m/s)
    and acceleration (m/s^2) at t = 0 for a plan that starts moving (a handover).

    method ``"paper"`` (section 5): with times, the clamped cubic spline through ``(times,
    waypoints)``; without, the natural cubic spline through the waypoints in chord length,
    traversed with the rest-to-rest cubic time law over ``duration`` (for two waypoints the
    straight line of the paper); in motion the waypoints are timed by chord length and the
    spline starts with the start velocity. It is C2: its jerk jumps at the knots.

    method ``"general"``: the same timing with C4 quintic splines (:class:`QuinticSpline`)
    and the septic law (:func:`septic_rest_to_rest`), so from rest it starts and ends with
    zero velocity and acceleration, and in motion it starts with the start velocity and
    acceleration. join_duration > 0 (s): waypoints[0] is where the end effector is and the
    path proper (waypoints[1:], from rest, its stamps shifted to start at join_duration)
    begins join_duration after the start; the join is the quintic (:func:`join_coefficients`)
    from the start state onto the path proper's start, matching its position, velocity and
    acceleration (JOIN_MATCHED_ORDER): the joined path is C2 at the join's end and C4
    everywhere else after t = 0.
    """

    waypoints: np.ndarray
    duration: float
    times: np.ndarray | None = None
    start_velocity: np.ndarray | None = None
    start_acceleration: np.ndarray | None = None
    method: str = "general"
    join_duration: float = 0.0

    def sample(self, t: np.ndarray) -> Profile:
        """Position, velocity, acceleration at times ``t`` (S,): three (S, 3) arrays."""
        if self.method == "paper":
            return self._sample_paper(np.asarray(t, float))
        pos, vel, acc = self.derivatives(t, 2)
        return pos, vel, acc

    def derivatives(self, t: np.ndarray, count: int = 4) -> list[np.ndarray]:
        """Position and its first ``count`` (<= 4) time derivatives at ``t`` (S,), (S, 3) each.

        The general method only (the paper's cubic path has no third derivative to speak of).
        """
        if self.method == "paper":
            raise ValueError("derivatives beyond the acceleration exist only for 'general'")
        t = np.asarray(t, float)
        if self.join_duration <= 0.0:
            return self._whole().derivatives(t, count)
        join = self.join_duration
        after = self.proper().derivatives(t - join, count)
        before = _join_values(self.join_polynomial(), t, join, count)
        joining = (t < join)[:, None]
        return [np.where(joining, b, a) for b, a in zip(before, after, strict=True)]

    def proper(self) -> SmoothPath:
        """The path proper after the join (from rest, its own clock starting at 0)."""
        cached = self.__dict__.get("_proper")
        if cached is None:
            points = np.asarray(self.waypoints, float)[1:]
            times = None
            if self.times is not None:
                times = np.asarray(self.times, float)[1:]
                times = times - times[0]
            cached = self._smooth(points, self.duration - self.join_duration, times, moving=False)
            object.__setattr__(self, "_proper", cached)
        return cached

    def _whole(self) -> SmoothPath:
        """The whole path as one smooth path (no join), built once."""
        cached = self.__dict__.get("_whole_path")
        if cached is None:
            cached = self._smooth(self.waypoints, self.duration, self.times, moving=True)
            object.__setattr__(self, "_whole_path", cached)
        return cached

    def join_polynomial(self) -> np.ndarray:
        """Coefficients (6, 3) of the join in local time from 0 to ``join_duration``."""
        cached = self.__dict__.get("_join")
        if cached is None:
            start = (
                np.asarray(self.waypoints, float)[0],
                _vector(self.start_velocity),
                _vector(self.start_acceleration),
            )
            proper = self.proper().derivatives(np.array([0.0]), JOIN_MATCHED_ORDER)
            cached = join_coefficients(start, [d[0] for d in proper], self.join_duration)
            object.__setattr__(self, "_join", cached)
        return cached

    def _smooth(
        self, points: np.ndarray, duration: float, times: np.ndarray | None, moving: bool
    ) -> SmoothPath:
        velocity = _vector(self.start_velocity) if moving else np.zeros(3)
        acceleration = _vector(self.start_acceleration) if moving else np.zeros(3)
        return SmoothPath(np.asarray(points, float), duration, times, velocity, acceleration)

    def _sample_paper(self, t: np.ndarray) -> Profile:
        points = np.asarray(self.waypoints, float)
        start_velocity = _vector(self.start_velocity)
        knots = self.times
        if knots is None and np.any(start_velocity):
            # moving start: time the waypoints by chord length, clamped to that velocity
            chord = np.linalg.norm(np.diff(points, axis=0), axis=1)
            knots = self.duration * np.concatenate(([0.0], np.cumsum(chord))) / chord.sum()
        if knots is not None:
            knots = np.asarray(knots, float)
            slopes = clamped_spline_slopes(knots, points, start_velocity, np.zeros(3))
            pos, vel, acc = evaluate_hermite(knots, points.T, slopes.T, t)
            return pos.T, vel.T, acc.T
        chord = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))))
        length = chord[-1]
        sigma, sigma_d, sigma_dd = rest_to_rest(self.duration, t)
        if length == 0.0:
            zeros = np.zeros(t.shape + (3,))
            return np.broadcast_to(points[0], t.shape + (3,)).copy(), zeros, zeros.copy()
        slopes = spline_slope_operator(chord, "natural") @ points
        geo, geo_s, geo_ss = evaluate_hermite(chord, points.T, slopes.T, sigma * length)
        s_d, s_dd = sigma_d * length, sigma_dd * length
        return geo.T, (geo_s * s_d).T, (geo_ss * s_d**2 + geo_s * s_dd).T


def _join_values(
    coefficients: np.ndarray, t: np.ndarray, join: float, count: int
) -> list[np.ndarray]:
    """The join polynomial (K, 3) and its derivatives at ``min(t, join)``, (S, 3) each."""
    local = np.clip(t, 0.0, join)[:, None]
    return polynomial_derivatives(coefficients.T[None, :, :], local, count)


def _vector(value: np.ndarray | None) -> np.ndarray:
    return np.zeros(3) if value is None else np.asarray(value, float)
