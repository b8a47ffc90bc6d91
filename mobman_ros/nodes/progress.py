"""What the planner says about a request while and after it is planned (the records of
the ``mobman_planner: planning`` statuses, msg_docs/planner_node.md), ROS-free."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from mobman_ros.core.optimizers.base import GenerationRecord
from mobman_ros.core.planner import PlanResult
from mobman_ros.core.problem import PlanningProblem, ProblemEvaluation
from mobman_ros.nodes.worker import Request
from mobman_ros.protocol.records import GenerationProgress, PlanPublished

PROGRESS_PERIOD_S = 0.1  # per-generation diagnostics at most at 10 Hz


class ProgressProblem(PlanningProblem):
    """The planning problem, remembering the figures of each batch's best individual."""

    best_figures: tuple[float, float] = (math.nan, math.nan)

    def evaluate(self, x: np.ndarray) -> ProblemEvaluation:
        figures = super().evaluate(x)
        cost = np.where(figures.valid, figures.cost, np.inf)
        if np.isfinite(cost).any():
            k = int(np.argmin(cost))
            self.best_figures = (
                float(figures.total_torque[k]),
                float(figures.manipulability_sum[k]),
            )
        return figures


def progress_reporter(
    request_id: int,
    problem: ProgressProblem,
    report: Callable[[GenerationProgress], None],
    period_s: float = PROGRESS_PERIOD_S,
) -> Callable[[GenerationRecord], None]:
    """An ``on_generation`` callback that calls ``report`` at most once per ``period_s``
    (monotonic clock) with the generation's figures."""
    last = [-math.inf]

    def on_generation(record: GenerationRecord) -> None:
        now = time.monotonic()
        if now - last[0] < period_s:
            return
        last[0] = now
        torque, manipulability = problem.best_figures
        report(
            GenerationProgress(
                request=request_id,
                generation=record.generation,
                best_cost=record.best_cost,
                mean_cost=record.mean_cost,
                best_so_far=record.best_so_far,
                total_torque=torque,
                manipulability_sum=manipulability,
                valid=record.valid_count,
                evaluations=record.evaluations,
                elapsed_s=record.elapsed_s,
            )
        )

    return on_generation


def published_record(
    request: Request,
    plan_name: str,
    start_kind: str,
    starts_in_s: float,
    result: PlanResult,
    obstacles: int,
    via_points: int,
    threads: int,
) -> PlanPublished:
    """A published plan's outcome: where and when (s after publishing) it starts, its
    metrics, the search effort and the whole cost history."""
    plan = result.plan
    assert plan is not None
    metrics = plan.metrics
    history = result.optimizer.history
    return PlanPublished(
        request=request.id,
        source=request.source,
        plan=plan_name,
        start=start_kind,
        starts_in_s=starts_in_s,
        duration_s=plan.duration,
        total_torque=float(metrics["total_torque"]),
        manipulability_sum=float(metrics["manipulability_sum"]),
        cost=float(metrics["cost"]),
        generations=len(history),
        evaluations=result.optimizer.evaluations,
        wall_time_s=result.wall_time_s,
        obstacles=obstacles,
        via_points=via_points,
        threads=threads,
        history_best_cost=tuple(float(r.best_cost) for r in history),
        history_mean_cost=tuple(float(r.mean_cost) for r in history),
        history_best_so_far=tuple(float(r.best_so_far) for r in history),
    )
