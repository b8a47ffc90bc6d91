"""Plan a scenario: optimizer over the problem, then a finely sampled, checked plan.

Method "paper": the optimizer ranks individuals on the via-points (the paper's method).
Method "general": it ranks them on the published sample grid with every publication gate
scored inside the search (:mod:`mobman_ros.core.general`), so the sampled plan is the
optimised motion and its cost the optimiser's. Either way the best candidates are then
sampled every ``output_dt`` and checked against every MODEL.md invariant; the first that
passes becomes the plan, so a published plan is always valid.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mobman_ros.core.invariants import plan_violations
from mobman_ros.core.kinematics import manipulability
from mobman_ros.core.optimizers import OPTIMIZERS
from mobman_ros.core.optimizers.base import Candidate, GenerationRecord, OptimizerResult
from mobman_ros.core.plan import Plan
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import Scenario
from mobman_ros.core.trajectories import sample_times


@dataclass
class PlanResult:
    """Outcome of one planning request.

    plan: the checked plan, or None when no candidate passed (``message`` says why);
    wall_time_s: optimizer plus sampling time; rejected: how many of the optimizer's
    candidates the publication check rejected before the published one (0: its best was
    published).
    """

    plan: Plan | None
    message: str
    optimizer: OptimizerResult
    wall_time_s: float
    rejected: int = 0

    @property
    def feasible(self) -> bool:
        return self.plan is not None


def build_plan(
    problem: PlanningProblem, candidate: Candidate, history: list[GenerationRecord]
) -> Plan:
    """Sample one candidate every ``output_dt`` into a plan with its via-point metrics."""
    scenario = problem.scenario
    times = sample_times(scenario.duration, scenario.output_dt)
    motion = problem.sample(candidate.x, times)
    figures = problem.evaluate(candidate.x[None, :])
    metrics = {
        "total_torque": float(figures.total_torque[0]),
        "manipulability_sum": float(figures.manipulability_sum[0]),
        "cost": float(figures.cost[0]),
        "eps": scenario.eps,
        "lam": scenario.lam,
        "feasible": bool(figures.valid[0] and np.all(motion.valid)),
        "torque_within_limits": bool(figures.torque_ok[0]),
        "regenerated_via_points": int(figures.repaired[0]),
        "parameters": candidate.x.tolist(),
        "max_manipulability": problem.max_manipulability,
    }
    return Plan(
        t=times,
        q=motion.q,
        qd=motion.qd,
        qdd=motion.qdd,
        tau=motion.tau,
        ee_ref=motion.ee,
        manipulability=manipulability(problem.robot, motion.q),
        metrics=metrics,
        history=[
            {
                "generation": r.generation,
                "best_cost": r.best_cost,
                "mean_cost": r.mean_cost,
                "best_so_far": r.best_so_far,
                "evaluations": r.evaluations,
            }
            for r in history
        ],
        robot=problem.robot.to_dict(),
        obstacles=[p.tolist() for p in scenario.obstacles],
        ga=scenario.ga.to_dict(),
        scenario=scenario.to_dict(),
    )


def publication_problems(problem: PlanningProblem, plan: Plan) -> list[str]:
    """Why a sampled plan may not be published: every broken MODEL.md invariant, or a sample
    that fails the problem's feasibility checks; empty when it may be published."""
    problems = plan_violations(
        plan,
        problem.robot,
        problem.q0,
        problem.obstacles,
        np.asarray(problem.scenario.start_ee_velocity),
    )
    if not plan.metrics["feasible"] and not problems:
        problems.append("a sample fails the feasibility checks")
    return problems


# Candidates the optimizer keeps for the sampled checks, and how many of them are tried.
CANDIDATES_KEPT = 60
CANDIDATES_TRIED = 25


def checking_order(problem: PlanningProblem, candidates: list[Candidate]) -> list[Candidate]:
    """The best candidate first, then the others with no eq-41 regeneration, then the rest.

    Regenerated via-points make the encoded joints wiggle at the via-point spacing, which
    the sampled checks (derivatives at ``output_dt``) nearly always reject, so candidates
    without regeneration are tried before costlier checks are spent on them.
    """
    if len(candidates) <= 1:
        return candidates
    if problem.general is not None:  # no regenerations: best first, in cost order
        return candidates[:CANDIDATES_TRIED]
    repaired = problem.evaluate(np.array([c.x for c in candidates])).repaired
    rest = sorted(range(1, len(candidates)), key=lambda i: (repaired[i] > 0, i))
    return [candidates[i] for i in [0, *rest][:CANDIDATES_TRIED]]


def plan_scenario(
    scenario: Scenario,
    *,
    optimizer: str = "genetic",
    on_generation: Callable[[GenerationRecord], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    problem: PlanningProblem | None = None,
) -> PlanResult:
    """Optimise, sample and check; raises the core's input errors for unplannable input."""
    started = time.perf_counter()
    problem = problem or PlanningProblem(scenario)
    run = OPTIMIZERS[optimizer]
    hooks = {"on_generation": on_generation, "should_stop": should_stop, "keep": CANDIDATES_KEPT}
    if optimizer == "genetic":
        if problem.general is not None:
            hooks["initial"] = problem.general.initial_guesses()
        result = run(problem, scenario.ga, **hooks)
    else:
        result = run(problem, seed=scenario.ga.seed, **hooks)
    if result.cancelled:
        return PlanResult(None, "cancelled", result, time.perf_counter() - started)
    reasons: list[str] = []
    for candidate in checking_order(problem, result.candidates):
        plan = build_plan(problem, candidate, result.history)
        problems = publication_problems(problem, plan)
        if not problems:
            return PlanResult(
                plan, "ok", result, time.perf_counter() - started, rejected=len(reasons)
            )
        reasons.append("; ".join(problems))
    if not result.candidates:
        message = (
            f"no feasible motion found in {result.evaluations} evaluations: every individual "
            "broke a joint bound, needed a sideways step or collided"
        )
        violation, closest = problem.closest
        if problem.general is not None and closest is not None:
            message = (
                f"no feasible motion found in {result.evaluations} evaluations; the closest "
                "one breaks: " + "; ".join(problem.general.explain(closest))
            )
    else:
        message = f"no candidate passed the sampled checks (first: {reasons[0]})"
    return PlanResult(None, message, result, time.perf_counter() - started, rejected=len(reasons))
