"""The genetic algorithm's deterministic per-generation bookkeeping, compiled.

Each function is the numpy code named in its docstring, operation for operation:
comparisons and integer work (distinct rows, crossover, mutation, the selection's counts
and pointer search), or the same IEEE operations in the same order, never fused
(decode's fixed-point values, the selection's expectations and cumulative fractions,
eq 42's fitness, the linear scaling), so the results are equal to the bit;
``test/core/test_ga_kernels.py`` compares them byte for byte with the numpy path, which
stays the fallback without numba. Sums that numpy computes pairwise (``ndarray.sum``)
stay with numpy, as do the random draws: these functions only consume what the caller's
``numpy.random.Generator`` drew.
"""

from __future__ import annotations

import math

import numpy as np

from mobman_ros.core.kernels.jit import jit


@jit
def _row_less(x: np.ndarray, a: int, b: int) -> bool:
    """Row ``a`` of ``x`` before row ``b`` in lexicographic order (``np.lexsort``'s)."""
    for k in range(x.shape[1]):
        if x[a, k] != x[b, k]:
            return x[a, k] < x[b, k]
    return False


@jit
def lexicographic_order(x: np.ndarray) -> np.ndarray:
    """``np.lexsort(x.T[::-1])`` of ``x: (N, D)`` float (no nan): a stable merge sort."""
    n = x.shape[0]
    order = np.arange(n)
    spare = np.empty(n, dtype=np.int64)
    width = 1
    while width < n:
        for lo in range(0, n, 2 * width):
            mid, hi = min(lo + width, n), min(lo + 2 * width, n)
            i, j, k = lo, mid, lo
            while i < mid and j < hi:
                if _row_less(x, order[j], order[i]):  # strictly before: stable
                    spare[k] = order[j]
                    j += 1
                else:
                    spare[k] = order[i]
                    i += 1
                k += 1
            spare[k : k + mid - i] = order[i:mid]
            k += mid - i
            spare[k : k + hi - j] = order[j:hi]
        order, spare = spare, order
        width *= 2
    return order


@jit
def distinct_rows(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of ``x: (N, D)`` in lexicographic order (each the first of its
    copies) and per row of x the index of its copy among them: what
    ``backends.distinct_rows`` computes with numpy."""
    n, d = x.shape
    order = lexicographic_order(x)
    inverse = np.empty(n, dtype=np.int64)
    first = np.empty(n, dtype=np.int64)
    count = 0
    for i in range(n):
        if i == 0 or _row_less(x, order[i - 1], order[i]):
            first[count] = order[i]
            count += 1
        inverse[order[i]] = count - 1
    rows = np.empty((count, d))
    for j in range(count):
        rows[j] = x[first[j]]
    return rows, inverse


@jit
def decode_genomes(
    genomes: np.ndarray, lower: np.ndarray, upper: np.ndarray, bits: int
) -> np.ndarray:
    """``genetic.decode`` before its clip: ``k`` the MSB-first integer of each ``bits`` bits
    (exact), ``t = k / (2**bits - 1)``, ``lower (1 - t) + upper t``. ``(n, D)`` float. (The
    caller clips with ``np.clip``, whose choice between equal zeros of opposite signs
    depends on numpy's inner loop.)"""
    n, dimension = genomes.shape[0], lower.size
    top = 2.0**bits - 1.0
    out = np.empty((n, dimension))
    for i in range(n):
        for d in range(dimension):
            k = 0
            for b in range(d * bits, (d + 1) * bits):
                k = 2 * k + genomes[i, b]
            t = k / top
            head = lower[d] * (1.0 - t)
            tail = upper[d] * t
            out[i, d] = head + tail
    return out


@jit
def remainder_counts(fitness: np.ndarray, n: int, total: float) -> tuple[np.ndarray, np.ndarray]:
    """Expected copies ``n * fitness / total`` and their floors (int64), ``(P,)`` each."""
    expected = np.empty(fitness.size)
    counts = np.empty(fitness.size, dtype=np.int64)
    for i in range(fitness.size):
        expected[i] = n * fitness[i] / total
        counts[i] = math.floor(expected[i])
    return expected, counts


@jit
def remainder_winners(
    expected: np.ndarray, counts: np.ndarray, order: np.ndarray, remaining: int, start: float
) -> np.ndarray:
    """``counts`` after the systematic draw of ``remaining`` extra copies, then repeated:
    ``np.repeat(np.arange(P), counts)``. The draw is ``genetic._select``'s: the fractional
    parts in ``order`` laid end to end (``np.cumsum``, rescaled to end at ``remaining``),
    pointers ``start + 0, 1, ...``, each winning the part it falls in (``searchsorted``,
    side right), a part winning once however many pointers fall in it; ``order`` unused
    when ``remaining`` is 0."""
    size = counts.size
    if remaining > 0:
        edges = np.empty(size)
        running = 0.0
        for i in range(size):
            running += expected[order[i]] - counts[order[i]]
            edges[i] = running
        scale = remaining / edges[size - 1]
        for i in range(size):
            edges[i] *= scale
        edges[size - 1] = remaining
        won = np.zeros(size, dtype=np.bool_)
        slot = 0
        for p in range(remaining):
            pointer = start + p
            while slot < size and edges[slot] <= pointer:
                slot += 1
            if slot < size:
                won[order[slot]] = True
        for i in range(size):
            counts[i] += won[i]
    out = np.empty(counts.sum(), dtype=np.int64)
    k = 0
    for i in range(size):
        for _ in range(counts[i]):
            out[k] = i
            k += 1
    return out


@jit
def cross_tails(genomes: np.ndarray, crossed: np.ndarray, cut: np.ndarray) -> None:
    """``genetic.single_point_crossover`` in place on ``genomes (n, L)``: pair ``p`` (rows
    ``2p, 2p + 1``) swaps its columns from ``cut[p]`` on where ``crossed[p]``."""
    for p in range(crossed.size):
        if crossed[p]:
            a, b = 2 * p, 2 * p + 1
            for c in range(cut[p], genomes.shape[1]):
                genomes[a, c], genomes[b, c] = genomes[b, c], genomes[a, c]


@jit
def flip_bits(genomes: np.ndarray, draws: np.ndarray, probability: float) -> None:
    """``genetic.mutate`` in place: bit ``(i, j)`` flipped where ``draws[i, j] < probability``."""
    for i in range(genomes.shape[0]):
        for j in range(genomes.shape[1]):
            if draws[i, j] < probability:
                genomes[i, j] ^= 1


@jit
def graded_fitness(
    cost: np.ndarray,
    valid: np.ndarray,
    torque_ok: np.ndarray,
    violation: np.ndarray,
    graded_by_violation: bool,
    f_max: float,
    penalty: float,
) -> np.ndarray:
    """``genetic._fitness`` after its ``f_max``, ``(P,)``: ``f_max - cost`` (less ``penalty``
    where a torque bound breaks) for the valid, ``0.5 F_min / (1 + violation)`` for the
    invalid with a finite violation when ``graded_by_violation``, 0 for the others."""
    size = cost.size
    raw = np.zeros(size)
    graded = np.zeros(size)
    least = np.inf
    any_graded = False
    for i in range(size):
        if valid[i]:
            value = f_max - cost[i]
            if not torque_ok[i]:
                value -= penalty
            raw[i] = value
            least = min(least, value)
        elif graded_by_violation and np.isfinite(violation[i]):
            graded[i] = 1.0 / (1.0 + violation[i])
            any_graded = any_graded or graded[i] != 0.0
    if any_graded:
        floor = 0.5 * least
        for i in range(size):
            if not valid[i]:
                raw[i] = floor * graded[i]
    return raw


@jit
def linear_scaled(raw: np.ndarray, a: float, b: float) -> np.ndarray:
    """``genetic.scale_fitness``'s last step, ``(P,)``: ``max(a F + b, 0)`` where ``F > 0``,
    0 elsewhere (``a > 0``, so ``a F + b`` is never -0 and the max's rule on equal zeros
    does not arise)."""
    out = np.zeros(raw.size)
    for i in range(raw.size):
        if raw[i] > 0:
            value = a * raw[i]
            value = value + b
            out[i] = value if value > 0.0 else 0.0
    return out
