"""Uniform random search in the bounds: the baseline the GA has to beat."""

from __future__ import annotations

import time

import numpy as np

from mobman_ros.core.errors import SettingsError
from mobman_ros.core.optimizers.base import (
    CandidateArchive,
    Objective,
    OnGeneration,
    OptimizerResult,
    ShouldStop,
    archive_result,
    batch_record,
    checked_bounds,
    checked_evaluation,
)


def run_random_search(
    objective: Objective,
    *,
    evaluations: int = 2000,
    batch_size: int = 50,
    seed: int = 0,
    on_generation: OnGeneration | None = None,
    should_stop: ShouldStop | None = None,
    keep: int = 10,
    penalty_fraction: float = 0.05,
) -> OptimizerResult:
    """Evaluate ``evaluations`` points drawn uniformly in ``[lower, upper]``, in batches.

    One history record per batch of ``batch_size`` (the last one smaller if the budget
    is not a multiple); ``should_stop()`` is asked before each batch. Candidates are
    ranked by the GA's rule with ``penalty_fraction`` (eq 42's f_p = f_max / 20).
    """
    for name, value, least in (
        ("evaluations", evaluations, 1),
        ("batch_size", batch_size, 1),
        ("seed", seed, 0),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise SettingsError(
                f"random search {name} must be an integer >= {least}, got {value!r}"
            )
    if not 0.0 <= penalty_fraction < 1.0:
        raise SettingsError(f"penalty_fraction must be in [0, 1), got {penalty_fraction!r}")
    lower, upper = checked_bounds(objective)
    rng = np.random.default_rng(seed)
    archive = CandidateArchive(lower.size, keep, penalty_fraction)
    start = time.perf_counter()
    history = []
    done = 0
    cancelled = False
    while done < evaluations:
        if should_stop is not None and should_stop():
            cancelled = True
            break
        count = min(batch_size, evaluations - done)
        x = lower + (upper - lower) * rng.random((count, lower.size))
        x = np.clip(x, lower, upper)
        evaluation = checked_evaluation(objective.evaluate(x), count)
        done += count
        archive.add(x, evaluation)
        record = batch_record(len(history), evaluation, archive, done, time.perf_counter() - start)
        history.append(record)
        if on_generation is not None:
            on_generation(record)
    return archive_result(archive, history, done, cancelled, start)


__all__ = ["run_random_search"]
