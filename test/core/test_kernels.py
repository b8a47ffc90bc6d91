"""The compiled kernels against the numpy reference they replace.

Every kernel mirrors a numpy function of the core operation for operation, so the two
backends (``PlanningProblem(..., backend="numpy")`` and ``backend="compiled"``) must agree
to rounding: the same flags (valid, torque_ok, number of eq-41 regenerations),
costs to 1e-9 relative. The populations below are drawn inside the search box and also
three times wider, so that many via-points need eq 41 and many individuals fail, and the
obstacle scenario makes footprints collide.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mobman_ros.core import backends, kernels
from mobman_ros.core.dynamics import _chain, actuator_torques, generalized_forces
from mobman_ros.core.errors import SettingsError
from mobman_ros.core.geometry import ObstacleSet
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import load_scenario
from mobman_ros.core.via_pass import draw_multiples, individual_keys

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"
PAPER = ("paper_torque", "paper_manipulability", "paper_mixed", "paper_obstacle")
RTOL = 1e-9


@pytest.fixture(scope="module", params=PAPER)
def problems(request):
    """The same paper scenario on the numpy and on the compiled backend."""
    scenario = load_scenario(SCENARIOS / f"{request.param}.yaml")
    return tuple(PlanningProblem(scenario, backend=name) for name in ("numpy", "compiled"))


@pytest.fixture(scope="module")
def problem(problems):
    return problems[1]


def _population(problem: PlanningProblem, seed: int) -> np.ndarray:
    """200 vectors in the search box, 200 in a box three times wider (many regenerations)."""
    rng = np.random.default_rng(seed)
    span = problem.upper - problem.lower
    inside = problem.lower + span * rng.random((200, 4))
    wide = problem.lower - span + 3 * span * rng.random((200, 4))
    return np.vstack((inside, wide))


def _both(problems: tuple[PlanningProblem, PlanningProblem], method: str, *args):
    """(numpy result, kernel result) of ``problem.method(*args)`` on the two backends."""
    assert [p.backend.name for p in problems] == ["numpy", "compiled"]
    return tuple(getattr(p, method)(*args) for p in problems)


def _pair(scenario) -> tuple[PlanningProblem, PlanningProblem]:
    return tuple(PlanningProblem(scenario, backend=name) for name in ("numpy", "compiled"))


def _assert_close(reference: np.ndarray, compiled: np.ndarray) -> None:
    """Same non-finite entries, finite ones equal to RTOL relative."""
    reference, compiled = np.asarray(reference), np.asarray(compiled)
    assert reference.shape == compiled.shape
    np.testing.assert_array_equal(np.isfinite(reference), np.isfinite(compiled))
    finite = np.isfinite(reference)
    np.testing.assert_allclose(compiled[finite], reference[finite], rtol=RTOL, atol=0.0)


@pytest.mark.parametrize("seed", [0, 1])
def test_evaluate_matches_the_numpy_path(problems, seed):
    x = _population(problems[0], seed)
    reference, compiled = _both(problems, "evaluate", x)
    # the populations exercise what the kernel must reproduce
    assert reference.valid.any() and not reference.valid.all()
    assert np.count_nonzero(reference.regenerated) > 20
    assert reference.torque_ok.any() and (reference.valid & ~reference.torque_ok).any()
    np.testing.assert_array_equal(compiled.valid, reference.valid)
    np.testing.assert_array_equal(compiled.torque_ok, reference.torque_ok)
    np.testing.assert_array_equal(compiled.regenerated, reference.regenerated)
    for name in ("cost", "total_torque", "manipulability_sum"):
        _assert_close(getattr(reference, name), getattr(compiled, name))


def test_via_rollout_matches_the_numpy_path(problems):
    x = _population(problems[0], 2)
    reference, compiled = (p.backend.via_rollout(p, x) for p in problems)
    for ref, out in zip(reference, compiled, strict=True):
        assert ref.shape == out.shape and ref.dtype == out.dtype
    np.testing.assert_allclose(compiled[0], reference[0], rtol=RTOL, atol=1e-12)
    np.testing.assert_allclose(compiled[1], reference[1], rtol=RTOL, atol=1e-12)
    np.testing.assert_allclose(compiled[2], reference[2], rtol=RTOL, atol=1e-12)
    np.testing.assert_array_equal(compiled[3], reference[3])
    np.testing.assert_array_equal(compiled[4], reference[4])


def test_sample_matches_the_numpy_path(problems):
    x = _population(problems[0], 3)
    evaluation = problems[0].evaluate(x)
    regenerated = x[np.flatnonzero(evaluation.valid & (evaluation.regenerated > 0))[0]]
    plain = x[np.flatnonzero(evaluation.valid & (evaluation.regenerated == 0))[0]]
    times = np.linspace(0.0, problems[0].scenario.duration, 37)
    for vector in (regenerated, plain):
        reference, compiled = _both(problems, "sample", vector, times)
        for name in ("q", "qd", "qdd", "tau"):
            np.testing.assert_allclose(
                getattr(compiled, name), getattr(reference, name), rtol=RTOL, atol=1e-9
            )
        np.testing.assert_array_equal(compiled.valid, reference.valid)


def test_obstacle_scenario_collisions_change_the_outcome():
    """The obstacle scenario's population collides: removing the obstacle changes its flags,
    and the kernel reproduces both versions."""
    scenario = load_scenario(SCENARIOS / "paper_obstacle.yaml")
    with_obstacle = _pair(scenario)
    without = _pair(scenario.with_changes(obstacles=()))
    x = _population(with_obstacle[0], 4)
    outcomes = []
    for pair in (with_obstacle, without):
        reference, compiled = _both(pair, "evaluate", x)
        np.testing.assert_array_equal(compiled.valid, reference.valid)
        np.testing.assert_array_equal(compiled.regenerated, reference.regenerated)
        _assert_close(reference.cost, compiled.cost)
        outcomes.append(reference)
    changed = (outcomes[0].valid != outcomes[1].valid) | (
        outcomes[0].regenerated != outcomes[1].regenerated
    )
    assert np.count_nonzero(changed) > 20


def test_an_individual_that_only_eq41_can_save_is_saved_the_same_way():
    """A vector whose quintic breaks a bound: eq 41 regenerates it identically in both paths."""
    numpy_problem, problem = _pair(load_scenario(SCENARIOS / "paper_mixed.yaml"))
    x = _population(problem, 5)
    reference = numpy_problem.evaluate(x)
    saved = np.flatnonzero(reference.valid & (reference.regenerated >= 2))
    assert saved.size > 0
    one = problem.evaluate(x[saved[:1]])
    assert one.valid[0] and one.regenerated[0] == reference.regenerated[saved[0]]
    assert one.cost[0] == pytest.approx(reference.cost[saved[0]], rel=RTOL)


def test_draws_and_keys_are_the_numpy_hashes():
    rng = np.random.default_rng(6)
    x = rng.normal(size=(40, 4))
    keys = individual_keys(x, seed=7)
    for i in range(x.shape[0]):
        assert kernels.individual_key(np.ascontiguousarray(x[i]), 7) == keys[i]
    for j, multiple in ((1, 3), (7, 1), (19, 5)):
        attempts = np.arange(12)
        reference = draw_multiples(np.repeat(keys[:5], 12), j, np.tile(attempts, 5), multiple)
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
    compiled = np.array([kernels.wrap(a) for a in angles])
    np.testing.assert_array_equal(compiled, expected)
    assert np.all((compiled > -math.pi) & (compiled <= math.pi))


def test_dynamics_match_the_numpy_newton_euler(problem):
    rng = np.random.default_rng(9)
    q = rng.uniform(-3.0, 3.0, (500, 6))
    qd = rng.normal(size=(500, 6))
    qdd = rng.normal(scale=3.0, size=(500, 6))
    expected = actuator_torques(problem.robot, q, qd, qdd)
    chain = backends.COMPILED.constants(problem).chain
    compiled = kernels.actuator_torques(chain, q, qd, qdd)
    np.testing.assert_allclose(compiled, expected, rtol=1e-12, atol=1e-10)
    forces = kernels.generalized_forces(chain, q, qd, qdd)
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
    """With numba unimportable the kernels are plain Python and problems use numpy."""
    script = (
        "import sys; sys.modules['numba'] = None\n"
        "import numpy as np\n"
        "from mobman_ros.core import kernels\n"
        "from mobman_ros.core.errors import SettingsError\n"
        "from mobman_ros.core.problem import PlanningProblem\n"
        "from mobman_ros.core.scenario import load_scenario\n"
        "assert not kernels.AVAILABLE\n"
        f"scenario = load_scenario({str(SCENARIOS / 'paper_mixed.yaml')!r})\n"
        "problem = PlanningProblem(scenario)\n"
        "assert problem.backend.name == 'numpy'\n"
        "try:\n"
        "    PlanningProblem(scenario, backend='compiled')\n"
        "    raise AssertionError('compiled without numba')\n"
        "except SettingsError as exc:\n"
        "    assert 'numba' in str(exc)\n"
        "x = np.zeros((3, 4))\n"
        "e = problem.evaluate(x)\n"
        "c = kernels.evaluate_population(kernels.constants_for(problem), x)\n"
        "assert np.allclose(c[0], e.cost, rtol=1e-9) and (c[1] == e.valid).all()\n"
        "print('ok')\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
        cwd=Path(__file__).resolve().parents[2],
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


def test_the_problem_chooses_its_backend(monkeypatch):
    scenario = load_scenario(SCENARIOS / "paper_mixed.yaml")
    monkeypatch.delenv(backends.ENVIRONMENT_SWITCH, raising=False)
    assert PlanningProblem(scenario).backend is backends.COMPILED
    assert PlanningProblem(scenario, backend="numpy").backend is backends.NUMPY
    assert PlanningProblem(scenario, backend=backends.NUMPY).backend is backends.NUMPY
    monkeypatch.setenv(backends.ENVIRONMENT_SWITCH, "0")  # the environment's default
    assert PlanningProblem(scenario).backend is backends.NUMPY
    assert PlanningProblem(scenario, backend="compiled").backend is backends.COMPILED
    with pytest.raises(SettingsError, match="auto, numpy, compiled"):
        PlanningProblem(scenario, backend="fast")


def test_the_general_method_runs_on_the_problems_backend():
    """A general problem evaluates and samples through its own backend: the compiled one
    gives the numpy figures, and the numpy one never calls the compiled kernel."""
    scenario = load_scenario(SCENARIOS / "paper_mixed.yaml").with_changes(method="general")
    numpy_problem, problem = _pair(scenario)
    general = numpy_problem.general
    x = np.random.default_rng(11).uniform(general.lower, general.upper, (16, general.lower.size))
    reference, compiled = _both((numpy_problem, problem), "evaluate", x)
    np.testing.assert_array_equal(compiled.valid, reference.valid)
    _assert_close(reference.cost, compiled.cost)
    assert "_kernel_constants" not in numpy_problem.__dict__
    assert "_kernel_arguments" not in general.__dict__
    assert "_kernel_arguments" in problem.general.__dict__


def test_kernel_constants_are_the_dynamics_chain(problem):
    """The kernels' inertial constants are dynamics._chain's, field by field, and the arm's
    lengths and bounds the robot's: one description of the robot."""
    constants = kernels.constants_for(problem)
    chain = _chain(problem.robot)
    assert kernels.Chain._fields == tuple(f.name for f in dataclasses.fields(chain))
    assert constants.chain == tuple(getattr(chain, name) for name in kernels.Chain._fields)
    r = problem.robot
    assert (constants.l4, constants.l5, constants.l6) == (
        r.column_length,
        r.upper_arm_length,
        r.forearm_length,
    )
    np.testing.assert_array_equal(constants.bounds, r.arm_joint_limits)
    np.testing.assert_array_equal(constants.torque_limits, r.torque_limits)


@pytest.mark.skipif(not kernels.AVAILABLE, reason="numba not installed")
def test_kernel_caches_are_stamped_with_every_source(tmp_path):
    """A kernel's cache is fresh only while every file it compiles in is unchanged: the
    stamp covers the package and the modules it imports thresholds and formulas from."""
    from mobman_ros.core.kernels import jit

    names = {path.name for path in jit.SOURCES}
    assert {"paper.py", "state.py", "inverse_kinematics.py", "geometry.py"} <= names
    for kernel in (kernels.evaluate_population, kernels.general_population):
        assert kernel._cache._impl.locator.get_source_stamp() == jit.sources_digest()
    files = [tmp_path / "a.py", tmp_path / "b.py"]
    for path in files:
        path.write_text("X = 1\n")
    before = jit.sources_digest(files)
    files[1].write_text("X = 2\n")
    assert jit.sources_digest(files) != before
