"""What the planner says about a request while and after it is planned (values of the
``mobman_planner: planning`` statuses, msg_docs/planner_node.md), ROS-free."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from mobman_ros.core.optimizers.base import GenerationRecord
from mobman_ros.core.planner import PlanResult
from mobman_ros.core.problem import PlanningProblem, ProblemEvaluation
from mobman_ros.nodes import conversions as cv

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
    report: Callable[[str, dict], None],
    period_s: float = PROGRESS_PERIOD_S,
) -> Callable[[GenerationRecord], None]:
    """An ``on_generation`` callback that calls ``report(message, values)`` at most once per
    ``period_s`` (monotonic clock) with the generation's figures."""
    last = [-math.inf]

    def on_generation(record: GenerationRecord) -> None:
        now = time.monotonic()
        if now - last[0] < period_s:
            return
        last[0] = now
        torque, manipulability = problem.best_figures
        report(
            f"request {request_id}: generation {record.generation}",
            {
                "request": request_id,
                "generation": record.generation,
                "best_cost": record.best_cost,
                "mean_cost": record.mean_cost,
                "best_so_far": record.best_so_far,
                "total_torque": torque,
                "manipulability_sum": manipulability,
                "valid": record.valid_count,
                "evaluations": record.evaluations,
                "elapsed_s": record.elapsed_s,
            },
        )

    return on_generation


def outcome_values(result: PlanResult, obstacles: int, via_points: int) -> dict:
    """A published plan's figures: metrics, search effort and the whole cost history."""
    plan = result.plan
    assert plan is not None
    metrics = plan.metrics
    return {
        "duration_s": plan.duration,
        "total_torque": float(metrics["total_torque"]),
        "manipulability_sum": float(metrics["manipulability_sum"]),
        "cost": float(metrics["cost"]),
        "generations": len(result.optimizer.history),
        "evaluations": result.optimizer.evaluations,
        "wall_time_s": result.wall_time_s,
        "obstacles": obstacles,
        "via_points": via_points,
        **cv.history_values(result.optimizer.history),
    }
