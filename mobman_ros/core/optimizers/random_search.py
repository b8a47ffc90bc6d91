"""Uniform random search in the bounds: the baseline the GA has to beat."""

from __future__ import annotations

from typing import Unpack

import numpy as np

from mobman_ros.core.optimizers.base import (
    Objective,
    OptimizerResult,
    RunOptions,
    SearchRun,
    check_run_settings,
)


def run_random_search(
    objective: Objective,
    *,
    evaluations: int = 2000,
    batch_size: int = 50,
    seed: int = 0,
    penalty_fraction: float = 0.05,
    **options: Unpack[RunOptions],
) -> OptimizerResult:
    """Evaluate ``evaluations`` points drawn uniformly in ``[lower, upper]``, in batches.

    One history record per batch of ``batch_size`` (the last one smaller if the budget
    is not a multiple); ``should_stop()`` is asked before each batch. Candidates are
    ranked by the GA's rule with ``penalty_fraction`` (eq 42's f_p = f_max / 20).
    """
    check_run_settings(
        "random search",
        (("evaluations", evaluations, 1), ("batch_size", batch_size, 1), ("seed", seed, 0)),
        penalty_fraction,
    )
    run = SearchRun(objective, penalty_fraction, **options)
    lower, upper = run.lower, run.upper
    rng = np.random.default_rng(seed)
    while run.evaluations < evaluations and not run.stop_requested():
        count = min(batch_size, evaluations - run.evaluations)
        x = lower + (upper - lower) * rng.random((count, lower.size))
        x = np.clip(x, lower, upper)
        evaluation = run.evaluate(x)
        run.archive.add(x, evaluation)
        run.record(evaluation)
    return run.result()


__all__ = ["run_random_search"]
