"""What a failed request says, in the user's terms: the typed failure and its message.

:func:`explain` turns the best candidate's broken invariants into what to change (a path
time that holds every torque bound, an output_dt that resolves the motion, the goal
shoulder's reach); :func:`empty_search` says what a search that found no feasible motion
came closest to.
"""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass

import numpy as np

from mobman_ros.core.dynamics import actuator_torques
from mobman_ros.core.feasibility import goal_shoulder_hint
from mobman_ros.core.invariants import RESOLUTION_AGAINST, RESOLUTION_FRACTION, bound_violations
from mobman_ros.core.plan import Plan
from mobman_ros.core.problem import PlanningProblem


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


def empty_search(problem: PlanningProblem, evaluations: int) -> str:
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
    hint = goal_hint(problem)
    return f"{message}; {hint}" if hint else message


def goal_hint(problem: PlanningProblem) -> str:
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
    hint = goal_hint(problem)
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
