"""The bench's CMA-ES (bench/cmaes.py) on synthetic objectives and on the paper problem."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bench.cmaes import reflect, run_cmaes
from mobman_ros.core.errors import SettingsError
from mobman_ros.core.optimizers.base import Evaluation
from mobman_ros.core.optimizers.genetic import GeneticSettings, run_genetic
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import load_scenario

OPTIMUM = np.array([1.3, -2.1, 0.7, 3.2])
SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


class Quadratic:
    """An ill-conditioned quadratic around OPTIMUM on [-5, 5]^4 (axis scales 1 to 100);
    invalid where x0 > 4; torques break where ``torque_breaks(x)``. Records its batches."""

    def __init__(self, optimum=OPTIMUM, torque_breaks=None):
        self.lower, self.upper = np.full(4, -5.0), np.full(4, 5.0)
        self.optimum = np.asarray(optimum, float)
        self.torque_breaks = torque_breaks
        self.batches = []

    def evaluate(self, x):
        self.batches.append(x.copy())
        cost = (((x - self.optimum) * np.array([1.0, 10.0, 3.0, 100.0])) ** 2).sum(axis=1)
        valid = x[:, 0] <= 4.0
        torque_ok = np.ones(len(x), bool)
        if self.torque_breaks is not None:
            torque_ok = ~self.torque_breaks(x)
        return Evaluation(np.where(valid, cost, np.nan), valid, torque_ok)


def test_reflect_folds_the_line_onto_the_unit_interval():
    z = np.array([-2.25, -1.0, -0.25, 0.0, 0.3, 1.0, 1.25, 2.0, 2.5, 3.75])
    np.testing.assert_allclose(reflect(z), [0.25, 1.0, 0.25, 0.0, 0.3, 1.0, 0.75, 0.0, 0.5, 0.25])


def test_budget_bounds_and_history():
    objective = Quadratic()
    seen = []
    result = run_cmaes(objective, evaluations=1000, seed=1, on_generation=seen.append)
    assert result.evaluations == 1000 and not result.cancelled
    every = np.concatenate(objective.batches)
    assert len(every) == 1000
    assert np.all(every >= -5.0) and np.all(every <= 5.0)
    assert seen == result.history and result.history[-1].evaluations == 1000
    steps = np.diff([0] + [h.evaluations for h in result.history])
    assert np.all(steps[:-1] >= 50)  # one record per >= record_every evaluations
    assert len(objective.batches[0]) == 100  # the first run scouts 100 uniform samples


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_converges_on_an_ill_conditioned_quadratic(seed):
    result = run_cmaes(Quadratic(), evaluations=2000, seed=seed)
    # the GA's 10-bit grid cannot get below about 0.5 here (step 0.0098 times 100 on x3)
    assert result.best.cost < 1e-6
    np.testing.assert_allclose(result.best.x, OPTIMUM, atol=1e-3)
    ga = run_genetic(Quadratic(), GeneticSettings(seed=seed))
    assert result.best.cost < ga.best.cost


def test_optimum_on_the_bound_is_reached():
    result = run_cmaes(Quadratic(optimum=[-5.0, 1.0, 5.0, 0.0]), evaluations=2000, seed=3)
    np.testing.assert_allclose(result.best.x, [-5.0, 1.0, 5.0, 0.0], atol=1e-3)


def test_prefers_torque_abiding_and_is_reproducible():
    def breaks(x):
        return x[:, 0] < 1.0  # the optimum (x0 = 1.3) is abiding, its left side is not

    a = run_cmaes(Quadratic(optimum=[0.5, 0, 0, 0], torque_breaks=breaks), seed=5)
    assert a.best.torque_ok and a.best.x[0] >= 1.0
    b = run_cmaes(Quadratic(optimum=[0.5, 0, 0, 0], torque_breaks=breaks), seed=5)
    np.testing.assert_array_equal(a.best.x, b.best.x)
    c = run_cmaes(Quadratic(optimum=[0.5, 0, 0, 0], torque_breaks=breaks), seed=6)
    assert not np.array_equal(a.best.x, c.best.x)


def test_cancel_and_nothing_valid():
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 3

    result = run_cmaes(Quadratic(), should_stop=stop)
    assert result.cancelled and result.evaluations == 100 + 2 * 8

    class NothingValid:
        lower, upper = np.zeros(2), np.ones(2)

        def evaluate(self, x):
            n = len(x)
            return Evaluation(np.full(n, np.inf), np.zeros(n, bool), np.ones(n, bool))

    empty = run_cmaes(NothingValid(), evaluations=300)
    assert empty.best is None and empty.evaluations == 300


def test_refuses_bad_settings():
    for kwargs in ({"evaluations": 0}, {"population": 1}, {"sigma": 0.0}, {"scout": 0}):
        with pytest.raises(SettingsError):
            run_cmaes(Quadratic(), **kwargs)


def test_beats_the_paper_ga_on_the_mixed_scenario():
    """Equal budget (2,000), three seeds each: a lower median best cost (bench row 4)."""
    problem = PlanningProblem(load_scenario(SCENARIOS / "paper_mixed.yaml"))
    cmaes = [run_cmaes(problem, seed=s).best.cost for s in range(3)]
    ga = [run_genetic(problem, GeneticSettings(seed=s)).best.cost for s in range(3)]
    assert np.median(cmaes) < np.median(ga)
