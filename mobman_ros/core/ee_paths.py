"""End-effector paths (m, ``map``, times in s): the general method's C4 path through the
waypoints (:class:`SmoothPath`), the quintic join from where the end effector is onto a path
that starts elsewhere (:func:`join_coefficients`), and :class:`EndEffectorPath`, the path a
scenario plans along (README, "Model decisions"). Time laws: :mod:`trajectories`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mobman_ros.core.trajectories import (
    Profile,
    QuinticSpline,
    clamped_spline_slopes,
    evaluate_hermite,
    polynomial_derivatives,
    rest_to_rest,
    septic_rest_to_rest,
    spline_slope_operator,
)

# The join matches the path proper's position, velocity and acceleration where it meets it
# (higher orders would make long joins swing: the end jerk's term grows as duration^3).
JOIN_MATCHED_ORDER = 2


def join_coefficients(
    start: tuple[np.ndarray, np.ndarray, np.ndarray],
    end: list[np.ndarray],
    duration: float | np.ndarray,
) -> np.ndarray:
    """The join: the polynomial (3 + len(end), D) from a state to a path's start, lowest first.

    start: position, velocity, acceleration (D,) at local time 0 (the end effector now);
    end: position and its first ``len(end) - 1`` derivatives (D,) at ``duration`` (s; an
    array of durations (M,) gives the M joins at once, (M, 3 + len(end), D)). With position,
    velocity and acceleration at both ends it is the quintic of eqs 29-39 in each
    coordinate: the joined path is continuous in acceleration at both ends of the join.
    """
    size = 3 + len(end)
    durations = np.asarray(duration, dtype=float)
    lhs = np.zeros(durations.shape + (size, size))
    rhs = np.zeros(durations.shape + (size, np.asarray(start[0]).size))
    for order in range(3):  # derivatives 0..2 at t = 0
        lhs[..., order, order] = math.factorial(order)
        rhs[..., order, :] = start[order]
    for order in range(len(end)):  # derivatives 0..len(end)-1 at t = duration
        for k in range(order, size):
            lhs[..., 3 + order, k] = math.perm(k, order) * _powers(durations, k - order)
        rhs[..., 3 + order, :] = end[order]
    return np.linalg.solve(lhs, rhs)


def _powers(values: np.ndarray, exponent: int) -> np.ndarray:
    """``values ** exponent`` by Python's float power, element by element: numpy's power can
    differ from it by an ulp, and one join must not depend on how many were built at once."""
    flat = [float(v) ** exponent for v in values.ravel()]
    return np.array(flat).reshape(values.shape) if values.ndim else np.float64(flat[0])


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
        # each piece evaluated at its own times only (every operation is per sample)
        joining = t < join
        after = self.proper().derivatives(t[~joining] - join, count)
        before = _join_values(self.join_polynomial(), t[joining], join, count)
        out = [np.empty(t.shape + (3,)) for _ in range(count + 1)]
        for value, b, a in zip(out, before, after, strict=True):
            value[joining], value[~joining] = b, a
        return out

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
