"""The GA's compiled bookkeeping (:mod:`mobman_ros.core.kernels.ga`) against the numpy it
replaces: equal to the bit (bytes compared, signed zeros included), and the same draws."""

from __future__ import annotations

import numpy as np
import pytest

from mobman_ros.core import kernels
from mobman_ros.core.backends import distinct_rows as _distinct_rows
from mobman_ros.core.kernels import ga
from mobman_ros.core.optimizers import genetic

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")


def test_distinct_rows_are_the_numpy_ones():
    """Repeated rows, ties in leading columns, and zeros of both signs (equal values)."""
    rng = np.random.default_rng(3)
    for _ in range(400):
        n, d = int(rng.integers(1, 90)), int(rng.integers(1, 10))
        x = rng.integers(-2, 3, (n, d)).astype(float) * rng.choice([1.0, 0.5], (n, d))
        x[rng.random((n, d)) < 0.1] = -0.0
        rows, inverse = ga.distinct_rows(x)
        expected_rows, expected_inverse = _distinct_rows(x)
        assert rows.tobytes() == expected_rows.tobytes()
        np.testing.assert_array_equal(inverse, expected_inverse)


def _bounds(rng: np.random.Generator, d: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of every magnitude, some of them zeros of either sign."""
    lower = rng.normal(size=d) * 10.0 ** rng.integers(-3, 4)
    upper = lower + rng.random(d) * 10.0 ** rng.integers(-3, 4)
    lower[rng.random(d) < 0.2] = -0.0
    upper[rng.random(d) < 0.2] = 0.0
    return np.minimum(lower, upper), upper


def test_decode_is_the_numpy_decode(monkeypatch):
    rng = np.random.default_rng(4)
    for _ in range(200):
        d, bits = int(rng.integers(1, 12)), int(rng.integers(1, 16))
        lower, upper = _bounds(rng, d)
        genomes = rng.integers(0, 2, (int(rng.integers(2, 60)), d * bits), dtype=np.uint8)
        genomes[0], genomes[-1] = 0, 1
        compiled = genetic.decode(genomes, lower, upper, bits)
        with monkeypatch.context() as patch:
            patch.setattr(genetic, "COMPILED", False)
            reference = genetic.decode(genomes, lower, upper, bits)
        assert compiled.tobytes() == reference.tobytes()


def test_selection_is_the_numpy_selection(monkeypatch):
    """The same indices and the generator left in the same state."""
    rng = np.random.default_rng(5)
    for case in range(1500):
        p, n = int(rng.integers(1, 80)), int(rng.integers(0, 120))
        fitness = rng.random(p) * 10.0 ** rng.integers(-5, 5)
        fitness[rng.random(p) < 0.3] = 0.0
        if case % 7 == 0:
            fitness[:] = 1.0  # every expectation integral: nothing left to draw
        first, second = np.random.default_rng(case), np.random.default_rng(case)
        compiled = genetic.stochastic_remainder_selection(fitness, n, first)
        with monkeypatch.context() as patch:
            patch.setattr(genetic, "COMPILED", False)
            reference = genetic.stochastic_remainder_selection(fitness, n, second)
        np.testing.assert_array_equal(compiled, reference)
        assert first.random() == second.random()


@pytest.mark.parametrize("operator", ["single_point_crossover", "mutate"])
def test_crossover_and_mutation_are_the_numpy_ones(monkeypatch, operator):
    """Odd and even populations, every probability: the same children, the same draws."""
    rng = np.random.default_rng(6)
    for case in range(300):
        genomes = rng.integers(0, 2, (int(rng.integers(1, 40)), int(rng.integers(1, 60))))
        genomes = genomes.astype(np.uint8)
        probability = float(rng.choice([0.0, 0.03, 0.5, 0.8, 1.0]))
        first, second = np.random.default_rng(case), np.random.default_rng(case)
        compiled = getattr(genetic, operator)(genomes, probability, first)
        with monkeypatch.context() as patch:
            patch.setattr(genetic, "COMPILED", False)
            reference = getattr(genetic, operator)(genomes, probability, second)
        np.testing.assert_array_equal(compiled, reference)
        assert compiled.dtype == reference.dtype and first.random() == second.random()


def test_fitness_is_the_numpy_fitness(monkeypatch):
    """Valid, torque-violating, graded and ungraded invalid individuals; ties and zeros."""
    rng = np.random.default_rng(8)
    for case in range(600):
        p = int(rng.integers(1, 60))
        cost = rng.integers(0, 5, p) * 10.0 ** rng.integers(-3, 4) + rng.random(p) * (case % 2)
        cost[rng.random(p) < 0.1] = np.nan
        violation = rng.random(p) * 10.0 ** rng.integers(-3, 4)
        violation[rng.random(p) < 0.1] = np.inf
        evaluation = genetic.Evaluation(
            cost=cost,
            valid=rng.random(p) < 0.6,
            torque_ok=rng.random(p) < 0.8,
            violation=None if case % 3 == 0 else violation,
        )
        compiled = genetic.fitness(evaluation, 0.05)
        with monkeypatch.context() as patch:
            patch.setattr(genetic, "COMPILED", False)
            reference = genetic.fitness(evaluation, 0.05)
        assert compiled.tobytes() == reference.tobytes()


def test_scaling_is_the_numpy_scaling(monkeypatch):
    """Both of Goldberg's cases, all-equal and all-zero fitness."""
    rng = np.random.default_rng(9)
    for case in range(600):
        raw = rng.random(int(rng.integers(1, 60))) * 10.0 ** rng.integers(-4, 5)
        raw[rng.random(raw.size) < 0.3] = 0.0
        if case % 5 == 0:
            raw[raw > 0] = raw.max()  # no spread
        if case % 7 == 0:
            raw[: raw.size // 2] = raw.max() * rng.random() * 1e-3  # a low tail
        multiple = float(rng.choice([1.2, 2.0, 5.0]))
        compiled = genetic.scale_fitness(raw, multiple)
        with monkeypatch.context() as patch:
            patch.setattr(genetic, "COMPILED", False)
            reference = genetic.scale_fitness(raw, multiple)
        assert compiled.tobytes() == reference.tobytes()
