"""The general method's search (core/optimizers/cmaes.py): ranking, seeds, budget, repeatability."""

from __future__ import annotations

import numpy as np
import pytest

from mobman_ros.core.optimizers.base import Evaluation
from mobman_ros.core.optimizers.cmaes import (
    LOCAL_SIGMA,
    POPULATION,
    SIGMA,
    feasibility_keys,
    run_generations,
    run_local_cmaes,
    run_seeded_cmaes,
)
from mobman_ros.core.optimizers.genetic import GeneticSettings


class Ring:
    """Cost |x - optimum|^2 on [-5, 5]^3; feasible only where |x| >= 3 (violation 3 - |x|),
    so a search must leave an infeasible centre. Records its batches."""

    def __init__(self, optimum=(3.5, 0.0, 0.0)):
        self.lower, self.upper = np.full(3, -5.0), np.full(3, 5.0)
        self.optimum = np.asarray(optimum, float)
        self.batches = []

    def evaluate(self, x):
        self.batches.append(x.copy())
        radius = np.linalg.norm(x, axis=1)
        valid = radius >= 3.0
        cost = np.where(valid, ((x - self.optimum) ** 2).sum(axis=1), np.inf)
        violation = np.where(valid, 0.0, 3.0 - radius)
        return Evaluation(cost, valid, valid.copy(), violation=violation)


def test_keys_rank_feasible_by_cost_then_infeasible_by_violation():
    evaluation = Evaluation(
        cost=np.array([np.inf, 5.0, np.inf, 2.0, np.inf]),
        valid=np.array([False, True, False, True, False]),
        torque_ok=np.array([False, True, False, True, False]),
        violation=np.array([3.0, 0.0, 0.5, 0.0, np.nan]),
    )
    np.testing.assert_array_equal(feasibility_keys(evaluation), [3, 1, 2, 0, 4])


def test_budget_bounds_and_history():
    objective = Ring()
    seen = []
    settings = GeneticSettings(population_size=10, generations=30, seed=2)
    result = run_seeded_cmaes(objective, settings, on_generation=seen.append)
    every = np.concatenate(objective.batches)
    assert result.evaluations == len(every) == 300 and not result.cancelled
    assert np.all(every >= -5.0) and np.all(every <= 5.0)
    assert seen == result.history and result.history[-1].evaluations == 300
    assert len(objective.batches[0]) == POPULATION


def test_the_history_counts_generations_as_the_ga():
    result = run_seeded_cmaes(Ring(), GeneticSettings(population_size=50, generations=40))
    assert result.evaluations == 2000 and len(result.history) == 40
    assert [h.evaluations for h in result.history][:2] == [72, 120]  # batches of 24


def test_the_first_run_starts_at_the_first_seed():
    objective = Ring()
    seed = np.array([-4.0, 2.0, 1.0])
    run_seeded_cmaes(objective, GeneticSettings(generations=2), initial=seed[None])
    first = objective.batches[0]
    # samples of N(seed, (SIGMA * 10)^2) in box units folded into the box
    assert np.linalg.norm(first.mean(axis=0) - seed) < 3 * SIGMA * 10 / np.sqrt(POPULATION) * 2


@pytest.mark.parametrize("seed", [0, 1])
def test_leaves_an_infeasible_start_and_finds_the_optimum(seed):
    result = run_seeded_cmaes(
        Ring(), GeneticSettings(seed=seed), initial=np.zeros((1, 3))
    )  # the seed is infeasible: only its violation leads out
    assert result.best is not None  # feasible, near the optimum on the ring's outside
    np.testing.assert_allclose(result.best.x, [3.5, 0.0, 0.0], atol=0.1)


def test_runs_restart_after_their_generations():
    objective = Ring()
    settings = GeneticSettings(population_size=10, generations=100)
    run_seeded_cmaes(objective, settings, initial=np.array([[4.0, 0, 0], [-4.0, 0, 0]]))
    length = run_generations(3) * POPULATION
    starts = [objective.batches[k].mean(axis=0) for k in (0, length // POPULATION)]
    assert starts[0][0] > 1.0 and starts[1][0] < -1.0  # the second run starts at seed 2


def test_reproducible_by_seed_and_cancellable():
    a = run_seeded_cmaes(Ring(), GeneticSettings(seed=4), initial=np.ones((2, 3)))
    b = run_seeded_cmaes(Ring(), GeneticSettings(seed=4), initial=np.ones((2, 3)))
    np.testing.assert_array_equal(a.best.x, b.best.x)
    calls = []
    stopped = run_seeded_cmaes(Ring(), should_stop=lambda: calls.append(1) or len(calls) > 3)
    assert stopped.cancelled and stopped.evaluations == 3 * POPULATION


def test_a_local_run_starts_at_its_seed_with_the_small_step_and_spends_the_budget():
    objective = Ring()
    seed = np.array([2.0, 2.0, 0.0])  # infeasible (|x| < 3), near the ring
    settings = GeneticSettings(population_size=10, generations=30, seed=1)
    result = run_local_cmaes(objective, settings, initial=seed[None])
    first = objective.batches[0]
    assert len(first) == POPULATION
    # N(seed, (LOCAL_SIGMA * 10)^2) per coordinate: the spread is the small step's
    assert np.std(first - seed) < 2 * LOCAL_SIGMA * 10
    assert result.evaluations == 300 and result.history[-1].evaluations == 300
    assert result.best is not None  # led out of the infeasible centre by the violation
    again = run_local_cmaes(Ring(), settings, initial=seed[None])
    np.testing.assert_array_equal(result.best.x, again.best.x)


def test_a_local_run_restarts_from_its_best_sample_when_it_converges():
    objective = Ring()
    settings = GeneticSettings(population_size=24, generations=200, seed=0)
    result = run_local_cmaes(objective, settings, initial=np.array([[4.0, 0.5, 0.0]]))
    assert result.evaluations == 24 * 200  # runs on after converging, from its best
    np.testing.assert_allclose(result.best.x, [3.5, 0.0, 0.0], atol=1e-3)
