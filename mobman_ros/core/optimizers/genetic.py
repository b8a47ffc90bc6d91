"""The paper's genetic algorithm (section 4), for any bounded real-parameter objective.

Genome (eq 40): ``D`` parameters of ``bits_per_parameter`` bits each, concatenated in
parameter order, each a plain-binary (not Gray; the paper's) fixed-point number, most
significant bit first, mapped linearly onto ``[lower, upper]``: all zeros -> lower,
all ones -> upper. A population is an ``(n, D * bits)`` uint8 matrix of 0/1.

One generation: evaluate -> fitness (eq 42) -> linear fitness scaling (Goldberg) ->
stochastic remainder selection without replacement -> single-point crossover of random
pairs (p_c) -> bitwise mutation (p_m) -> random immigration (random rows of the new
population replaced by fresh random genomes, which thus enter unmixed). The paper keeps
no elite and neither do we: the best-ever individual and the candidate archive are a
record only, the population is never altered by them.
"""

from __future__ import annotations

from typing import Unpack

import numpy as np

from mobman_ros.core.errors import SettingsError
from mobman_ros.core.kernels import ga as ga_kernels
from mobman_ros.core.kernels.jit import AVAILABLE as COMPILED
from mobman_ros.core.optimizers.base import (
    Evaluation,
    Objective,
    OptimizerResult,
    RunOptions,
    SearchRun,
    ceiling_of,
    usable,
)
from mobman_ros.core.optimizers.genetic_settings import GeneticSettings


def decode(
    genomes: np.ndarray, lower: np.ndarray, upper: np.ndarray, bits_per_parameter: int
) -> np.ndarray:
    """Real parameters ``(n, D)`` of binary genomes ``(n, D * bits)`` (eq 40).

    Parameter ``d`` is bits ``[d * bits, (d + 1) * bits)``, plain binary, MSB first:
    integer ``k`` in ``[0, 2**bits - 1]`` maps to ``lower + (upper - lower) k / (2**bits - 1)``.
    """
    genomes = np.asarray(genomes)
    dimension = lower.size
    if genomes.shape[1:] != (dimension * bits_per_parameter,):
        raise SettingsError(
            f"genomes must be (n, {dimension * bits_per_parameter}), got {genomes.shape}"
        )
    return _Decoder(lower, upper, bits_per_parameter)(genomes)


class _Decoder:
    """:func:`decode` for one run's bounds ``lower, upper: (D,)`` and bits, its weights
    made once; unchecked: genomes must be ``(n, D * bits)``."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray, bits_per_parameter: int) -> None:
        self.lower, self.upper, self.bits = lower, upper, bits_per_parameter
        self.weights = 2.0 ** np.arange(bits_per_parameter - 1, -1, -1)
        self.top = 2.0**bits_per_parameter - 1.0

    def __call__(self, genomes: np.ndarray) -> np.ndarray:
        """Parameters ``(n, D)`` of genomes ``(n, D * bits)`` (compiled where numba is)."""
        if COMPILED:
            genomes = np.ascontiguousarray(genomes)
            x = ga_kernels.decode_genomes(genomes, self.lower, self.upper, self.bits)
            return np.clip(x, self.lower, self.upper)
        n = genomes.shape[0]
        k = genomes.reshape(n, self.lower.size, self.bits).astype(float) @ self.weights
        t = k / self.top
        return np.clip(self.lower * (1.0 - t) + self.upper * t, self.lower, self.upper)


def encode(
    x: np.ndarray, lower: np.ndarray, upper: np.ndarray, bits_per_parameter: int
) -> np.ndarray:
    """Genomes ``(n, D * bits)`` uint8 of parameters ``x: (n, D)``, nearest fixed-point value."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    span = np.where(upper > lower, upper - lower, 1.0)
    top = 2**bits_per_parameter - 1
    k = np.rint(np.clip((x - lower) / span, 0.0, 1.0) * top).astype(np.int64)
    shifts = np.arange(bits_per_parameter - 1, -1, -1)
    bits = (k[..., None] >> shifts) & 1
    return bits.reshape(x.shape[0], -1).astype(np.uint8)


def fitness(evaluation: Evaluation, penalty_fraction: float) -> np.ndarray:
    """Eq 42: ``F = f_max - f - f_p`` per individual ``(P,)``; 0 for invalid ones.

    When the evaluation grades invalid individuals (``violation``, the general method), an
    invalid one gets ``F = F_min / 2 / (1 + violation)`` instead, ``F_min`` the least valid
    F (``1 / (1 + violation)`` when none is valid): below every valid individual, higher the
    closer it is to feasibility, so selection leads the population back to feasibility.

    ``f_max`` is :func:`cost_ceiling` of this population's valid costs (a little above
    the largest, so every valid ``F > 0``); ``f_p = penalty_fraction * f_max`` where a
    torque bound breaks, else 0.
    """
    violation = getattr(evaluation, "violation", None)
    checked = Evaluation(
        cost=np.asarray(evaluation.cost, dtype=float),
        valid=np.asarray(evaluation.valid, dtype=bool),
        torque_ok=np.asarray(evaluation.torque_ok, dtype=bool),
        violation=None if violation is None else np.asarray(violation, dtype=float),
    )
    return _fitness(checked, usable(checked), penalty_fraction)


def _fitness(evaluation: Evaluation, valid: np.ndarray, penalty_fraction: float) -> np.ndarray:
    """:func:`fitness` of an evaluation of float/bool arrays whose ``usable`` is ``valid``."""
    good = evaluation.cost[valid]
    if not good.size:
        return _graded_invalid(evaluation, valid)
    f_max = ceiling_of(float(good.max()), float(good.min()), penalty_fraction)
    if COMPILED:  # the same arithmetic, compiled
        violation = getattr(evaluation, "violation", None)
        graded = violation is not None
        return ga_kernels.graded_fitness(
            evaluation.cost,
            valid,
            evaluation.torque_ok,
            violation if graded else _NO_VIOLATION,
            graded,
            f_max,
            penalty_fraction * f_max,
        )
    graded = _graded_invalid(evaluation, valid)
    values = f_max - good
    breaks = ~evaluation.torque_ok[valid]
    if breaks.any():
        values[breaks] -= penalty_fraction * f_max
    raw = np.zeros(valid.shape)
    raw[valid] = values
    if graded.any():
        # invalid individuals graded by their violation, all below the least valid F
        floor = 0.5 * float(values.min())
        raw[~valid] = floor * graded[~valid]
    return raw


_NO_VIOLATION = np.empty(0)


def _graded_invalid(evaluation: Evaluation, valid: np.ndarray) -> np.ndarray:
    """``1 / (1 + violation)`` for the invalid individuals of an evaluation that grades them
    (``Evaluation.violation``, a float array), 0 elsewhere; all zeros when it does not (the
    paper's rule)."""
    graded = np.zeros(valid.shape)
    violation = getattr(evaluation, "violation", None)
    if violation is not None:
        ok = ~valid & np.isfinite(violation)
        graded[ok] = 1.0 / (1.0 + violation[ok])
    return graded


def scale_fitness(raw: np.ndarray, multiple: float) -> np.ndarray:
    """Goldberg's linear fitness scaling ``F' = a F + b`` of the positive entries of ``raw``.

    Over the entries with ``F > 0`` (valid individuals; zeros stay zero): the mean is
    kept and the maximum becomes ``multiple * mean``; where that would drive the
    minimum below 0, the scaling is instead the steepest that maps the minimum to 0
    (still keeping the mean). ``raw: (P,)`` non-negative, returns ``(P,)``.
    """
    return _scale_fitness(np.asarray(raw, dtype=float), multiple)


def _scale_fitness(raw: np.ndarray, multiple: float) -> np.ndarray:
    """:func:`scale_fitness` of a float array ``raw: (P,)``."""
    live = raw > 0
    f = raw[live]
    if not f.size:
        return np.zeros_like(raw)
    # the mean as ndarray.mean computes it (the pairwise sum over the count), less overhead
    avg, f_max, f_min = float(f.sum()) / f.size, float(f.max()), float(f.min())
    if f_max - avg <= 1e-12 * abs(avg):
        return raw.copy()
    if f_min > (multiple * avg - f_max) / (multiple - 1.0):
        delta = f_max - avg
        a = (multiple - 1.0) * avg / delta
        b = avg * (f_max - multiple * avg) / delta
    else:
        delta = avg - f_min
        a = avg / delta
        b = -f_min * avg / delta
    if COMPILED:  # the same products and sums, compiled
        return ga_kernels.linear_scaled(raw, a, b)
    out = np.zeros_like(raw)
    out[live] = np.maximum(a * f + b, 0.0)
    return out


def stochastic_remainder_selection(
    fitness: np.ndarray, n: int, rng: np.random.Generator
) -> np.ndarray:
    """Indices ``(n,)`` into ``fitness: (P,)`` by stochastic remainder sampling w/o replacement.

    Expected copies ``e_i = n F_i / sum(F)`` (``F_i / mean(F)`` when ``n == P``):
    ``floor(e_i)`` copies deterministically, then the remaining places go to the
    fractional parts ``r_i = e_i - floor(e_i)``, each individual winning at most one
    extra copy, with probability exactly ``r_i``. The extra copies are drawn in one pass
    by systematic sampling over a random permutation (pointers spaced 1 apart over the
    fractional parts laid end to end), which fills the population exactly; Goldberg's
    sequential coin-flip loop has the same intent but slightly favours early and large
    fractions. All-zero fitness: ``n`` uniform random choices. Returned in random order.
    """
    fitness = np.asarray(fitness, dtype=float)
    if fitness.ndim != 1 or fitness.size == 0:
        raise SettingsError(f"fitness must be a non-empty (P,) array, got shape {fitness.shape}")
    if not np.all(np.isfinite(fitness)) or np.any(fitness < 0):
        raise SettingsError("fitness must be finite and >= 0 for selection")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise SettingsError(f"selection count n must be an integer >= 0, got {n!r}")
    return _select(fitness, n, rng)


def _select(fitness: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """:func:`stochastic_remainder_selection` of a checked ``fitness: (P,)``."""
    total = fitness.sum()
    if total <= 0:
        return rng.integers(0, fitness.size, size=n)
    if COMPILED:  # the same arithmetic and draws, compiled
        expected, counts = ga_kernels.remainder_counts(fitness, n, float(total))
        remaining = int(n - counts.sum())
        order = rng.permutation(fitness.size) if remaining > 0 else np.empty(0, np.int64)
        start = rng.random() if remaining > 0 else 0.0
        return rng.permutation(
            ga_kernels.remainder_winners(expected, counts, order, remaining, start)
        )
    expected = n * fitness / total
    counts = np.floor(expected).astype(np.int64)
    remaining = int(n - counts.sum())
    if remaining > 0:
        order = rng.permutation(fitness.size)
        edges = np.cumsum(expected[order] - counts[order])
        edges *= remaining / edges[-1]
        edges[-1] = remaining
        pointers = rng.random() + np.arange(remaining)
        winners = order[np.searchsorted(edges, pointers, side="right")]
        counts[winners] += 1
    return rng.permutation(np.repeat(np.arange(fitness.size), counts))


def immigrate(genomes: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Copy of ``genomes (n, L)`` with ``count`` random rows replaced by random genomes."""
    out = genomes.copy()
    _immigrate_into(out, count, rng)
    return out


def _immigrate_into(genomes: np.ndarray, count: int, rng: np.random.Generator) -> None:
    """:func:`immigrate` in place."""
    if count > 0:
        rows = rng.choice(genomes.shape[0], size=count, replace=False)
        genomes[rows] = rng.integers(0, 2, size=(count, genomes.shape[1]), dtype=np.uint8)


def single_point_crossover(
    genomes: np.ndarray, probability: float, rng: np.random.Generator
) -> np.ndarray:
    """Children ``(n, L)`` of the pairs (rows 0-1, 2-3, ...) of ``genomes (n, L)``.

    Each pair crosses with ``probability``: a cut ``c`` uniform in ``[1, L - 1]``, and
    the children are ``head_c(A) + tail_c(B)`` and ``head_c(B) + tail_c(A)``. An odd
    last row and uncrossed pairs pass unchanged. Pair the rows at random beforehand.
    """
    out = genomes.copy()
    _cross_in_place(out, probability, rng)
    return out


def _cross_in_place(genomes: np.ndarray, probability: float, rng: np.random.Generator) -> None:
    """:func:`single_point_crossover` in place: the crossed pairs swap their tails."""
    pairs, length = genomes.shape[0] // 2, genomes.shape[1]
    if pairs == 0 or length < 2:
        return
    crossed = rng.random(pairs) < probability
    cut = rng.integers(1, length, size=pairs)
    if _compiled_for(genomes):
        ga_kernels.cross_tails(genomes, crossed, cut)
        return
    first, second = genomes[0 : 2 * pairs : 2], genomes[1 : 2 * pairs : 2]  # views
    tail = (np.arange(length)[None, :] >= cut[:, None]) & crossed[:, None]
    heads = first.copy()
    np.copyto(first, second, where=tail)
    np.copyto(second, heads, where=tail)


def mutate(genomes: np.ndarray, probability: float, rng: np.random.Generator) -> np.ndarray:
    """Copy of ``genomes (n, L)`` with each bit flipped independently with ``probability``."""
    out = genomes.copy()
    _mutate_in_place(out, probability, rng)
    return out


def _mutate_in_place(genomes: np.ndarray, probability: float, rng: np.random.Generator) -> None:
    """:func:`mutate` in place."""
    draws = rng.random(genomes.shape)
    if _compiled_for(genomes):
        ga_kernels.flip_bits(genomes, draws, probability)
    else:
        genomes ^= (draws < probability).astype(genomes.dtype)


def _compiled_for(genomes: np.ndarray) -> bool:
    """Whether the compiled operators take ``genomes`` (numba there, C-ordered uint8)."""
    return COMPILED and genomes.dtype == np.uint8 and genomes.flags.c_contiguous


def next_population(
    genomes: np.ndarray,
    evaluation: Evaluation,
    settings: GeneticSettings,
    rng: np.random.Generator,
) -> np.ndarray:
    """The new ``(n, L)`` population from an evaluated one (sections 4b-4e)."""
    raw = fitness(evaluation, settings.penalty_fraction)
    return _breed(genomes, raw, settings, rng)


def _breed(
    genomes: np.ndarray, raw: np.ndarray, settings: GeneticSettings, rng: np.random.Generator
) -> np.ndarray:
    """:func:`next_population` from the raw fitness ``raw: (n,)`` (eq 42) of ``genomes``:
    the operators in place on the selected pool, no checks (the run's own inputs)."""
    scaled = _scale_fitness(raw, settings.scaling_multiple)
    pool = genomes[_select(scaled, genomes.shape[0], rng)]  # a copy, in random order: pairs
    _cross_in_place(pool, settings.crossover_probability, rng)
    _mutate_in_place(pool, settings.mutation_probability, rng)
    _immigrate_into(pool, settings.immigrant_count, rng)
    return pool


def run_genetic(
    objective: Objective,
    settings: GeneticSettings | None = None,
    *,
    initial: np.ndarray | None = None,
    **options: Unpack[RunOptions],
) -> OptimizerResult:
    """Minimise ``objective`` by the paper's GA; reproducible by ``settings.seed``.

    ``initial``: optional (M, D) parameter vectors (M <= population) that replace the
    first rows of the random initial population, at their nearest fixed-point values (the
    general method seeds its neutral motion; the paper's method passes none).

    ``should_stop()`` is asked before every population evaluation; when it returns
    True the run ends with ``cancelled=True`` and what it has. ``on_generation`` gets
    each generation's record right after its evaluation. ``keep``: size of the
    candidate archive. The archive is a record only (no elitism, as in the paper).
    """
    settings = GeneticSettings() if settings is None else settings
    if not isinstance(settings, GeneticSettings):
        raise SettingsError(f"settings must be GeneticSettings, got {type(settings).__name__}")
    search = SearchRun(objective, settings.penalty_fraction, **options)
    lower, upper = search.lower, search.upper
    rng = np.random.default_rng(settings.seed)
    n, bits = settings.population_size, settings.bits_per_parameter
    genomes = rng.integers(0, 2, size=(n, lower.size * bits), dtype=np.uint8)
    if initial is not None and len(initial):
        seeded = encode(np.asarray(initial, dtype=float)[:n], lower, upper, bits)
        genomes[: len(seeded)] = seeded
    decoder = _Decoder(lower, upper, bits)
    for generation in range(settings.generations):
        if search.stop_requested():
            break
        x = decoder(genomes)
        evaluation = search.evaluate(x)  # checked: float and bool arrays
        mask = usable(evaluation)
        search.archive.add(x, evaluation, mask)
        search.record(evaluation, mask=mask)
        if generation + 1 < settings.generations:
            raw = _fitness(evaluation, mask, settings.penalty_fraction)
            genomes = _breed(genomes, raw, settings, rng)
    return search.result()


__all__ = [
    "GeneticSettings",
    "decode",
    "encode",
    "fitness",
    "immigrate",
    "mutate",
    "next_population",
    "run_genetic",
    "scale_fitness",
    "single_point_crossover",
    "stochastic_remainder_selection",
]
