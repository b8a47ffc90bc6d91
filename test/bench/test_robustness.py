"""Requests of the robustness generator (bench/robustness.py, seed 9) kept as fixed examples.

Request 111 (at rest, 4 waypoints, 2 obstacles) fails with an empty search by the general
method's first search, the paper's binary GA (README, Benchmarks, row 6), which does not
refine the motions near its seeds; CMA-ES from the seeds plans it, and so does the planner's
default, whose first retry is that search. Request 291's
neutral seed runs the footprint onto an obstacle, which the failure message must say (it
used to blame "the platform cannot follow along its heading"). Request 89 (a handover
among 3 obstacles) is one that no search from the seeds plans: the closest motion runs the
footprint 0.31 m into an obstacle; the retry that refines that motion over 9 shape bumps
(``planner.LOCAL``) plans it.
"""

from __future__ import annotations

import numpy as np

from bench import robustness
from mobman_ros.core.planner import LOCAL, RETRIES, plan_scenario, publication_problems
from mobman_ros.core.problem import PlanningProblem


def test_a_request_the_ga_could_not_plan_is_planned_by_cmaes():
    request = robustness.request(111)
    assert request.index == 111 and request.kind == "rest" and request.obstacles == 2
    problem = PlanningProblem(request.scenario)
    result = plan_scenario(request.scenario, problem=problem, optimizer="cmaes")
    assert result.feasible, result.message
    assert publication_problems(problem, result.plan) == []


def test_the_planners_retries_plan_a_request_its_first_search_may_leave_empty():
    request = robustness.request(111)
    problem = PlanningProblem(request.scenario)
    result = plan_scenario(request.scenario, problem=problem)  # default retries
    assert result.feasible, result.message
    assert publication_problems(problem, result.plan) == []


def test_a_request_no_search_from_the_seeds_plans_is_planned_by_refining_the_closest():
    request = robustness.request(89)
    assert request.kind == "motion" and request.obstacles == 3
    seeded = [retry for retry in RETRIES if retry.optimizer != LOCAL]
    alone = plan_scenario(request.scenario, retries=tuple(seeded))
    assert alone.plan is None and "into an obstacle" in alone.message
    problem = PlanningProblem(request.scenario)
    result = plan_scenario(request.scenario, problem=problem)  # default retries
    assert result.feasible, result.message
    assert result.searches == len(seeded) + 2  # the first search, the seeded, one local
    genes = np.asarray(result.plan.metrics["parameters"])
    assert genes.size == 3 + 2 * RETRIES[len(seeded)].shape_terms
    assert publication_problems(problem, result.plan) == []
    assert publication_problems(PlanningProblem(request.scenario), result.plan) == []


def test_a_motion_into_an_obstacle_is_explained_as_one():
    problem = PlanningProblem(robustness.request(291).scenario)
    general = problem.general
    seed = general.initial_guesses()[:1]
    assert not general.rollout(seed).valid[0]
    reasons = general.explain(seed[0])
    assert any("into an obstacle" in reason for reason in reasons), reasons
    assert not any("cannot follow" in reason for reason in reasons)


def test_one_request_is_the_same_as_in_the_whole_draw():
    whole = robustness.requests(3)
    for index in range(3):
        one = robustness.request(index)
        assert one.kind == whole[index].kind
        a, b = one.scenario.to_dict(), whole[index].scenario.to_dict()
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_equal(a[key], b[key])


def test_a_joined_timed_path_is_published_as_searched_with_its_join_end_on_a_sample():
    """Requests 116, 138 and 167 join a timed path whose jerk at its first stamp is 100 to
    260 m/s^3, so the joined path's jerk steps at the join's end. While that end fell inside
    a sample interval the publication check rejected each search's best there (the samples
    did not resolve the kink, and central differences straddled it); now the join's end is
    a published sample and the search's best is the plan."""
    for index in (116, 138, 167):
        scenario = robustness.request(index).scenario
        steps = scenario.join_duration / scenario.output_dt
        assert scenario.join_duration > 0.0 and abs(steps - round(steps)) < 1e-9
        problem = PlanningProblem(scenario)
        result = plan_scenario(scenario, problem=problem, retries=())
        assert result.feasible and result.rejected == 0, (index, result.message)
        assert np.min(np.abs(result.plan.t - scenario.join_duration)) < 1e-9
        assert publication_problems(problem, result.plan) == []
