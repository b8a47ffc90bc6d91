"""CMA-ES from seeds, ranking infeasible samples by their violation: the general method's option.

The general method (:mod:`mobman_ros.core.general`) scores every publication gate inside the
search and grades an infeasible individual by its ``violation``; the feasible motions
found for the GA's failures lay near its seeds, the neutral motions the path gives by
inverse kinematics (:meth:`~mobman_ros.core.general.GeneralMotion.initial_guesses`). The
paper's binary GA
(:mod:`.genetic`) explores the whole box but cannot refine a motion locally: on the
robustness benchmark (README, Benchmarks, rows 6 and 6b) it missed feasible motions that a
CMA-ES started at a seed found within a few hundred evaluations, and its plans cost about
10 % more (median) at the same budget. It is not the default: its outcome is chaotic in
the request (ranking infeasible samples by a violation that jumps when a sample's platform
step fails, it turns a 1e-9 m change of the start into another plan), where the GA's
10-bit grid gives the same plan, which the planner node's callers rely on.

**Strategy.** The standard (mu/mu_w, lambda)-CMA-ES of Hansen's tutorial ("The CMA
Evolution Strategy: A Tutorial", 2016) with its default constants, in coordinates scaled to
the box ``[lower, upper] -> [0, 1]^D``: sampling ``z_k = m + sigma B D n_k``; the objective
sees ``lower + (upper - lower) reflect(z_k)`` (the line folded onto [0, 1], a continuous
bound handling; the update uses the unfolded ``z_k``); cumulative step-size adaptation,
rank-one and rank-mu covariance updates.

**Ranking.** Feasible samples first, by cost (eq 21; torque bounds are hard in the general
method, so no penalty applies), then the infeasible ones by their violation (lower is
closer to feasible): the graded violation leads a run to feasibility.

**Runs.** :func:`run_seeded_cmaes` spends ``population_size x generations`` evaluations of
the :class:`~.genetic.GeneticSettings` it is given (the paper's budget, 2,000 by default)
in runs of ``POPULATION`` samples a generation, ``SIGMA`` initial step: one run from each
seed in turn, then from uniform random means. A run lasts :func:`run_generations`
generations (14, 336 evaluations, for the general genome's 9 genes), less when it
converges (spread below ``TOL_X``) or, while nothing feasible has been seen, when it has
spent its share of the budget (``1 / (seeds + 1)`` each), so one seed stuck in an
infeasible basin does not take the budget from the others; short runs from several starts
found cheaper plans than one long run on the benchmark. Reproducible by ``settings.seed``.

**Local runs.** :func:`run_local_cmaes` is one run from one motion with a small step
(``LOCAL_SIGMA``), restarted from its best sample when it converges: the planner's last
retries refine with it the closest motion the searches from the seeds found
(:data:`mobman_ros.core.planner.RETRIES`).
"""

from __future__ import annotations

import math
from typing import Unpack

import numpy as np

from mobman_ros.core.errors import SettingsError
from mobman_ros.core.optimizers.base import (
    Objective,
    OptimizerResult,
    RunOptions,
    SearchRun,
    joined,
    usable,
)
from mobman_ros.core.optimizers.genetic import GeneticSettings

TOL_X = 1e-6  # end a run when sigma * max std < this, in box units (1e-6 of each range)
TOL_KEY = 1e-12  # end a run when the best keys of recent batches differ by less (relative)
MAX_CONDITION = 1e14  # end a run when the covariance's condition number exceeds this
# Samples per generation and initial step (box units) of run_seeded_cmaes: chosen among
# 12 / 24 samples x 0.2 / 0.3 on the robustness benchmark's failures (README, row 6).
POPULATION = 24
SIGMA = 0.3
# Initial step (box units) of run_local_cmaes, which refines one motion: chosen among 0.03,
# 0.05 and 0.1 on the robustness benchmark's failures (planner.RETRIES: 10, 9 and 9 of the
# 16 requests seeds 9 and 10 left empty before the local retries).
LOCAL_SIGMA = 0.03


def reflect(z: np.ndarray) -> np.ndarray:
    """Fold the real line onto [0, 1]: identity inside, mirrored at every integer."""
    t = np.mod(z, 2.0)
    return np.where(t <= 1.0, t, 2.0 - t)


class CmaStrategy:
    """The state of one CMA-ES run in box coordinates (D dimensions, population lam)."""

    def __init__(self, mean: np.ndarray, sigma: float, lam: int) -> None:
        d = mean.size
        self.mean, self.sigma, self.lam = mean.copy(), sigma, lam
        mu = lam // 2
        weights = math.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
        self.weights = weights / weights.sum()
        self.mu_eff = 1.0 / float(np.sum(self.weights**2))
        self.c_sigma = (self.mu_eff + 2) / (d + self.mu_eff + 5)
        self.d_sigma = 1 + 2 * max(0.0, math.sqrt((self.mu_eff - 1) / (d + 1)) - 1) + self.c_sigma
        self.c_c = (4 + self.mu_eff / d) / (d + 4 + 2 * self.mu_eff / d)
        self.c_1 = 2 / ((d + 1.3) ** 2 + self.mu_eff)
        self.c_mu = min(
            1 - self.c_1, 2 * (self.mu_eff - 2 + 1 / self.mu_eff) / ((d + 2) ** 2 + self.mu_eff)
        )
        self.chi_n = math.sqrt(d) * (1 - 1 / (4 * d) + 1 / (21 * d * d))
        self.p_sigma = np.zeros(d)
        self.p_c = np.zeros(d)
        self.cov = np.eye(d)
        self.axes = np.eye(d)  # B: eigenvectors of C
        self.scales = np.ones(d)  # D: square roots of C's eigenvalues
        self.generation = 0
        self.best_keys: list[float] = []

    def ask(self, rng: np.random.Generator) -> np.ndarray:
        """lam samples (lam, D) around the mean."""
        normal = rng.standard_normal((self.lam, self.mean.size))
        return self.mean + self.sigma * (normal * self.scales) @ self.axes.T

    def tell(self, z: np.ndarray, keys: np.ndarray) -> None:
        """Update from samples z (lam, D) and their ranking keys (lam,), lower is better."""
        d = self.mean.size
        mu = self.weights.size
        order = np.argsort(keys, kind="stable")[:mu]
        steps = (z[order] - self.mean) / self.sigma
        old_mean = self.mean
        self.mean = old_mean + self.sigma * (self.weights @ steps)
        y = (self.mean - old_mean) / self.sigma
        inv_sqrt = self.axes @ np.diag(1.0 / self.scales) @ self.axes.T  # C^(-1/2)
        self.p_sigma = (1 - self.c_sigma) * self.p_sigma + math.sqrt(
            self.c_sigma * (2 - self.c_sigma) * self.mu_eff
        ) * (inv_sqrt @ y)
        self.generation += 1
        norm = float(np.linalg.norm(self.p_sigma))
        decay = 1 - (1 - self.c_sigma) ** (2 * self.generation)
        h_sigma = norm / math.sqrt(decay) / self.chi_n < 1.4 + 2 / (d + 1)
        self.p_c = (1 - self.c_c) * self.p_c + h_sigma * math.sqrt(
            self.c_c * (2 - self.c_c) * self.mu_eff
        ) * y
        rank_mu = (steps.T * self.weights) @ steps
        correction = (1 - h_sigma) * self.c_c * (2 - self.c_c)
        self.cov = (
            (1 - self.c_1 - self.c_mu) * self.cov
            + self.c_1 * (np.outer(self.p_c, self.p_c) + correction * self.cov)
            + self.c_mu * rank_mu
        )
        self.sigma *= math.exp((self.c_sigma / self.d_sigma) * (norm / self.chi_n - 1))
        self.cov = (self.cov + self.cov.T) / 2
        eigenvalues, self.axes = np.linalg.eigh(self.cov)
        self.scales = np.sqrt(np.maximum(eigenvalues, 1e-300))
        self.best_keys.append(float(np.min(keys)))

    def converged(self) -> bool:
        """The spread fell below TOL_X or the covariance degenerated (condition above
        MAX_CONDITION, or a non-finite step)."""
        if self.sigma * float(np.max(np.sqrt(np.diag(self.cov)))) < TOL_X:
            return True
        if (self.scales.max() / self.scales.min()) ** 2 > MAX_CONDITION:
            return True
        return not math.isfinite(self.sigma)

    def done(self) -> bool:
        """The run has converged or degenerated: spread below TOL_X, condition above
        MAX_CONDITION, or the best keys flat over the last generations."""
        if self.sigma * float(np.max(np.sqrt(np.diag(self.cov)))) < TOL_X:
            return True
        if (self.scales.max() / self.scales.min()) ** 2 > MAX_CONDITION:
            return True
        window = 10 + int(math.ceil(30 * self.mean.size / self.lam))
        recent = np.array(self.best_keys[-window:])
        if len(self.best_keys) >= window and np.all(np.isfinite(recent)):
            spread = float(recent.max() - recent.min())
            return spread <= TOL_KEY * max(1.0, float(np.abs(recent).max()))
        return not math.isfinite(self.sigma)


def run_generations(dimension: int, population: int = POPULATION) -> int:
    """Generations of one run of :func:`run_seeded_cmaes`: ``10 + ceil(30 D / lambda)``
    (the window over which the bench's CMA-ES judges its best key flat)."""
    return 10 + int(math.ceil(30 * dimension / population))


def feasibility_keys(evaluation) -> np.ndarray:
    """Ranking keys (P,) of an evaluated batch, lower is better: the rank of each sample
    when the feasible ones come first by cost, then the infeasible ones by violation
    (their cost when the objective grades none)."""
    feasible = usable(evaluation)
    violation = getattr(evaluation, "violation", None)
    second = np.asarray(evaluation.cost if violation is None else violation, dtype=float)
    second = np.where(np.isfinite(second), second, np.inf)
    order = np.lexsort((np.where(feasible, evaluation.cost, second), ~feasible))
    keys = np.empty(order.size)
    keys[order] = np.arange(order.size)
    return keys


def _begin(
    objective: Objective, settings: GeneticSettings | None, options: RunOptions
) -> tuple[GeneticSettings, SearchRun, np.ndarray, int, np.random.Generator]:
    """A run's start: its settings (the defaults for None; SettingsError for another type),
    its bookkeeping, the box's width per parameter (1 where the box is flat), its budget
    of evaluations and its generator seeded by ``settings.seed``."""
    settings = GeneticSettings() if settings is None else settings
    if not isinstance(settings, GeneticSettings):
        raise SettingsError(f"settings must be GeneticSettings, got {type(settings).__name__}")
    search = SearchRun(objective, settings.penalty_fraction, **options)
    span = np.where(search.upper > search.lower, search.upper - search.lower, 1.0)
    budget = settings.population_size * settings.generations
    return settings, search, span, budget, np.random.default_rng(settings.seed)


def _batch(
    search: SearchRun,
    strategy: CmaStrategy,
    rng: np.random.Generator,
    budget: int,
    settings: GeneticSettings,
    pending: list,
    span: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, object]:
    """One batch of a run: the strategy's samples z (box units, cut to the budget left), their
    parameters x in the search's box (``span``: its width per parameter, :func:`_begin`'s),
    evaluated and archived. The evaluation joins ``pending`` (modified in place), which
    becomes a history record (and is emptied) each time the evaluations pass a multiple of
    ``settings.population_size``, or at the budget."""
    z = strategy.ask(rng)[: budget - search.evaluations]
    lower, upper = search.lower, search.upper
    x = np.clip(lower + span * reflect(z), lower, upper)
    evaluation = search.evaluate(x)
    search.archive.add(x, evaluation)
    pending.append(evaluation)
    done = search.evaluations
    if done >= (len(search.history) + 1) * settings.population_size or done >= budget:
        search.record(joined(pending))
        pending.clear()
    return z, x, evaluation


def run_seeded_cmaes(
    objective: Objective,
    settings: GeneticSettings | None = None,
    *,
    initial: np.ndarray | None = None,
    **options: Unpack[RunOptions],
) -> OptimizerResult:
    """Minimise ``objective`` by CMA-ES runs from the seeds ``initial`` (M, D), then from
    random means, within ``population_size x generations`` evaluations of ``settings``
    (module docstring). ``should_stop()`` is asked before every batch; the history has a
    record each time the evaluations pass a multiple of ``population_size`` (at most one a
    batch; a GA generation's worth, so both count ``generations`` alike), each passed to
    ``on_generation``; ``keep``: size of the candidate archive."""
    settings, search, span, budget, rng = _begin(objective, settings, options)
    lower = search.lower
    seeds = [] if initial is None else [np.asarray(s, dtype=float) for s in initial]
    runs, found = 0, False
    pending = []  # batches not yet in the history
    while search.evaluations < budget and not search.cancelled:
        if runs < len(seeds):
            mean = np.clip((seeds[runs] - lower) / span, 0.0, 1.0)
        else:
            mean = rng.random(lower.size)
        runs += 1
        share = budget * runs / (len(seeds) + 1)  # a seed run's end while nothing is feasible
        strategy = CmaStrategy(mean, SIGMA, POPULATION)
        length = run_generations(lower.size)
        while search.evaluations < budget and not search.stop_requested():
            z, x, evaluation = _batch(search, strategy, rng, budget, settings, pending, span)
            found = found or bool(usable(evaluation).any())
            done = search.evaluations
            if len(x) < strategy.lam:
                break
            strategy.tell(z, feasibility_keys(evaluation))
            if strategy.generation >= length or strategy.converged():
                break
            if not found and runs <= len(seeds) and done >= share:
                break
    if pending:  # cancelled between records
        search.record(joined(pending), announce=False)
    return search.result()


def run_local_cmaes(
    objective: Objective,
    settings: GeneticSettings | None = None,
    *,
    initial: np.ndarray,
    sigma: float = LOCAL_SIGMA,
    **options: Unpack[RunOptions],
) -> OptimizerResult:
    """Refine the motion ``initial[0]`` (D,) by one CMA-ES run of initial step ``sigma``
    (box units) for ``population_size x generations`` evaluations of ``settings``; when
    the run converges, another starts from the best sample so far (by
    :func:`feasibility_keys`' order: feasible by cost, then the least violation).

    Where :func:`run_seeded_cmaes` explores (a large step, then random means), this one stays
    near a motion an earlier search came closest with, so it can pull a motion that is
    nearly clear of an obstacle clear of it (the general method's last retries,
    :data:`mobman_ros.core.planner.RETRIES`). History, ``should_stop``, ``on_generation`` and
    ``keep`` as in :func:`run_seeded_cmaes`. Reproducible by ``settings.seed``."""
    settings, search, span, budget, rng = _begin(objective, settings, options)
    best_z = np.clip((np.asarray(initial, dtype=float)[0] - search.lower) / span, 0.0, 1.0)
    best_key = (True, math.inf)  # (infeasible?, cost or violation): lower is better
    pending = []
    while search.evaluations < budget and not search.stop_requested():
        strategy = CmaStrategy(best_z, sigma, POPULATION)
        while search.evaluations < budget and not search.stop_requested():
            z, x, evaluation = _batch(search, strategy, rng, budget, settings, pending, span)
            keys = feasibility_keys(evaluation)
            k = int(np.argmin(keys))
            ok = bool(usable(evaluation)[k])
            violation = getattr(evaluation, "violation", None)
            value = evaluation.cost[k] if ok or violation is None else violation[k]
            if (not ok, float(value)) < best_key:
                best_key, best_z = (not ok, float(value)), reflect(z[k])
            if len(x) < strategy.lam:
                break
            strategy.tell(z, keys)
            if strategy.converged():
                break
    if pending:  # cancelled between records
        search.record(joined(pending), announce=False)
    return search.result()


__all__ = [
    "LOCAL_SIGMA",
    "POPULATION",
    "SIGMA",
    "CmaStrategy",
    "feasibility_keys",
    "reflect",
    "run_generations",
    "run_local_cmaes",
    "run_seeded_cmaes",
]
