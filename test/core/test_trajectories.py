"""Time laws: the quintic of eqs 29-39, Hermite and spline curves, correction bumps, paths.

Every analytic rate is checked against central differences of the quantity it claims to
be the rate of; boundary conditions are checked at both ends; a few coefficients are
worked out by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mobman_ros.core.ee_paths import EndEffectorPath
from mobman_ros.core.trajectories import (
    clamped_spline_slopes,
    correction_basis,
    evaluate_hermite,
    evaluate_quintic,
    interpolate_quintic,
    quintic_coefficients,
    rest_to_rest,
    spline_slope_operator,
)
from support.differences import central


def assert_rates(profile, t: np.ndarray, atol: float = 1e-6, rtol: float = 1e-6) -> None:
    """velocity == d/dt position and acceleration == d/dt velocity, by central differences.

    profile: t -> (pos, vel, acc), arrays indexed by the times t on any one axis.
    """
    _, vel, acc = profile(t)
    scale_v = np.max(np.abs(vel)) + 1.0
    scale_a = np.max(np.abs(acc)) + 1.0
    np.testing.assert_allclose(
        vel, central(lambda s: profile(s)[0], t), rtol=rtol, atol=atol * scale_v
    )
    np.testing.assert_allclose(
        acc, central(lambda s: profile(s)[1], t), rtol=rtol, atol=atol * scale_a
    )


def away_from(knots: np.ndarray, t: np.ndarray, gap: float = 1e-4) -> np.ndarray:
    """The times of t farther than gap from every knot (differences must not straddle one)."""
    return t[np.min(np.abs(t[:, None] - knots[None, :]), axis=1) > gap]


# ------------------------------------------------------------------ quintic, eqs 29-39


@pytest.mark.parametrize(
    ("start", "goal", "duration", "acc0", "accf", "v0", "expected"),
    [
        # the classic rest-to-rest quintic 10 s^3 - 15 s^4 + 6 s^5
        pytest.param(0.0, 1.0, 1.0, 0.0, 0.0, 0.0, [0, 0, 0, 10, -15, 6], id="rest-to-rest"),
        # T = 2, acc0 = 1: a2 = 1/2, a3 = (20 - 3*4)/16, a4 = (-30 + 3*4)/32, a5 = (12 - 4)/64
        pytest.param(
            0.0, 1.0, 2.0, 1.0, 0.0, 0.0, [0, 0, 0.5, 0.5, -0.5625, 0.125], id="start-acc"
        ),
        # v0 = 1: a3 = (20 - 12)/2, a4 = (-30 + 16)/2, a5 = (12 - 6)/2
        pytest.param(0.0, 1.0, 1.0, 0.0, 0.0, 1.0, [0, 1, 0, 4, -7, 3], id="start-velocity"),
        # T = 1, th0 = 1, thf = 3, accf = -2: a3 = (40 - 2)/2, a4 = (-60 + 4)/2, a5 = (24 - 2)/2
        pytest.param(1.0, 3.0, 1.0, 0.0, -2.0, 0.0, [1, 0, 0, 19, -28, 11], id="goal-acc"),
    ],
)
def test_quintic_hand_coefficients(start, goal, duration, acc0, accf, v0, expected):
    coefficients = quintic_coefficients(start, goal, duration, acc0, accf, v0)
    np.testing.assert_allclose(coefficients, expected, atol=1e-12)


def _boundary_cases(rng: np.random.Generator, n: int):
    return dict(
        start=rng.uniform(-2, 2, n),
        goal=rng.uniform(-2, 2, n),
        duration=rng.uniform(0.5, 6.0, n),
        start_acceleration=rng.uniform(-3, 3, n),
        goal_acceleration=rng.uniform(-3, 3, n),
        start_velocity=rng.uniform(-1, 1, n),
        goal_velocity=rng.uniform(-1, 1, n),
    )


def test_quintic_meets_all_six_boundary_conditions():
    case = _boundary_cases(np.random.default_rng(0), 25)
    coefficients = quintic_coefficients(**case)
    assert coefficients.shape == (25, 6)
    pos0, vel0, acc0 = evaluate_quintic(coefficients, 0.0)
    posf, velf, accf = evaluate_quintic(coefficients, case["duration"])
    np.testing.assert_allclose(pos0, case["start"], atol=1e-12)  # eq 30
    np.testing.assert_allclose(posf, case["goal"], atol=1e-10)  # eq 31
    np.testing.assert_allclose(vel0, case["start_velocity"], atol=1e-12)  # eq 32
    np.testing.assert_allclose(velf, case["goal_velocity"], atol=1e-10)  # eq 33
    np.testing.assert_allclose(acc0, case["start_acceleration"], atol=1e-12)
    np.testing.assert_allclose(accf, case["goal_acceleration"], atol=1e-9)


def test_quintic_defaults_start_and_end_at_rest():
    coefficients = quintic_coefficients(0.3, -1.1, 5.0, 0.7, -0.4)
    _, vel0, _ = evaluate_quintic(coefficients, 0.0)
    _, velf, _ = evaluate_quintic(coefficients, 5.0)
    assert vel0 == 0.0
    assert velf == pytest.approx(0.0, abs=1e-12)


def test_quintic_coefficients_solve_the_boundary_value_system():
    case = _boundary_cases(np.random.default_rng(1), 10)
    coefficients = quintic_coefficients(**case)
    for i in range(10):
        tf = case["duration"][i]
        rows = []
        for t in (0.0, tf):
            rows.append([t**k for k in range(6)])
            rows.append([k * t ** (k - 1) if k else 0.0 for k in range(6)])
            rows.append([k * (k - 1) * t ** (k - 2) if k > 1 else 0.0 for k in range(6)])
        rhs = [
            case["start"][i],
            case["start_velocity"][i],
            case["start_acceleration"][i],
            case["goal"][i],
            case["goal_velocity"][i],
            case["goal_acceleration"][i],
        ]
        np.testing.assert_allclose(coefficients[i], np.linalg.solve(rows, rhs), atol=1e-9)


def test_quintic_broadcasts_a_population_over_time():
    # the problem's use: (P, 6) coefficients against (1, S) times gives (P, S)
    coefficients = quintic_coefficients(0.2, 1.0, 5.0, np.linspace(-1, 1, 4), 0.5)
    t = np.linspace(0, 5, 11)
    pos, vel, acc = evaluate_quintic(coefficients[:, None, :], t[None, :])
    assert pos.shape == vel.shape == acc.shape == (4, 11)
    np.testing.assert_allclose(pos[2], evaluate_quintic(coefficients[2], t)[0])


def test_quintic_rates_match_central_differences():
    coefficients = quintic_coefficients(**_boundary_cases(np.random.default_rng(2), 5))
    t = np.linspace(0.0, 6.0, 61)
    assert_rates(lambda s: evaluate_quintic(coefficients[:, None, :], s[None, :]), t)


def test_interpolate_quintic_is_exact_for_a_quintic():
    rng = np.random.default_rng(3)
    coefficients = rng.normal(size=(3, 6))  # three dimensions, one quintic each
    times = np.sort(np.concatenate(([0.0, 4.0], rng.uniform(0.1, 3.9, 5))))

    def truth(t):
        pos, vel, acc = evaluate_quintic(coefficients[None, :, :], t[:, None])
        return pos, vel, acc  # (M, 3)

    samples = truth(times)
    query = np.linspace(0.0, 4.0, 97)
    got = interpolate_quintic(times, *samples, query)
    for g, w in zip(got, truth(query), strict=True):
        assert g.shape == (97, 3)
        np.testing.assert_allclose(g, w, rtol=1e-9, atol=1e-9)


def test_interpolate_quintic_clamps_outside_the_samples():
    times = np.array([0.0, 1.0, 2.5])
    pos = np.array([[0.0], [1.0], [-1.0]])
    vel = np.array([[0.5], [0.0], [0.2]])
    acc = np.array([[0.0], [1.0], [0.3]])
    p, v, a = interpolate_quintic(times, pos, vel, acc, np.array([-1.0, 0.0, 2.5, 9.0]))
    np.testing.assert_allclose(p[:, 0], [0.0, 0.0, -1.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(v[:, 0], [0.5, 0.5, 0.2, 0.2], atol=1e-12)
    np.testing.assert_allclose(a[:, 0], [0.0, 0.0, 0.3, 0.3], atol=1e-12)


def test_interpolate_quintic_rates_match_central_differences():
    rng = np.random.default_rng(4)
    times = np.array([0.0, 0.4, 1.0, 1.7, 2.0])
    pos, vel, acc = rng.normal(size=(3, 5, 2))
    t = away_from(times, np.linspace(0.01, 1.99, 80))
    assert_rates(lambda s: interpolate_quintic(times, pos, vel, acc, s), t, atol=1e-6)
    # and the interpolant is C2: it hits every sample with its value, rate and acceleration
    got = interpolate_quintic(times, pos, vel, acc, times)
    for g, w in zip(got, (pos, vel, acc), strict=True):
        np.testing.assert_allclose(g, w, atol=1e-10)


# ------------------------------------------------------------------ Hermite curves and splines

KNOTS = np.array([0.0, 0.3, 1.1, 1.5, 2.6, 3.0])


def test_evaluate_hermite_interpolates_values_and_slopes():
    rng = np.random.default_rng(5)
    values, slopes = rng.normal(size=(2, 2, KNOTS.size))
    pos, vel, acc = evaluate_hermite(KNOTS, values, slopes, KNOTS)
    assert pos.shape == vel.shape == acc.shape == (2, KNOTS.size)
    np.testing.assert_allclose(pos, values, atol=1e-12)
    np.testing.assert_allclose(vel, slopes, atol=1e-12)


def test_evaluate_hermite_rates_match_central_differences():
    rng = np.random.default_rng(6)
    values, slopes = rng.normal(size=(2, 3, KNOTS.size))
    t = away_from(KNOTS, np.linspace(0.005, 2.995, 150))
    assert_rates(lambda s: evaluate_hermite(KNOTS, values, slopes, s), t)


def test_evaluate_hermite_reproduces_a_cubic():
    cubic = np.polynomial.Polynomial([0.3, -1.0, 0.7, 0.25])
    t = np.linspace(0.0, 3.0, 41)
    pos, vel, acc = evaluate_hermite(KNOTS, cubic(KNOTS), cubic.deriv()(KNOTS), t)
    np.testing.assert_allclose(pos, cubic(t), atol=1e-12)
    np.testing.assert_allclose(vel, cubic.deriv()(t), atol=1e-11)
    np.testing.assert_allclose(acc, cubic.deriv(2)(t), atol=1e-10)


def _acceleration_jumps(values: np.ndarray, slopes: np.ndarray) -> np.ndarray:
    """|acc(knot+) - acc(knot-)| at the interior knots of a Hermite curve, (..., N - 2)."""
    inner = KNOTS[1:-1]
    left = evaluate_hermite(KNOTS, values, slopes, inner - 1e-9)[2]
    right = evaluate_hermite(KNOTS, values, slopes, inner + 1e-9)[2]
    return np.abs(right - left)


@pytest.mark.parametrize("ends", ["clamped", "natural"])
def test_spline_slope_operator_gives_a_c2_spline_with_its_end_conditions(ends):
    rng = np.random.default_rng(7)
    values = rng.normal(size=(2, KNOTS.size))
    operator = spline_slope_operator(KNOTS, ends)
    assert operator.shape == (KNOTS.size, KNOTS.size)
    slopes = (operator @ values.T).T
    assert np.max(_acceleration_jumps(values, slopes)) < 1e-5
    _, vel, acc = evaluate_hermite(KNOTS, values, slopes, KNOTS[[0, -1]])
    if ends == "clamped":
        np.testing.assert_allclose(vel, 0.0, atol=1e-12)
    else:
        np.testing.assert_allclose(acc, 0.0, atol=1e-9)
    # a random Hermite curve is not C2: the check above can fail
    assert np.max(_acceleration_jumps(values, rng.normal(size=values.shape))) > 1e-2


def test_natural_spline_reproduces_a_straight_line_and_clamped_a_constant():
    line = 0.4 - 1.5 * KNOTS
    np.testing.assert_allclose(spline_slope_operator(KNOTS, "natural") @ line, -1.5, atol=1e-12)
    np.testing.assert_allclose(
        spline_slope_operator(KNOTS, "clamped") @ np.full(KNOTS.size, 2.0), 0.0, atol=1e-12
    )


def test_spline_slope_operator_refuses_unknown_end_conditions():
    with pytest.raises(ValueError, match="clamped"):
        spline_slope_operator(KNOTS, "periodic")


def test_clamped_spline_with_end_slopes_reproduces_a_cubic():
    # a cubic is its own C2 spline: with its true end slopes, the clamped spline is exact
    cubics = [np.polynomial.Polynomial(c) for c in ([1.0, 0.5, -0.3, 0.2], [0.0, -2.0, 1.0, 0.1])]
    values = np.stack([c(KNOTS) for c in cubics], axis=-1)  # (N, 2)
    start = np.array([c.deriv()(KNOTS[0]) for c in cubics])
    end = np.array([c.deriv()(KNOTS[-1]) for c in cubics])
    slopes = clamped_spline_slopes(KNOTS, values, start, end)
    np.testing.assert_allclose(slopes, np.stack([c.deriv()(KNOTS) for c in cubics], -1), atol=1e-10)


# ------------------------------------------------------------------ correction bumps

UNIFORM = np.linspace(0.0, 5.0, 11)  # h = 0.5 s


def test_correction_basis_interpolation_property():
    pos, vel, acc = correction_basis(UNIFORM, UNIFORM)
    assert pos.shape == vel.shape == acc.shape == (11, 11)
    np.testing.assert_allclose(pos, np.eye(11), atol=1e-15)  # 1 at its knot, 0 at the others
    np.testing.assert_allclose(vel, 0.0, atol=1e-12)  # zero rate at every knot
    h = UNIFORM[1] - UNIFORM[0]
    own = np.diag(acc)
    np.testing.assert_allclose(own, -8.0 / h**2)  # phi''(0) = -8
    off = acc - np.diag(own)
    np.testing.assert_allclose(off, 0.0, atol=1e-12)  # zero acceleration at the neighbours


def test_correction_basis_is_phi_of_the_scaled_time():
    t = np.linspace(0.0, 5.0, 101)
    pos, _, _ = correction_basis(UNIFORM, t)
    s = (t[None, :] - UNIFORM[:, None]) / 0.5
    np.testing.assert_allclose(pos, np.where(np.abs(s) < 1, (1 - s**2) ** 4, 0.0), atol=1e-15)


def test_correction_basis_rates_match_central_differences():
    t = np.linspace(0.003, 4.997, 173)
    assert_rates(lambda s: correction_basis(UNIFORM, s), t)


def test_correction_basis_is_c3_at_the_edges_of_its_support():
    # zero value, rate, acceleration and jerk at the neighbouring knots: inside the support
    # the acceleration grows like the square of the distance from the edge (phi has a
    # fourth-order zero at s = +-1), not linearly as it would with a jerk there
    bump, edges = 5, (2.0, 3.0)  # bump 5 sits at 2.5 s, h = 0.5 s
    for edge in edges:
        inward = math.copysign(1.0, 2.5 - edge)
        near, nearer = edge + inward * np.array([1e-3, 1e-4])
        acc = correction_basis(UNIFORM, np.array([near, nearer]))[2][bump]
        assert acc[0] / acc[1] == pytest.approx(100.0, rel=0.01)
        outside = correction_basis(UNIFORM, np.array([edge - inward * 1e-4]))
        assert all(a[bump, 0] == 0.0 for a in outside)


# ------------------------------------------------------------------ rest-to-rest time law


def test_rest_to_rest_is_the_cubic_time_law():
    t = np.linspace(0, 4.0, 21)
    sigma, sigma_d, sigma_dd = rest_to_rest(4.0, t)
    tau = t / 4.0
    np.testing.assert_allclose(sigma, 3 * tau**2 - 2 * tau**3, atol=1e-15)
    assert sigma[0] == 0.0 and sigma[-1] == 1.0
    assert sigma_d[0] == 0.0 and sigma_d[-1] == 0.0
    assert_rates(lambda s: rest_to_rest(4.0, s), np.linspace(0.01, 3.99, 50))


def test_rest_to_rest_outside_the_duration_is_a_held_position():
    _, sigma_d, sigma_dd = rest_to_rest(4.0, np.array([-1.0, 5.0]))
    np.testing.assert_array_equal(sigma_d, 0.0)
    np.testing.assert_array_equal(sigma_dd, 0.0)


# ------------------------------------------------------------------ end-effector paths

A, B = np.array([2.0, 0.0, 1.0]), np.array([-2.0, 2.0, 2.0])  # the paper's straight line


def test_untimed_straight_line_is_the_papers_cubic():
    path = EndEffectorPath(np.stack((A, B)), 5.0, method="paper")
    t = np.linspace(0.0, 5.0, 26)
    pos, vel, acc = path.sample(t)
    tau = (t / 5.0)[:, None]
    np.testing.assert_allclose(pos, A + (B - A) * (3 * tau**2 - 2 * tau**3), atol=1e-12)
    np.testing.assert_allclose(vel, (B - A) * (6 * tau - 6 * tau**2) / 5.0, atol=1e-12)
    np.testing.assert_allclose(acc, (B - A) * (6 - 12 * tau) / 25.0, atol=1e-12)


def _assert_path(path: EndEffectorPath, start_velocity=(0.0, 0.0, 0.0)) -> None:
    """Ends, rest at the end, the given start velocity, and rates vs differences."""
    T = path.duration
    pos, vel, _ = path.sample(np.array([0.0, T]))
    np.testing.assert_allclose(pos, np.asarray(path.waypoints)[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(vel[0], start_velocity, atol=1e-12)
    np.testing.assert_allclose(vel[1], 0.0, atol=1e-12)
    knots = path.times if path.times is not None else np.array([0.0, T])
    t = away_from(np.asarray(knots), np.linspace(0.005, T - 0.005, 157))
    assert_rates(path.sample, t)


CURVE = np.array([[2.0, 0.0, 1.0], [1.0, 0.8, 1.4], [-0.5, 1.2, 1.3], [-2.0, 2.0, 2.0]])


def test_untimed_curve_passes_every_waypoint_and_starts_and_ends_at_rest():
    path = EndEffectorPath(CURVE, 6.0, method="paper")
    _assert_path(path)
    # the geometric path is in chord length: waypoint k at sigma(t_k) = chord_k / length
    chord = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(CURVE, axis=0), axis=1))))
    for k in (1, 2):
        roots = np.roots([-2.0, 3.0, 0.0, -chord[k] / chord[-1]])  # 3 tau^2 - 2 tau^3 = c
        tau = next(r.real for r in roots if abs(r.imag) < 1e-12 and 0 < r.real < 1)
        np.testing.assert_allclose(path.sample(np.array([6.0 * tau]))[0][0], CURVE[k], atol=1e-9)


@pytest.mark.parametrize("method", ["paper", "general"])
def test_timed_path_is_a_clamped_spline_through_its_stamps(method):
    times = np.array([0.0, 1.0, 2.5, 4.0])
    path = EndEffectorPath(CURVE, 4.0, times, method=method)
    _assert_path(path)
    np.testing.assert_allclose(path.sample(times)[0], CURVE, atol=1e-12)
    left = path.sample(times[1:-1] - 1e-9)[2]
    right = path.sample(times[1:-1] + 1e-9)[2]
    np.testing.assert_allclose(left, right, atol=1e-5)


@pytest.mark.parametrize("method", ["paper", "general"])
@pytest.mark.parametrize("timed", [False, True], ids=["untimed", "timed"])
def test_path_with_a_start_velocity(timed, method):
    v0 = np.array([-0.3, 0.2, 0.1])
    times = np.array([0.0, 1.5, 3.0, 5.0]) if timed else None
    path = EndEffectorPath(CURVE, 5.0, times, v0, method=method)
    _assert_path(path, v0)
    if not timed:
        # untimed with a start velocity: the waypoints are stamped by chord length
        chord = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(CURVE, axis=0), axis=1))))
        stamps = 5.0 * chord / chord[-1]
        np.testing.assert_allclose(path.sample(stamps)[0], CURVE, atol=1e-12)


@pytest.mark.parametrize("method", ["paper", "general"])
def test_path_of_one_repeated_point_stands_still(method):
    point = np.array([0.5, -0.2, 1.5])
    path = EndEffectorPath(np.stack((point, point)), 3.0, method=method)
    pos, vel, acc = path.sample(np.linspace(0, 3, 7))
    np.testing.assert_allclose(pos, np.broadcast_to(point, (7, 3)))
    np.testing.assert_array_equal(vel, 0.0)
    np.testing.assert_array_equal(acc, 0.0)


@pytest.mark.parametrize("method", ["paper", "general"])
def test_path_sample_shapes(method):
    path = EndEffectorPath(np.stack((A, B)), 5.0, method=method)
    for out in path.sample(np.linspace(0, 5, 9)):
        assert out.shape == (9, 3)
    assert math.isclose(path.sample(np.array([2.5]))[0][0, 2], 1.5)
