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
    search = SearchRun(objective, penalty_fraction, **options)
    lower, upper = search.lower, search.upper
    rng = np.random.default_rng(seed)
    while search.evaluations < evaluations and not search.stop_requested():
        count = min(batch_size, evaluations - search.evaluations)
        x = lower + (upper - lower) * rng.random((count, lower.size))
        x = np.clip(x, lower, upper)
        evaluation = search.evaluate(x)
        search.archive.add(x, evaluation)
        search.record(evaluation)
    return search.result()


__all__ = ["run_random_search"]
