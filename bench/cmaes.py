"""CMA-ES with restarts (IPOP) over bounded real parameters: the bench's own CMA-ES.

Written to answer issue 5's "if another optimizer is better, add it": at an equal budget
of 2,000 evaluations it finds cheaper *via-point* costs than the paper's GA on all four
paper scenarios, like the ``cma`` package, at a quarter of that package's wall time
(``make bench``, row 4). It is not a planner option: like the ``cma`` package and DEAP,
it converges into a region of individuals whose finely sampled plans break the MODEL.md
invariants (the eq-41 regenerations they lean on make the sampled joints wiggle and the
sampled platform drift from the via-point solution), so on most seeds none of its best
candidates is publishable, where the GA's diverse population nearly always is. It stays
here, next to the comparison that shows it.

This is the standard (mu/mu_w, lambda)-CMA-ES of Hansen's tutorial ("The CMA Evolution
Strategy: A Tutorial", 2016) with its default constants, in coordinates scaled to the box
``[lower, upper] -> [0, 1]^D``:

* sampling ``z_k = m + sigma B D n_k``, ``n_k ~ N(0, I)``; the objective sees
  ``lower + (upper - lower) reflect(z_k)``, ``reflect`` folding the line onto [0, 1] (a
  continuous, piecewise-linear bound handling; the update uses the unfolded ``z_k``);
* ranking by the GA's rule (optimizers/base.py): the cost, plus eq 42's torque penalty
  ``f_p = penalty_fraction * f_max`` of the batch where a torque bound breaks, last when
  invalid;
* each run starts from the best of ``scout`` uniform samples of the box (most of the
  obstacle scenario's box is infeasible: a random mean often sees no valid sample);
* cumulative step-size adaptation, rank-one and rank-mu covariance updates;
* a run ends when the spread falls below ``TOL_X`` (in box units), the best key
  stagnates, or the covariance degenerates; then a new run starts (new scouts) with
  twice the population while budget remains (IPOP).

The strategy itself is the core's (:class:`mobman_ros.core.optimizers.cmaes.CmaStrategy`,
the general method's search, which ranks by feasibility first); this module adds the
scouts, the IPOP restarts and the paper method's penalised ranking. Pure numpy,
reproducible by ``seed``, the optimizers' interface (``run(objective, *,
on_generation, should_stop, keep)``); one history record per ``record_every`` evaluations.
"""

from __future__ import annotations

import math
from typing import Unpack

import numpy as np

from mobman_ros.core.errors import SettingsError
from mobman_ros.core.optimizers.base import (
    Evaluation,
    Objective,
    OptimizerResult,
    RunOptions,
    SearchRun,
    check_run_settings,
    cost_ceiling,
    joined,
    penalised_cost,
)
from mobman_ros.core.optimizers.cmaes import CmaStrategy as _Strategy
from mobman_ros.core.optimizers.cmaes import reflect


def _batch_keys(evaluation, penalty_fraction: float) -> np.ndarray:
    f_max = cost_ceiling(evaluation.cost, evaluation.valid, penalty_fraction)
    penalty = penalty_fraction * f_max if math.isfinite(f_max) else 0.0
    return penalised_cost(evaluation.cost, evaluation.valid, evaluation.torque_ok, penalty)


def run_cmaes(
    objective: Objective,
    *,
    evaluations: int = 2000,
    seed: int = 0,
    population: int | None = None,
    sigma: float = 0.15,
    scout: int = 100,
    record_every: int = 50,
    penalty_fraction: float = 0.05,
    **options: Unpack[RunOptions],
) -> OptimizerResult:
    """Minimise ``objective`` by CMA-ES with IPOP restarts within ``evaluations``.

    population: the first run's lambda (default ``4 + floor(3 ln D)``, 8 for the 4 encoded
    accelerations); sigma: initial step in box units (0.15 of each range: a run starts at
    its best scout, already in a good region; chosen among 0.15/0.3 x 50/100 scouts on the
    paper scenarios, seeds 0-23, and checked on seeds 100-123 and 200-223); scout: uniform
    samples evaluated before each run, whose best is the run's first mean. The last batch
    is cut to the budget. ``should_stop()`` is asked before each batch. The candidate
    archive and the history take the batches ``record_every`` evaluations at a time (one
    record per at least that many; the archive's bookkeeping costs more than a small
    batch's evaluation). Candidates are ranked by the GA's rule with ``penalty_fraction``.
    """
    check_run_settings(
        "CMA-ES",
        (
            ("evaluations", evaluations, 1),
            ("seed", seed, 0),
            ("record_every", record_every, 1),
            ("scout", scout, 1),
        ),
        penalty_fraction,
    )
    if population is not None and (
        isinstance(population, bool) or not isinstance(population, int) or population < 2
    ):
        raise SettingsError(f"CMA-ES population must be an integer >= 2, got {population!r}")
    if not (isinstance(sigma, (int, float)) and 0.0 < sigma <= 1.0):
        raise SettingsError(f"CMA-ES sigma must be in (0, 1] (box units), got {sigma!r}")
    search = SearchRun(objective, penalty_fraction, **options)
    lower, upper = search.lower, search.upper
    span = upper - lower
    rng = np.random.default_rng(seed)
    lam = population or 4 + int(3 * math.log(lower.size))
    pending: list[tuple[np.ndarray, Evaluation]] = []

    def flush() -> None:
        """Archive and record the batches evaluated since the last record."""
        if not pending:
            return
        x = np.concatenate([p[0] for p in pending])
        evaluation = joined([p[1] for p in pending])
        pending.clear()
        search.archive.add(x, evaluation)
        search.record(evaluation)

    strategy: _Strategy | None = None  # None: the next batch scouts for a new run's mean
    while search.evaluations < evaluations and not search.stop_requested():
        left = evaluations - search.evaluations
        if strategy is None:
            z = rng.random((min(scout, left), lower.size))
        else:
            z = strategy.ask(rng)[:left]
        x = np.clip(lower + span * reflect(z), lower, upper)
        evaluation = search.evaluate(x)
        pending.append((x, evaluation))
        if sum(len(p[0]) for p in pending) >= record_every:
            flush()
        keys = _batch_keys(evaluation, penalty_fraction)
        if strategy is None:  # a run starts at the best scout (random if none is valid)
            best = int(np.argmin(keys))
            mean = z[best] if np.isfinite(keys[best]) else rng.random(lower.size)
            strategy = _Strategy(mean, float(sigma), lam)
            continue
        if len(x) < strategy.lam:
            break
        strategy.tell(z, keys)
        if strategy.done():  # IPOP: the next run has twice the population
            strategy, lam = None, 2 * strategy.lam
    flush()
    return search.result()


__all__ = ["reflect", "run_cmaes"]
