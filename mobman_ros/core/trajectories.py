"""Time laws: the quintic of eqs 29-39 and cubic splines for paths and corrections.

All functions return ``(position, velocity, acceleration)`` triples and broadcast over
leading axes. Times in seconds.
"""

from __future__ import annotations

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


@dataclass(frozen=True)
class EndEffectorPath:
    """The end-effector path the arm must follow, in ``map`` (m), starting and ending at rest.

    waypoints: (K, 3) positions, K >= 2. times: optional (K,) strictly increasing stamps (s,
    first = 0): the path is then the clamped cubic spline through ``(times, waypoints)``.
    Without times, the geometric path is the natural cubic spline through the waypoints in
    chord length, traversed with the rest-to-rest cubic time law over ``duration``; for two
    waypoints this is the straight line of the paper's section 5. start_velocity: optional
    (3,) end-effector velocity at t = 0 (m/s) for a plan that starts moving (a handover);
    the waypoints are then timed by chord length and the spline starts with that slope.
    """

    waypoints: np.ndarray
    duration: float
    times: np.ndarray | None = None
    start_velocity: np.ndarray | None = None

    def sample(self, t: np.ndarray) -> Profile:
        """Position, velocity, acceleration at times ``t`` (S,): three (S, 3) arrays."""
        t = np.asarray(t, float)
        points = np.asarray(self.waypoints, float)
        start_velocity = np.zeros(3) if self.start_velocity is None else self.start_velocity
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
