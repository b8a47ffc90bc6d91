"""Plan a scenario: up-front checks, optimizer over the problem, then a checked plan.

Requests that no motion can satisfy are refused before any search (:mod:`feasibility`).
Method "paper": the optimizer ranks individuals on the via-points (the paper's method).
Method "general": it ranks them on the published sample grid with every publication gate
scored inside the search (:mod:`mobman_ros.core.general`), so the sampled plan is the
optimised motion and its cost the optimiser's. Either way the best candidates are then
sampled every ``output_dt`` and checked against every MODEL.md
invariant (derivatives on the problem's own resampling of the motion, hard joint and torque
bounds); the first that passes becomes the plan, so a published plan is always valid. When
none passes, :class:`~mobman_ros.core.failures.Failure` says why in the request's terms
(:mod:`mobman_ros.core.failures`). A general-method search that finds no publishable motion
is followed by :data:`RETRIES`: other searches from the seeds, then local refinements of
the closest motion they found.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from mobman_ros.core.failures import Failure, FailureKind, empty_search, explain
from mobman_ros.core.feasibility import check_request
from mobman_ros.core.general import SHAPE_TERMS
from mobman_ros.core.invariants import Resample, plan_violations
from mobman_ros.core.kinematics import manipulability
from mobman_ros.core.optimizers import OPTIMIZERS
from mobman_ros.core.optimizers.base import Candidate, GenerationRecord, OptimizerResult
from mobman_ros.core.optimizers.cmaes import run_local_cmaes
from mobman_ros.core.plan import Plan
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import Scenario
from mobman_ros.core.trajectories import sample_times


@dataclass
class PlanResult:
    """Outcome of one planning request.

    plan: the checked plan, or None when no candidate passed (``message`` says why, in the
    request's terms, and ``failure`` is the typed reason); wall_time_s: optimizer plus
    sampling time; rejected: how many of the optimizer's candidates the publication check
    rejected before the published one (0: its best was published); searches: how many
    searches ran (more than 1: the general method's retries, :data:`RETRIES`), and
    ``optimizer`` is the last one's result.
    """

    plan: Plan | None
    message: str
    optimizer: OptimizerResult
    wall_time_s: float
    failure: Failure | None = None
    rejected: int = 0
    searches: int = 1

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
        "regenerated_via_points": int(figures.regenerated[0]),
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


def motion_of(problem: PlanningProblem, x: np.ndarray) -> Resample:
    """The motion of parameters ``x``: sample times -> ``q, qd, qdd`` (the problem's sampler)."""

    def resample(times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        motion = problem.sample(x, times)
        return motion.q, motion.qd, motion.qdd

    return resample


def publication_problems(
    problem: PlanningProblem,
    plan: Plan,
    start_rates: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[str]:
    """Why a sampled plan may not be published: every broken MODEL.md invariant, or a sample
    that fails the problem's feasibility checks; empty when it may be published.

    The derivatives are checked on the problem's resampling of the plan's parameters
    (``metrics["parameters"]``); start_rates: ``(qd, qdd)`` of the running plan at a handover.
    """
    problems = plan_violations(
        plan,
        problem.robot,
        problem.q0,
        problem.obstacles,
        np.asarray(problem.scenario.start_ee_velocity),
        resample=motion_of(problem, np.asarray(plan.metrics["parameters"], dtype=float)),
        start_rates=start_rates,
        stop_early=True,
        join_knots=join_knots(problem.scenario),
    )
    if not plan.metrics["feasible"] and not problems:
        problems.append("a sample fails the feasibility checks")
    return problems


def join_knots(scenario: Scenario) -> tuple[float, ...]:
    """Where the scenario's path is continuous only to its acceleration: the end of the
    general method's join (its jerk steps there), s; none without a join."""
    return (scenario.join_duration,) if scenario.join_duration > 0.0 else ()


# Candidates the optimizer keeps for the sampled checks, and how many of them are tried.
CANDIDATES_KEPT = 60
CANDIDATES_TRIED = 25


def checking_order(problem: PlanningProblem, candidates: list[Candidate]) -> list[Candidate]:
    """The best candidate first, then the others with no eq-41 regeneration, then the rest.

    Regenerated via-points make the encoded joints wiggle at the via-point spacing, which
    the resolution check (the samples must resolve the motion) mostly rejects, so candidates
    without regeneration are tried before costlier checks are spent on them.
    """
    if len(candidates) <= 1:
        return candidates
    if problem.general is not None:  # no regenerations: best first, in cost order
        return candidates[:CANDIDATES_TRIED]
    regenerated = problem.evaluate(np.array([c.x for c in candidates])).regenerated
    rest = sorted(range(1, len(candidates)), key=lambda i: (regenerated[i] > 0, i))
    return [candidates[i] for i in [0, *rest][:CANDIDATES_TRIED]]


# The search each method runs unless the caller names one: the paper's GA for both. The
# general method may also search by CMA-ES from its seeds ("cmaes", optimizers/cmaes.py:
# cheaper plans, but a start moved by rounding gives another plan; README, Benchmarks 6b).
METHOD_OPTIMIZERS = {"paper": "genetic", "general": "genetic"}


# The optimizer name of a retry that refines the closest motion the earlier searches found
# (fitted to the retry's genome) by a CMA-ES run with a small step (optimizers/cmaes.py,
# run_local_cmaes); it is not a key of OPTIMIZERS (it needs that motion).
LOCAL = "local cmaes"

# The motions a LOCAL retry may refine: the least-violating motion of all earlier searches,
# or the first search's own closest (another basin when a later search came closer).
CLOSEST = "closest"
FIRST = "first"


@dataclass(frozen=True)
class Retry:
    """A further search of the general method after one that found no feasible motion.

    optimizer: a key of OPTIMIZERS, None for the other of the GA and CMA-ES than the
    first search's, or :data:`LOCAL`; shape_terms: bumps per encoded joint of its genome;
    budget: its evaluations in multiples of ``scenario.ga``'s; seed_offset: added to
    ``ga.seed``; start (LOCAL only): the motion it refines, :data:`CLOSEST` (the
    least-violating of every earlier search) or :data:`FIRST` (the first search's).
    """

    optimizer: str | None
    shape_terms: int
    budget: int
    seed_offset: int
    start: str = CLOSEST


# The general method's retries, in order, while no search has found a feasible motion: the
# other search from the same seeds, then a GA over a genome with twice the shape bumps and
# twice the budget (README, Benchmarks 6c: about 4 in 10 of the requests the first search
# leaves empty, on two generator seeds; searches from the seeds at 8,000 to 20,000
# evaluations planned none of the rest); then three local refinements (LOCAL) of the
# least-violating motion any earlier search found, fitted to 9, 6 and 3 bumps, 4,000
# evaluations each. The closest motions of the requests the seeded searches leave empty
# run the footprint a few cm to 0.3 m into an obstacle; refining that motion with a small
# step clears it where wider searches did not (Benchmarks 6d): seed 9 293 -> 299 of 300
# (89, 122, 124, 134, 149 and 291; 136 not), seed 10 291 -> 295, every request planned
# before with the same plan. Which requests they plan depends on the local runs' seeds and
# step (CMA-ES is chaotic in its start): of the 16 both seeds left, offsets 2 to 4 planned
# 8, offsets 5 to 7 at steps 0.1 / 0.05 / 0.03 9 / 9 / 10. Last, a local refinement of the
# first search's own closest motion over 6 bumps (FIRST): another basin than the one the
# later searches came closest in. Seed 10's request 142 (first search's closest 72.7, the
# 6-bump GA's 53.2, refined to 3.1 and no further) plans from it at seed offsets 5, 8
# and 9 (0.21 left at 10); the 9-bump refinement of the same start did not (63 to 66).
# Measured: seed 10 295 -> 296 of 300, seeds 9 and 11 unchanged at 299 and 297 (the same
# requests fail: it runs after every other retry found nothing).
RETRIES = (
    Retry(None, SHAPE_TERMS, 1, 0),
    Retry("genetic", 2 * SHAPE_TERMS, 2, 1),
    Retry(LOCAL, 3 * SHAPE_TERMS, 2, 5),
    Retry(LOCAL, 2 * SHAPE_TERMS, 2, 6),
    Retry(LOCAL, SHAPE_TERMS, 2, 7),
    Retry(LOCAL, 2 * SHAPE_TERMS, 2, 8, FIRST),
)


def _search(
    problem: PlanningProblem,
    scenario: Scenario,
    optimizer: str,
    hooks: dict,
    initial: np.ndarray | None = None,
) -> OptimizerResult:
    """One run of ``optimizer`` over the problem with the budget of ``scenario.ga``; the GA
    and CMA-ES start from ``initial`` (M, D), by default the general method's seeds."""
    if optimizer == LOCAL:
        return run_local_cmaes(problem, scenario.ga, initial=initial, **hooks)
    run = OPTIMIZERS[optimizer]
    if optimizer in ("genetic", "cmaes"):
        if problem.general is not None:
            seeds = problem.general.initial_guesses() if initial is None else initial
            hooks = {**hooks, "initial": seeds}
        return run(problem, scenario.ga, **hooks)
    return run(problem, seed=scenario.ga.seed, **hooks)


def _first_publishable(
    problem: PlanningProblem,
    result: OptimizerResult,
    start_rates: tuple[np.ndarray, np.ndarray] | None,
) -> tuple[Plan | None, int, tuple[Plan, list[str]] | None]:
    """The first candidate (in :func:`checking_order`) whose plan may be published, how many
    were rejected before it, and the first rejected plan with its problems (None: none)."""
    first: tuple[Plan, list[str]] | None = None
    rejected = 0
    for candidate in checking_order(problem, result.candidates):
        plan = build_plan(problem, candidate, result.history)
        problems = publication_problems(problem, plan, start_rates)
        if not problems:
            return plan, rejected, first
        first = first or (plan, problems)
        rejected += 1
    return None, rejected, first


def plan_scenario(
    scenario: Scenario,
    *,
    optimizer: str | None = None,
    on_generation: Callable[[GenerationRecord], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    problem: PlanningProblem | None = None,
    start_rates: tuple[np.ndarray, np.ndarray] | None = None,
    retries: tuple[Retry, ...] = RETRIES,
) -> PlanResult:
    """Check up front, optimise, sample and check; raises the core's input errors
    (:mod:`mobman_ros.core.errors`) for unplannable input. optimizer: a key of OPTIMIZERS,
    default the method's own (METHOD_OPTIMIZERS); both GA and CMA-ES spend the budget of
    ``scenario.ga`` (population x generations). start_rates: ``(qd, qdd)`` (6,) each of the
    running plan at a handover, which the plan must start with (checked). retries: the
    general method's further searches when one finds no feasible motion (:data:`RETRIES`;
    ``()`` for none); a stop (``should_stop``) during a retry ends the retries with the
    first search's message and the kind CANCELLED."""
    started = time.perf_counter()
    problem = problem or PlanningProblem(scenario)
    check_request(problem)
    optimizer = optimizer or METHOD_OPTIMIZERS[scenario.method]
    hooks = {"on_generation": on_generation, "should_stop": should_stop, "keep": CANDIDATES_KEPT}
    result = _search(problem, scenario, optimizer, hooks)
    if result.cancelled:
        failure = Failure(FailureKind.CANCELLED)
        return PlanResult(None, "cancelled", result, time.perf_counter() - started, failure)
    plan, rejected, first = _first_publishable(problem, result, start_rates)
    if plan is not None:
        return PlanResult(plan, "ok", result, time.perf_counter() - started, rejected=rejected)
    if first is not None:
        failure, message = explain(problem, *first)
    else:
        failure = Failure(FailureKind.NO_FEASIBLE_MOTION)
        message = empty_search(problem, result.evaluations)
    searches = 1
    if problem.general is not None and retries:
        retried = _retry(problem, scenario, optimizer, hooks, start_rates, retries)
        searches += retried.searches
        if retried.plan is not None:
            elapsed = time.perf_counter() - started
            return PlanResult(
                retried.plan, "ok", retried.result, elapsed, rejected=retried.rejected,
                searches=searches,
            )  # fmt: skip
        message += retried.note
        if retried.cut_short:  # a later deadline may let the retries run their course
            failure = Failure(FailureKind.CANCELLED)
    elapsed = time.perf_counter() - started
    return PlanResult(None, message, result, elapsed, failure, rejected=rejected, searches=searches)


@dataclass
class _Retried:
    """What the retries came to: the plan of the one that found it (else None), with its
    search's result and rejections; how many searches ran; whether a stop cut them short;
    the note they add to the first search's message."""

    plan: Plan | None
    result: OptimizerResult | None
    rejected: int
    searches: int
    cut_short: bool
    note: str


def _retry(
    problem: PlanningProblem,
    scenario: Scenario,
    first_optimizer: str,
    hooks: dict,
    start_rates: tuple[np.ndarray, np.ndarray] | None,
    retries: tuple[Retry, ...],
) -> _Retried:
    """Run ``retries`` in turn until one finds a publishable motion. Leaves the problem's
    genome at the last retry's (a plan's genes say their genome: ``problem.sample`` reads
    any)."""
    searched, cut_short = [], False
    closest = (*problem.closest, problem.general)  # over every genome searched so far
    starts = {FIRST: closest}
    for retry in retries:
        if hooks["should_stop"] is not None and hooks["should_stop"]():
            cut_short = True
            break
        name = retry.optimizer or ("cmaes" if first_optimizer == "genetic" else "genetic")
        if retry.shape_terms != problem.general.terms:
            problem.set_shape_terms(retry.shape_terms)
        initial = None
        if name == LOCAL:
            start = starts.get(retry.start, closest)
            if start[1] is None:
                continue
            initial = problem.general.fitted(start[1], start[2])[None, :]
        ga = scenario.ga
        budget = ga.generations * retry.budget
        ga = replace(ga, seed=ga.seed + retry.seed_offset, generations=budget)
        again = _search(problem, replace(scenario, ga=ga), name, hooks, initial)
        if problem.closest[0] < closest[0]:
            closest = (*problem.closest, problem.general)
        if again.cancelled:
            cut_short = True
            break
        searched.append(f"{name} over {retry.shape_terms} shape terms, {again.evaluations}")
        plan, rejected, _ = _first_publishable(problem, again, start_rates)
        if plan is not None:
            return _Retried(plan, again, rejected, len(searched), False, "")
    note = "; searched again without one (" + "; ".join(searched) + " evaluations)"
    note = note if searched else ""
    if cut_short:
        note += "; a further search was cut short by the request's deadline or a stop"
    return _Retried(None, None, 0, len(searched), cut_short, note)
