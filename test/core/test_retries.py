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

from mobman_ros.core import planner
from mobman_ros.core.failures import FailureKind
from mobman_ros.core.planner import (
    CLOSEST,
    FIRST,
    LOCAL,
    RETRIES,
    Retry,
    plan_scenario,
    publication_problems,
)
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


def test_the_default_retries_search_otherwise_then_richer_then_refine_the_closest():
    other, richer, *local = RETRIES
    assert other.optimizer is None and other.shape_terms == 3
    assert richer.shape_terms > other.shape_terms and richer.budget > 1
    assert local and all(retry.optimizer == LOCAL for retry in local)
    assert len({retry.seed_offset for retry in RETRIES}) == len(RETRIES)
    # the global closest is refined first; the first search's own closest last
    assert [retry.start for retry in local] == [CLOSEST] * (len(local) - 1) + [FIRST]


def test_a_first_start_refines_the_first_searchs_closest_not_a_later_closer_one(boxed, monkeypatch):
    problem = PlanningProblem(boxed)
    plan_scenario(boxed, problem=problem, retries=())
    first_violation, first_closest = problem.closest
    starts = []
    search = planner._search

    def recording(problem, scenario, optimizer, hooks, initial=None):
        if optimizer == LOCAL:
            starts.append((problem.general.terms, initial[0].copy()))
        return search(problem, scenario, optimizer, hooks, initial)

    monkeypatch.setattr(planner, "_search", recording)
    retries = (
        Retry("genetic", shape_terms=3, budget=30, seed_offset=1),  # comes closer
        Retry(LOCAL, shape_terms=3, budget=1, seed_offset=2),
        Retry(LOCAL, shape_terms=3, budget=1, seed_offset=3, start=FIRST),
    )
    fresh = PlanningProblem(boxed)
    plan_scenario(boxed, problem=fresh, retries=retries)
    (_, closest_start), (terms, first_start) = starts
    assert terms == 3
    # the same genome: the fit is the motion itself
    np.testing.assert_allclose(first_start, first_closest, atol=1e-12)
    assert not np.allclose(closest_start, first_closest)


def test_a_genome_fitted_to_its_own_genes_is_those_genes(boxed):
    problem = PlanningProblem(boxed)
    general = problem.general
    genes = general.initial_guesses()[1].copy()
    genes[2 : 2 + 2 * general.terms] = [0.4, -0.7, 0.2, 0.1, -0.3, 0.5]
    np.testing.assert_allclose(general.fitted(genes, general), genes, atol=1e-12)


def test_a_richer_genome_fitted_to_a_motion_follows_its_heading(boxed):
    problem = PlanningProblem(boxed)
    three = problem.general
    genes = three.initial_guesses()[0].copy()
    genes[2:5] = [0.4, -0.7, 0.2]
    problem.set_shape_terms(9)
    nine = problem.general
    fitted = nine.fitted(genes, three)
    assert fitted.size == 3 + 2 * 9
    np.testing.assert_array_equal(fitted[[0, 1, -1]], genes[[0, 1, -1]])
    neutral = three.encoded(three.initial_guesses()[:1], fine=True)[0][0][0]
    heading_3 = three.encoded(genes[None], fine=True)[0][0][0]
    heading_9 = nine.encoded(fitted[None], fine=True)[0][0][0]
    # the narrower bumps ripple about the wider ones (0.29 rad at most here, 0.34 of the
    # neutral heading's rms distance), but the fit is the motion's, not the neutral one
    rms = lambda a: float(np.sqrt(np.mean(a**2)))  # noqa: E731
    assert rms(heading_9 - heading_3) < 0.4 * rms(neutral - heading_3)
