"""Plan a scenario: up-front checks, optimizer over the problem, then a checked plan.

Requests that no motion can satisfy are refused before any search (:mod:`feasibility`).
Method "paper": the optimizer ranks individuals on the via-points (the paper's method).
Method "general": it ranks them on the published sample grid with every publication gate
scored inside the search (:mod:`mobman_ros.core.general`), so the sampled plan is the
optimised motion and its cost the optimiser's. Either way the best candidates are then
sampled every ``output_dt`` and checked against every MODEL.md
invariant (derivatives on the problem's own resampling of the motion, hard joint and torque
bounds); the first that passes becomes the plan, so a published plan is always valid. When
none passes, :class:`Failure` says why in the request's terms.
"""

from __future__ import annotations

import enum
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from mobman_ros.core.dynamics import actuator_torques
from mobman_ros.core.feasibility import check_request, goal_shoulder_hint
from mobman_ros.core.general import SHAPE_TERMS
from mobman_ros.core.invariants import (
    RESOLUTION_AGAINST,
    RESOLUTION_FRACTION,
    Resample,
    bound_violations,
    plan_violations,
)
from mobman_ros.core.kinematics import manipulability
from mobman_ros.core.optimizers import OPTIMIZERS
from mobman_ros.core.optimizers.base import Candidate, GenerationRecord, OptimizerResult
from mobman_ros.core.plan import Plan
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import Scenario
from mobman_ros.core.trajectories import sample_times


class FailureKind(enum.Enum):
    """Why a request that passed the up-front checks produced no plan."""

    CANCELLED = "cancelled"
    NO_FEASIBLE_MOTION = "no feasible motion"  # every individual broke a via-point check
    TORQUE_BOUND = "torque bound"  # the best candidates break a torque bound (hard)
    JOINT_BOUND = "joint bound"
    UNRESOLVED = "unresolved"  # the output_dt samples do not resolve the best motions
    CHECKS = "checks"  # another invariant of MODEL.md


@dataclass(frozen=True)
class Failure:
    """A typed failure: its kind and, for a torque bound, the duration that would hold it."""

    kind: FailureKind
    needed_duration: float | None = None  # s of path time (join excluded), when known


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
    the resolution check (the samples must resolve the motion) mostly rejects, so candidates
    without regeneration are tried before costlier checks are spent on them.
    """
    if len(candidates) <= 1:
        return candidates
    if problem.general is not None:  # no regenerations: best first, in cost order
        return candidates[:CANDIDATES_TRIED]
    repaired = problem.evaluate(np.array([c.x for c in candidates])).repaired
    rest = sorted(range(1, len(candidates)), key=lambda i: (repaired[i] > 0, i))
    return [candidates[i] for i in [0, *rest][:CANDIDATES_TRIED]]


# The search each method runs unless the caller names one: the paper's GA for both. The
# general method may also search by CMA-ES from its seeds ("cmaes", optimizers/cmaes.py:
# cheaper plans, but a start moved by rounding gives another plan; README, Benchmarks 6b).
METHOD_OPTIMIZERS = {"paper": "genetic", "general": "genetic"}


@dataclass(frozen=True)
class Retry:
    """A further search of the general method after one that found no feasible motion.

    optimizer: a key of OPTIMIZERS, or None for the other of the GA and CMA-ES than the
    first search's; shape_terms: bumps per encoded joint of its genome; budget: its
    evaluations in multiples of ``scenario.ga``'s; seed_offset: added to ``ga.seed``.
    """

    optimizer: str | None
    shape_terms: int
    budget: int
    seed_offset: int


# The general method's retries, in order, while no search has found a feasible motion: the
# other search from the same seeds, then a GA over a genome with twice the shape bumps and
# twice the budget. Measured on the robustness benchmark (README, Benchmarks 6c): they plan
# about 4 in 10 of the requests the first search leaves empty, on two generator seeds;
# larger budgets and genomes (8,000 to 20,000 evaluations) planned none of the rest.
RETRIES = (Retry(None, SHAPE_TERMS, 1, 0), Retry("genetic", 2 * SHAPE_TERMS, 2, 1))


def _search(
    problem: PlanningProblem, scenario: Scenario, optimizer: str, hooks: dict
) -> OptimizerResult:
    """One run of ``optimizer`` over the problem with the budget of ``scenario.ga``."""
    run = OPTIMIZERS[optimizer]
    if optimizer in ("genetic", "cmaes"):
        if problem.general is not None:
            hooks = {**hooks, "initial": problem.general.initial_guesses()}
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
        message = _empty_search(problem, result.evaluations)
    if problem.general is None or not retries:
        elapsed = time.perf_counter() - started
        return PlanResult(None, message, result, elapsed, failure, rejected=rejected)
    searched, cut_short = [], False
    for retry in retries:
        if should_stop is not None and should_stop():
            cut_short = True
            break
        name = retry.optimizer or ("cmaes" if optimizer == "genetic" else "genetic")
        if retry.shape_terms != problem.general.terms:
            problem.set_shape_terms(retry.shape_terms)
        ga = scenario.ga
        budget = replace(
            scenario,
            ga=replace(
                ga, seed=ga.seed + retry.seed_offset, generations=ga.generations * retry.budget
            ),
        )
        again = _search(problem, budget, name, hooks)
        if again.cancelled:
            cut_short = True
            break
        searched.append(f"{name} over {retry.shape_terms} shape terms, {again.evaluations}")
        plan, again_rejected, _ = _first_publishable(problem, again, start_rates)
        if plan is not None:
            elapsed = time.perf_counter() - started
            return PlanResult(
                plan, "ok", again, elapsed, rejected=again_rejected, searches=1 + len(searched)
            )
    if searched:
        message += "; searched again without one (" + "; ".join(searched) + " evaluations)"
    if cut_short:  # a later deadline may let the retries run their course
        message += "; a further search was cut short by the request's deadline or a stop"
        failure = Failure(FailureKind.CANCELLED)
    elapsed = time.perf_counter() - started
    return PlanResult(
        None, message, result, elapsed, failure, rejected=rejected, searches=1 + len(searched)
    )


def _empty_search(problem: PlanningProblem, evaluations: int) -> str:
    """What a search that found no feasible motion says: the closest motion's breaches
    (general method) or the goal shoulder's reach (paper method)."""
    message = (
        f"no feasible motion found in {evaluations} evaluations: every individual "
        "broke a joint bound, needed a sideways step or collided"
    )
    _, closest = problem.closest
    if problem.general is not None and closest is not None:
        # the general method's goals are genes: what its closest motion breaks instead
        return (
            f"no feasible motion found in {evaluations} evaluations; the closest "
            "one breaks: " + "; ".join(problem.general.explain(closest))
        )
    hint = _goal_hint(problem)
    return f"{message}; {hint}" if hint else message


def _goal_hint(problem: PlanningProblem) -> str:
    end = float(problem.via_ee[0][-1, 2])
    return goal_shoulder_hint(problem.robot, end, problem.branch, problem.goal_shoulder)


def slowdown_for_torques(gravity: np.ndarray, tau: np.ndarray, limits: np.ndarray) -> float | None:
    """The least factor s >= 1 by which slowing a motion uniformly holds every torque bound.

    gravity, tau: (S, 5) torques of the motion with zero rates and as planned; limits: (5,).
    Slowed by s the torques are exactly ``G + (tau - G) / s^2``; None when gravity alone
    breaks a bound somewhere (no slow-down helps).
    """
    dynamic = tau - gravity
    if np.any(np.abs(gravity) > limits):
        return None
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(dynamic > 0, limits - gravity, limits + gravity)
        u = np.where(np.abs(dynamic) > 0, room / np.abs(dynamic), np.inf)  # u = 1 / s^2
    return max(1.0, float(1.0 / np.sqrt(np.min(u))))


def explain(problem: PlanningProblem, plan: Plan, problems: list[str]) -> tuple[Failure, str]:
    """The failure of the best candidate (``plan`` and its ``problems``), in user terms.

    A broken torque bound comes with the path time that would hold every torque bound for
    the same whole-body motion slowed down uniformly by a factor s: positions unchanged,
    rates / s, accelerations / s^2, so torques are ``G(q) + (tau - G(q)) / s^2`` exactly
    (G: gravity alone). Timed paths name the segment of the worst sample and the end
    effector's speed there.
    """
    bounds = bound_violations(plan, problem.robot)
    torque = [b for b in bounds if b.startswith("tau[")]
    # a goal shoulder that cannot reach the path's end is the likelier cause: said first
    hint = _goal_hint(problem)
    hint = f"{hint}; " if hint else ""
    if torque:
        failure, message = _explain_torque(problem, plan, torque[0])
        return failure, hint + message
    if bounds:
        return Failure(FailureKind.JOINT_BOUND), (
            f"{hint}the best motion found breaks a joint bound: {bounds[0]}"
            + (f" ({len(bounds) - 1} more)" if len(bounds) > 1 else "")
        )
    unresolved = [p for p in problems if RESOLUTION_AGAINST in p]
    if unresolved:
        return Failure(FailureKind.UNRESOLVED), f"{hint}{_explain_resolution(problem, unresolved)}"
    return Failure(FailureKind.CHECKS), (
        f"{hint}no candidate passed the checks of MODEL.md (first: " + "; ".join(problems) + ")"
    )


def _explain_resolution(problem: PlanningProblem, lines: list[str]) -> str:
    """The best motion changes faster than its samples show: the output_dt that would do.

    Quintic interpolation's error in the second derivative falls as the fourth power of the
    spacing once the spacing is small against the motion's features, but these motions have
    features about as short as the spacing; ``output_dt x RESOLUTION_FRACTION / error``
    (first order, rounded down to 5 ms) is the estimate given."""
    worst = max(float(re.search(r"by ([0-9.]+)%", line).group(1)) / 100.0 for line in lines)
    dt = problem.scenario.output_dt * RESOLUTION_FRACTION / worst
    dt = max(0.005, np.floor(dt / 0.005) * 0.005)
    return (
        f"the best motion found changes faster than its {problem.scenario.output_dt:g} s "
        f"samples can show ({lines[0]}): give output_dt at most about {dt:.3f} s, or the path "
        "more time"
    )


def _explain_torque(problem: PlanningProblem, plan: Plan, line: str) -> tuple[Failure, str]:
    robot, scenario = problem.robot, problem.scenario
    limits = np.asarray(robot.torque_limits)
    gravity = actuator_torques(robot, plan.q, np.zeros_like(plan.qd), np.zeros_like(plan.qdd))
    factor = slowdown_for_torques(gravity, plan.tau, limits)
    path_time = scenario.duration - scenario.join_duration
    excess = np.abs(plan.tau) / limits
    k = int(np.argmax(excess.max(axis=1)))
    where = ""
    if scenario.times is not None:
        stamps = np.asarray(scenario.times)
        segment = int(
            np.clip(np.searchsorted(stamps, plan.t[k], side="right") - 1, 0, stamps.size - 2)
        )
        speed = float(np.linalg.norm(scenario.path.sample(plan.t[k : k + 1])[1][0]))
        where = (
            f" (in the path's segment from waypoint {segment} to {segment + 1}, stamps "
            f"{stamps[segment]:.2f} to {stamps[segment + 1]:.2f} s, the end effector moves at "
            f"{speed:.2f} m/s there)"
        )
    platform = float(np.hypot(plan.qd[k, 0], plan.qd[k, 1]))
    if factor is None:
        return Failure(FailureKind.TORQUE_BOUND), (
            f"the best motion found breaks a torque bound: {line}{where}; at no speed would it "
            "hold (holding the arm against gravity alone breaks a bound): change the path or "
            "the bounds"
        )
    needed = path_time * factor
    return Failure(FailureKind.TORQUE_BOUND, needed), (
        f"give the path at least {needed:.1f} s (it has {path_time:.1f} s): the best motion "
        f"found breaks a torque bound, {line}{where}, with the platform at {platform:.2f} m/s; "
        f"the same motion {factor:.2f} times slower holds every torque bound"
    )
