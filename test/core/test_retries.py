"""The general method's retries: a search left without a feasible motion is searched again.

The scene: the paper's mixed path with a 0.3 m box on the platform's neutral path (the
three seeds all put the footprint on it), and a GA budget of 3 x 1, so the first search
evaluates the seeds only and finds nothing. A retry over a richer genome (6 shape bumps)
with a larger budget finds a motion around the box; that plan must be publishable, and a
fresh problem (3 bumps) must resample it exactly.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mobman_ros.core.failures import FailureKind
from mobman_ros.core.planner import RETRIES, Retry, plan_scenario, publication_problems
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import load_scenario
from support.scenes import box_on_the_neutral_path

RICH = (Retry("genetic", shape_terms=6, budget=400, seed_offset=1),)


@pytest.fixture(scope="module")
def boxed():
    """The scenario whose seeds all collide (module docstring)."""
    scenario = load_scenario("config/scenarios/paper_mixed.yaml").with_changes(method="general")
    box = box_on_the_neutral_path(scenario)
    ga = dataclasses.replace(scenario.ga, population_size=3, generations=1)
    return scenario.with_changes(obstacles=(box,), ga=ga)


def test_the_first_search_alone_finds_nothing_in_the_boxed_scene(boxed):
    problem = PlanningProblem(boxed)
    assert not problem.general.rollout(problem.general.initial_guesses()).valid.any()
    result = plan_scenario(boxed, problem=problem, retries=())
    assert result.plan is None
    assert result.failure.kind is FailureKind.NO_FEASIBLE_MOTION
    assert result.message.startswith("no feasible motion found in 3 evaluations")
    assert "searched again" not in result.message


def test_a_retry_over_a_richer_genome_plans_a_publishable_motion(boxed):
    problem = PlanningProblem(boxed)
    result = plan_scenario(boxed, problem=problem, retries=RICH)
    assert result.plan is not None, result.message
    assert result.optimizer.evaluations > 3  # the retry's search, not the first
    genes = np.asarray(result.plan.metrics["parameters"])
    assert genes.size == 3 + 2 * 6
    assert publication_problems(problem, result.plan) == []
    # what is optimised is what is published: the retry's best is the plan
    assert result.plan.metrics["cost"] == pytest.approx(problem.evaluate(genes).cost[0], rel=1e-12)


def test_a_fresh_problem_resamples_a_retry_plan_exactly(boxed):
    plan = plan_scenario(boxed, retries=RICH).plan
    fresh = PlanningProblem(boxed)  # the default genome: 3 bumps
    assert fresh.general.terms == 3
    motion = fresh.sample(np.asarray(plan.metrics["parameters"]), plan.t)
    np.testing.assert_array_equal(motion.q, plan.q)
    np.testing.assert_array_equal(motion.qdd, plan.qdd)
    assert publication_problems(fresh, plan) == []


def test_unlucky_retries_say_what_they_searched(boxed):
    tiny = (Retry(None, shape_terms=3, budget=1, seed_offset=0),)  # 3 more seeds-only tries
    result = plan_scenario(boxed, retries=tiny)
    assert result.plan is None
    assert result.failure.kind is FailureKind.NO_FEASIBLE_MOTION
    assert "searched again without one (cmaes over 3 shape terms" in result.message


def test_a_stop_before_the_retries_returns_the_first_failure_as_cancelled(boxed):
    generations = []
    result = plan_scenario(
        boxed,
        retries=RICH,
        on_generation=generations.append,
        should_stop=lambda: len(generations) >= 1,  # true once the first search has run
    )
    assert result.plan is None
    assert result.failure.kind is FailureKind.CANCELLED
    assert result.message.startswith("no feasible motion found in 3 evaluations")
    assert "cut short" in result.message


def test_the_default_retries_search_otherwise_then_richer():
    assert RETRIES[0].optimizer is None and RETRIES[0].shape_terms == 3
    assert RETRIES[-1].shape_terms > RETRIES[0].shape_terms
    assert RETRIES[-1].budget > 1
