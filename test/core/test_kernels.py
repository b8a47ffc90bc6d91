"""The compiled kernels against the numpy reference they replace.

Every kernel mirrors a numpy function of the core operation for operation, so the two
must agree to rounding: the same flags (valid, torque_ok, number of eq-41 regenerations),
costs to 1e-9 relative. The populations below are drawn inside the search box and also
three times wider, so that many via-points need eq 41 and many individuals fail, and the
obstacle scenario makes footprints collide.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mobman_ros.core import geometry, inverse_kinematics, kernels
from mobman_ros.core.dynamics import actuator_torques, generalized_forces
from mobman_ros.core.geometry import ObstacleSet
from mobman_ros.core.problem import (
    PlanningProblem,
    _draw_multiples,
    _individual_keys,
    _kernel_constants,
)
from mobman_ros.core.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"
PAPER = ("paper_torque", "paper_manipulability", "paper_mixed", "paper_obstacle")
RTOL = 1e-9


@pytest.fixture(scope="module", params=PAPER)
def problem(request):
    return PlanningProblem(load_scenario(SCENARIOS / f"{request.param}.yaml"))


def _population(problem: PlanningProblem, seed: int) -> np.ndarray:
    """200 vectors in the search box, 200 in a box three times wider (many repairs)."""
    rng = np.random.default_rng(seed)
    span = problem.upper - problem.lower
    inside = problem.lower + span * rng.random((200, 4))
    wide = problem.lower - span + 3 * span * rng.random((200, 4))
    return np.vstack((inside, wide))


def _both(problem: PlanningProblem, function, *args, monkeypatch):
    """(numpy result, kernel result) of ``function(*args)``."""
    monkeypatch.setattr(kernels, "ENABLED", False)
    reference = function(*args)
    monkeypatch.setattr(kernels, "ENABLED", True)
    return reference, function(*args)


def _assert_close(reference: np.ndarray, compiled: np.ndarray) -> None:
    """Same non-finite entries, finite ones equal to RTOL relative."""
    reference, compiled = np.asarray(reference), np.asarray(compiled)
    assert reference.shape == compiled.shape
    np.testing.assert_array_equal(np.isfinite(reference), np.isfinite(compiled))
    finite = np.isfinite(reference)
    np.testing.assert_allclose(compiled[finite], reference[finite], rtol=RTOL, atol=0.0)


def test_kernel_thresholds_are_the_cores():
    assert kernels.TOLERANCE == geometry.TOLERANCE
    assert kernels.MIN_FOREARM_COSINE == inverse_kinematics.MIN_FOREARM_COSINE
    assert kernels.MIN_ALONG_HEADING_COSINE == inverse_kinematics.MIN_ALONG_HEADING_COSINE
    assert kernels.MIN_REACH == inverse_kinematics.MIN_REACH


@pytest.mark.parametrize("seed", [0, 1])
def test_evaluate_matches_the_numpy_path(problem, seed, monkeypatch):
    x = _population(problem, seed)
    reference, compiled = _both(problem, problem.evaluate, x, monkeypatch=monkeypatch)
    # the populations exercise what the kernel must reproduce
    assert reference.valid.any() and not reference.valid.all()
    assert np.count_nonzero(reference.repaired) > 20
    assert reference.torque_ok.any() and (reference.valid & ~reference.torque_ok).any()
    np.testing.assert_array_equal(compiled.valid, reference.valid)
    np.testing.assert_array_equal(compiled.torque_ok, reference.torque_ok)
    np.testing.assert_array_equal(compiled.repaired, reference.repaired)
    for name in ("cost", "total_torque", "manipulability_sum"):
        _assert_close(getattr(reference, name), getattr(compiled, name))


def test_via_rollout_matches_the_numpy_path(problem, monkeypatch):
    x = _population(problem, 2)
    reference, compiled = _both(problem, problem._via_rollout, x, monkeypatch=monkeypatch)
    for ref, out in zip(reference, compiled, strict=True):
        assert ref.shape == out.shape and ref.dtype == out.dtype
    np.testing.assert_allclose(compiled[0], reference[0], rtol=RTOL, atol=1e-12)
    np.testing.assert_allclose(compiled[1], reference[1], rtol=RTOL, atol=1e-12)
    np.testing.assert_allclose(compiled[2], reference[2], rtol=RTOL, atol=1e-12)
    np.testing.assert_array_equal(compiled[3], reference[3])
    np.testing.assert_array_equal(compiled[4], reference[4])


def test_sample_matches_the_numpy_path(problem, monkeypatch):
    x = _population(problem, 3)
    monkeypatch.setattr(kernels, "ENABLED", False)
    evaluation = problem.evaluate(x)
    repaired = x[np.flatnonzero(evaluation.valid & (evaluation.repaired > 0))[0]]
    plain = x[np.flatnonzero(evaluation.valid & (evaluation.repaired == 0))[0]]
    times = np.linspace(0.0, problem.scenario.duration, 37)
    for vector in (repaired, plain):
        reference, compiled = _both(problem, problem.sample, vector, times, monkeypatch=monkeypatch)
        for name in ("q", "qd", "qdd", "tau"):
            np.testing.assert_allclose(
                getattr(compiled, name), getattr(reference, name), rtol=RTOL, atol=1e-9
            )
        np.testing.assert_array_equal(compiled.valid, reference.valid)


def test_obstacle_scenario_collisions_change_the_outcome(monkeypatch):
    """The obstacle scenario's population collides: removing the obstacle changes its flags,
    and the kernel reproduces both versions."""
    scenario = load_scenario(SCENARIOS / "paper_obstacle.yaml")
    with_obstacle = PlanningProblem(scenario)
    without = PlanningProblem(scenario.with_changes(obstacles=()))
    x = _population(with_obstacle, 4)
    outcomes = []
    for problem in (with_obstacle, without):
        reference, compiled = _both(problem, problem.evaluate, x, monkeypatch=monkeypatch)
        np.testing.assert_array_equal(compiled.valid, reference.valid)
        np.testing.assert_array_equal(compiled.repaired, reference.repaired)
        _assert_close(reference.cost, compiled.cost)
        outcomes.append(reference)
    changed = (outcomes[0].valid != outcomes[1].valid) | (
        outcomes[0].repaired != outcomes[1].repaired
    )
    assert np.count_nonzero(changed) > 20


def test_an_individual_that_only_eq41_can_save_is_saved_the_same_way(monkeypatch):
    """A vector whose quintic breaks a bound: eq 41 regenerates it identically in both paths."""
    problem = PlanningProblem(load_scenario(SCENARIOS / "paper_mixed.yaml"))
    x = _population(problem, 5)
    monkeypatch.setattr(kernels, "ENABLED", False)
    reference = problem.evaluate(x)
    saved = np.flatnonzero(reference.valid & (reference.repaired >= 2))
    assert saved.size > 0
    monkeypatch.setattr(kernels, "ENABLED", True)
    one = problem.evaluate(x[saved[:1]])
    assert one.valid[0] and one.repaired[0] == reference.repaired[saved[0]]
    assert one.cost[0] == pytest.approx(reference.cost[saved[0]], rel=RTOL)


def test_draws_and_keys_are_the_numpy_hashes():
    rng = np.random.default_rng(6)
    x = rng.normal(size=(40, 4))
    keys = _individual_keys(x, seed=7)
    for i in range(x.shape[0]):
        assert kernels.individual_key(np.ascontiguousarray(x[i]), 7) == keys[i]
    for j, multiple in ((1, 3), (7, 1), (19, 5)):
        attempts = np.arange(12)
        reference = _draw_multiples(np.repeat(keys[:5], 12), j, np.tile(attempts, 5), multiple)
        compiled = [kernels.draw_multiples(key, j, int(a), multiple) for key in keys[:5]
                    for a in attempts]  # fmt: skip
        np.testing.assert_array_equal(np.array(compiled), reference)
        assert np.abs(reference).max() <= multiple


def test_wrap_is_numpys():
    angles = np.concatenate(
        (
            np.random.default_rng(8).uniform(-20.0, 20.0, 2000),
            [0.0, -0.0, math.pi, -math.pi, 2 * math.pi, 3 * math.pi, -3 * math.pi, 1e-300],
        )
    )
    expected = np.pi - np.mod(np.pi - angles, 2 * np.pi)
    compiled = np.array([kernels._wrap(a) for a in angles])
    np.testing.assert_array_equal(compiled, expected)
    assert np.all((compiled > -math.pi) & (compiled <= math.pi))


def test_dynamics_match_the_numpy_newton_euler(problem):
    rng = np.random.default_rng(9)
    q = rng.uniform(-3.0, 3.0, (500, 6))
    qd = rng.normal(size=(500, 6))
    qdd = rng.normal(scale=3.0, size=(500, 6))
    expected = actuator_torques(problem.robot, q, qd, qdd)
    compiled = kernels.actuator_torques(_kernel_constants(problem), q, qd, qdd)
    np.testing.assert_allclose(compiled, expected, rtol=1e-12, atol=1e-10)
    forces = kernels.generalized_forces(_kernel_constants(problem), q, qd, qdd)
    np.testing.assert_allclose(
        forces, generalized_forces(problem.robot, q, qd, qdd), rtol=1e-12, atol=1e-10
    )


POLYGONS = [
    [(-0.2, -0.45), (1.0, -0.45), (1.0, 0.75), (-0.2, 0.75)],  # the paper obstacle
    [(3.0, 0.0), (5.0, 0.0), (5.0, 2.0), (4.0, 0.8), (3.0, 2.0)],  # concave
    [(0.5, 0.5), (2.0, 1.0), (1.0, 2.0)],  # overlaps the first
    [(-4.0, -4.0), (-3.9, -4.0), (-3.9, -1.0)],  # thin
]


@pytest.mark.parametrize("margin", [0.0, 0.05])
def test_footprint_test_matches_obstacle_set(margin):
    obstacles = ObstacleSet(POLYGONS)
    edges = kernels.obstacle_edges(obstacles.polygons)
    rng = np.random.default_rng(10)
    centers = rng.uniform(-5.0, 6.0, (4000, 2))
    headings = rng.uniform(-4.0, 4.0, 4000)
    # poses exactly touching: axis-aligned footprints with a side on an obstacle edge
    a, b = 0.7 + margin, 0.5 + margin
    touching = np.array([[1.0 + a, 0.0], [-0.2 - a, 0.2], [0.3, -0.45 - b], [4.0, -b]])
    apart = touching + [[1e-9, 0.0], [-1e-9, 0.0], [0.0, -1e-9], [0.0, -1e-9]]
    centers = np.vstack((centers, touching, apart))
    headings = np.concatenate((headings, np.zeros(8)))
    centers = np.vstack((centers, [[np.nan, 0.0]]))
    headings = np.append(headings, 0.0)
    expected = obstacles.collides(centers, headings, 1.4, 1.0, margin=margin)
    compiled = kernels.footprints_collide(centers, headings, 0.7 + margin, 0.5 + margin, edges)
    np.testing.assert_array_equal(compiled, expected)
    assert expected[:4000].any() and not expected[:4000].all()
    assert expected[4000:4004].all() and not expected[4004:4008].any() and expected[-1]
    # a footprint wholly inside the big obstacle touches no edge: containment decides
    inside = kernels.footprints_collide(np.array([[4.0, 0.3]]), np.zeros(1), 0.1, 0.1, edges)
    assert inside[0]


def test_no_obstacles_never_collide():
    edges = kernels.obstacle_edges([])
    centers = np.array([[0.0, 0.0], [np.nan, 1.0]])
    assert not kernels.footprints_collide(centers, np.zeros(2), 0.7, 0.5, edges).any()
    assert not ObstacleSet([]).collides(centers, np.zeros(2), 1.4, 1.0).any()


def test_warm_up_runs():
    kernels.warm_up()


def test_the_core_works_without_numba():
    """With numba unimportable the kernels are plain Python and the problem uses numpy."""
    script = (
        "import sys; sys.modules['numba'] = None\n"
        "import numpy as np\n"
        "from mobman_ros.core import kernels\n"
        "from mobman_ros.core.problem import PlanningProblem\n"
        "from mobman_ros.core.scenario import load_scenario\n"
        "assert not kernels.AVAILABLE and not kernels.ENABLED\n"
        f"problem = PlanningProblem(load_scenario({str(SCENARIOS / 'paper_mixed.yaml')!r}))\n"
        "x = np.zeros((3, 4))\n"
        "e = problem.evaluate(x)\n"
        "from mobman_ros.core.problem import _kernel_constants\n"
        "c = kernels.evaluate_population(_kernel_constants(problem), x)\n"
        "assert np.allclose(c[0], e.cost, rtol=1e-9) and (c[1] == e.valid).all()\n"
        "print('ok')\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
        cwd=Path(__file__).resolve().parents[2],
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"
