"""Time laws: the quintic of eqs 29-39, splines for paths and corrections, rest-to-rest laws.

The paper's method times its path by cubic splines (section 5); the general method by C4
quintic splines and a septic rest-to-rest law (README, "Model decisions"); the end-effector
paths built from them, with the join, are in :mod:`mobman_ros.core.ee_paths`. Functions return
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
    if times.size < 2:  # no interval: as below, query by query
        h = (times[k + 1] - times[k])[:, None]
        coeffs = quintic_coefficients(pos[k], pos[k + 1], h, acc[k], acc[k + 1], vel[k], vel[k + 1])
        return evaluate_quintic(coeffs, (t - times[k])[:, None])
    # each interval's quintic once (S - 1, D, 6), then the query's interval's
    h = np.diff(times)[:, None]
    coeffs = quintic_coefficients(pos[:-1], pos[1:], h, acc[:-1], acc[1:], vel[:-1], vel[1:])
    return evaluate_quintic(np.take(coeffs, k, axis=0), (t - times[k])[:, None])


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
    # the powers' coefficients one after another in memory: c[..., k] is a strided view
    return _horner(np.ascontiguousarray(np.moveaxis(c, -1, 0)), np.asarray(t, float), count)


def _horner(series: np.ndarray, t: np.ndarray, count: int) -> list[np.ndarray]:
    """:func:`polynomial_derivatives` of the coefficients ``series`` (K, ...), power k at
    ``series[k]``."""
    shape = np.broadcast_shapes(series.shape[1:], t.shape)
    out = []
    for order in range(count + 1):
        value = np.zeros(shape)
        for k in range(series.shape[0] - 1, order - 1, -1):  # Horner on the derived series
            factor = math.perm(k, order)
            # value * t + factor * c_k in place (the same two roundings); x 1 is exact
            np.multiply(value, t, out=value)
            value += series[k] if factor == 1 else factor * series[k]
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

    def _series(self) -> np.ndarray:
        """:meth:`coefficients` power first, (6, N - 1, D), contiguous (built once)."""
        cached = self.__dict__.get("_power_first")
        if cached is None:
            cached = np.ascontiguousarray(np.moveaxis(self.coefficients(), -1, 0))
            object.__setattr__(self, "_power_first", cached)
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
        out = _horner(np.take(self._series(), k, axis=1), local, count)
        outside = ((t < knots[0]) | (t > knots[-1]))[:, None]
        return [out[0]] + [np.where(outside, 0.0, d) for d in out[1:]]
