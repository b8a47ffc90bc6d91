"""The optimizers on synthetic objectives: the GA's operators, its runs, random search."""

import math

import numpy as np
import pytest

from mobman_ros.core.errors import SettingsError
from mobman_ros.core.optimizers import (
    OPTIMIZERS,
    Evaluation,
    GeneticSettings,
    cost_ceiling,
    penalised_cost,
    run_genetic,
    run_random_search,
    run_seeded_cmaes,
    stochastic_remainder_selection,
)
from mobman_ros.core.optimizers.base import CandidateArchive, SearchRun, joined
from mobman_ros.core.optimizers.genetic import (
    decode,
    encode,
    fitness,
    immigrate,
    mutate,
    scale_fitness,
    single_point_crossover,
)

OPTIMUM = np.array([1.3, -2.1, 0.7, 3.2])


class ShiftedQuadratic:
    """``|x - optimum|^2`` on [-5, 5]^4; invalid where x0 > 4 (cost nan there);
    torques break where ``torque_breaks(x)``. Records every batch it is given."""

    def __init__(self, optimum=OPTIMUM, torque_breaks=None, invalid=True):
        self.lower = np.full(4, -5.0)
        self.upper = np.full(4, 5.0)
        self.optimum = np.asarray(optimum, dtype=float)
        self.torque_breaks = torque_breaks
        self.invalid = invalid
        self.batches = []
        self.violator_costs = []

    def evaluate(self, x):
        self.batches.append(x.copy())
        cost = ((x - self.optimum) ** 2).sum(axis=1)
        valid = x[:, 0] <= 4.0 if self.invalid else np.ones(len(x), bool)
        torque_ok = np.ones(len(x), bool)
        if self.torque_breaks is not None:
            torque_ok = ~self.torque_breaks(x)
            self.violator_costs.extend(cost[valid & ~torque_ok].tolist())
        return Evaluation(cost=np.where(valid, cost, np.nan), valid=valid, torque_ok=torque_ok)


class NothingValid:
    lower = np.zeros(2)
    upper = np.ones(2)

    def evaluate(self, x):
        n = len(x)
        return Evaluation(np.full(n, np.inf), np.zeros(n, bool), np.ones(n, bool))


def _stop_after(allowed):
    """A should_stop that lets ``allowed`` evaluations happen, then asks to stop."""
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > allowed

    return stop


def _history_rows(result):
    return [
        (h.generation, h.best_cost, h.mean_cost, h.best_so_far, h.valid_count, h.evaluations)
        for h in result.history
    ]


# --- decoding (eq 40) ----------------------------------------------------------------


def test_decode_ends_and_a_hand_computed_middle():
    lower, upper = np.array([-5.0, 0.0, 2.0]), np.array([5.0, 1.0, 3.0])
    zeros = np.zeros((1, 30), np.uint8)
    ones = np.ones((1, 30), np.uint8)
    np.testing.assert_array_equal(decode(zeros, lower, upper, 10)[0], lower)
    np.testing.assert_array_equal(decode(ones, lower, upper, 10)[0], upper)
    # plain binary, MSB first: 1000000000 = 512, 0000000011 = 3, 1111111110 = 1022
    bits = "100000000000000000111111111110"
    genome = np.array([[int(b) for b in bits]], np.uint8)
    expected = [-5.0 + 10.0 * 512 / 1023, 3 / 1023, 2.0 + 1022 / 1023]
    np.testing.assert_allclose(decode(genome, lower, upper, 10)[0], expected, rtol=0, atol=1e-12)


def test_encode_inverts_decode_within_half_a_step():
    rng = np.random.default_rng(1)
    lower, upper = np.array([-5.0, 0.0]), np.array([5.0, 0.5])
    x = lower + (upper - lower) * rng.random((200, 2))
    back = decode(encode(x, lower, upper, 8), lower, upper, 8)
    step = (upper - lower) / 255
    assert np.all(np.abs(back - x) <= step / 2 + 1e-12)
    genomes = rng.integers(0, 2, (50, 16), dtype=np.uint8)
    np.testing.assert_array_equal(
        encode(decode(genomes, lower, upper, 8), lower, upper, 8), genomes
    )


# --- selection -----------------------------------------------------------------------


@pytest.mark.parametrize("n", [8, 13])
def test_remainder_selection_floor_counts_and_mean_counts(n):
    fit = np.array([3.0, 0.0, 1.5, 0.7, 2.2, 0.0, 0.35, 1.25])
    expected = n * fit / fit.sum()
    floors = np.floor(expected)
    frac = expected - floors
    rng = np.random.default_rng(7)
    trials = 20_000
    counts = np.empty((trials, fit.size))
    for k in range(trials):
        chosen = stochastic_remainder_selection(fit, n, rng)
        assert chosen.shape == (n,)
        counts[k] = np.bincount(chosen, minlength=fit.size)
    assert np.all(counts >= floors)  # floor(e_i) copies in every trial
    assert np.all(counts <= floors + 1)  # at most one extra copy (without replacement)
    assert np.all(counts[:, fit == 0] == 0)  # zero fitness never chosen
    assert np.all(counts.sum(axis=1) == n)
    # extra copy ~ Bernoulli(frac): the mean over trials has std sqrt(frac (1 - frac) / T)
    tolerance = 5 * np.sqrt(frac * (1 - frac) / trials) + 1e-9
    assert np.all(np.abs(counts.mean(axis=0) - expected) <= tolerance)


def test_remainder_selection_all_zero_is_uniform_and_bad_fitness_refused():
    rng = np.random.default_rng(3)
    chosen = np.concatenate(
        [stochastic_remainder_selection(np.zeros(5), 10, rng) for _ in range(4000)]
    )
    share = np.bincount(chosen, minlength=5) / chosen.size
    assert np.all(np.abs(share - 0.2) <= 5 * math.sqrt(0.2 * 0.8 / chosen.size))
    with pytest.raises(SettingsError, match="fitness"):
        stochastic_remainder_selection(np.array([1.0, -0.5]), 2, rng)
    with pytest.raises(SettingsError, match="fitness"):
        stochastic_remainder_selection(np.array([1.0, np.nan]), 2, rng)


# --- fitness (eq 42) and scaling --------------------------------------------------------


def test_fitness_penalty_and_invalid():
    evaluation = Evaluation(
        cost=np.array([1.0, 2.0, 2.0, 5.0, np.nan, 5.0]),
        valid=np.array([True, True, True, True, False, True]),
        torque_ok=np.array([True, True, False, True, True, False]),
    )
    f = fitness(evaluation, 0.05)
    f_max = 1.01 / 0.95 * 5.0
    assert cost_ceiling(evaluation.cost, evaluation.valid, 0.05) == pytest.approx(f_max)
    np.testing.assert_allclose(
        f, [f_max - 1, f_max - 2, 0.95 * f_max - 2, f_max - 5, 0.0, 0.95 * f_max - 5]
    )
    assert f[4] == 0.0
    assert f[2] < f[1]  # a torque violator below an equal-cost non-violator
    assert np.all(f[evaluation.valid] > 0)  # even the costliest violator


def test_fitness_all_invalid_is_zero():
    evaluation = Evaluation(np.full(3, np.nan), np.zeros(3, bool), np.ones(3, bool))
    np.testing.assert_array_equal(fitness(evaluation, 0.05), np.zeros(3))


@pytest.mark.parametrize("raw", [[0.0, 10.5, 11.0, 12.0, 13.0], [1.0, 10.0, 10.0, 10.0, 0.0]])
def test_scaling_keeps_mean_order_and_zeros(raw):
    raw = np.array(raw)
    scaled = scale_fitness(raw, 2.0)
    live = raw > 0
    assert scaled.mean() == pytest.approx(raw.mean())
    assert scaled[live].mean() == pytest.approx(raw[live].mean())
    assert np.all(scaled >= 0) and np.all(scaled[~live] == 0)
    order = np.argsort(raw[live], kind="stable")
    assert np.all(np.diff(scaled[live][order]) >= -1e-12)


def test_scaling_branches_by_hand():
    scaled = scale_fitness(np.array([10.5, 11.0, 12.0, 13.0]), 2.0)
    assert scaled.max() == pytest.approx(2.0 * 11.625)  # max -> C * mean
    scaled = scale_fitness(np.array([1.0, 10.0, 10.0, 10.0]), 2.0)
    assert scaled.min() == pytest.approx(0.0, abs=1e-12)  # would go negative: min -> 0
    assert scaled.max() < 2.0 * 7.75


# --- crossover, mutation, immigration ---------------------------------------------------


def test_mutation_flip_rate():
    rng = np.random.default_rng(11)
    genomes = rng.integers(0, 2, (2000, 100), dtype=np.uint8)
    mutated = mutate(genomes, 0.03, rng)
    rate = (mutated != genomes).mean()
    assert abs(rate - 0.03) <= 5 * math.sqrt(0.03 * 0.97 / genomes.size)
    assert set(np.unique(mutated)) <= {0, 1}


def test_crossover_children_are_head_of_one_parent_and_tail_of_the_other():
    rng = np.random.default_rng(5)
    pairs, length = 1000, 40
    first = rng.integers(0, 2, (pairs, length), dtype=np.uint8)
    parents = np.empty((2 * pairs, length), np.uint8)
    parents[0::2], parents[1::2] = first, 1 - first  # complementary: every cut visible
    children = single_point_crossover(parents, 0.8, rng)
    cuts = []
    for k in range(pairs):
        a, b = parents[2 * k], parents[2 * k + 1]
        c0, c1 = children[2 * k], children[2 * k + 1]
        if np.array_equal(c0, a) and np.array_equal(c1, b):
            continue
        found = [
            c
            for c in range(1, length)
            if np.array_equal(c0, np.r_[a[:c], b[c:]]) and np.array_equal(c1, np.r_[b[:c], a[c:]])
        ]
        assert len(found) == 1, f"pair {k} is not a single-point crossover"
        cuts.append(found[0])
    assert abs(len(cuts) / pairs - 0.8) <= 5 * math.sqrt(0.8 * 0.2 / pairs)
    assert min(cuts) >= 1 and max(cuts) <= length - 1
    # odd row count: the last row passes unchanged
    odd = rng.integers(0, 2, (5, 12), dtype=np.uint8)
    np.testing.assert_array_equal(single_point_crossover(odd, 1.0, rng)[4], odd[4])


def test_immigration_replaces_exactly_count_rows():
    rng = np.random.default_rng(2)
    population = np.zeros((50, 40), np.uint8)
    out = immigrate(population, 5, rng)
    assert int(np.any(out != 0, axis=1).sum()) == 5
    assert GeneticSettings().immigrant_count == 5


# --- ranking and archive --------------------------------------------------------------


def test_penalised_cost_and_archive_ranking():
    key = penalised_cost(
        np.array([1.0, 0.5, 0.2, np.nan]),
        np.array([True, True, False, True]),
        np.array([True, False, True, True]),
        0.75,
    )
    np.testing.assert_array_equal(key, [1.0, 1.25, np.inf, np.inf])
    archive = CandidateArchive(dimension=1, keep=3, penalty_fraction=0.05)
    x = np.array([[0.1], [0.2], [0.3], [0.4]])
    archive.add(
        x,
        Evaluation(
            np.array([1.0, 0.5, 10.0, 3.0]), np.ones(4, bool), np.array([True, False, True, True])
        ),
    )
    archive.add(
        x[:2], Evaluation(np.array([1.0, 0.5]), np.ones(2, bool), np.array([True, False]))
    )  # seen again: no duplicates
    # run f_max = 1.01 / 0.95 * 10, penalty = 0.05 f_max = 0.5316: 0.5 + 0.53 > 1.0
    ranked = archive.ranked()
    assert [c.cost for c in ranked] == [1.0, 0.5, 3.0]
    assert [c.torque_ok for c in ranked] == [True, False, True]


def test_a_search_run_counts_records_announces_and_stops():
    objective = ShiftedQuadratic()
    announced, answers = [], iter([False, True])
    search = SearchRun(
        objective, 0.05, on_generation=announced.append, should_stop=lambda: next(answers), keep=2
    )
    assert not search.stop_requested()
    x = np.array([OPTIMUM, OPTIMUM + 1.0, np.full(4, 4.5)])  # the last is invalid (x0 > 4)
    evaluation = search.evaluate(x)
    assert search.evaluations == 3 and evaluation.cost.shape == (3,)
    search.archive.add(x, evaluation)
    record = search.record(evaluation)
    assert announced == [record] and record.generation == 0 and record.valid_count == 2
    assert record.best_cost == 0.0 and record.evaluations == 3
    search.record(joined([evaluation, evaluation]), announce=False)
    assert len(search.history) == 2 and announced == [record]
    assert search.history[1].valid_count == 4
    assert search.stop_requested() and search.cancelled
    result = search.result()
    assert result.cancelled and result.evaluations == 3 and len(result.candidates) == 2
    assert result.best.cost == 0.0 and result.history == search.history


# --- the GA -----------------------------------------------------------------------------


def test_genetic_default_budget_history_and_bounds():
    objective = ShiftedQuadratic(torque_breaks=lambda x: x[:, 1] < -4.0)
    seen = []
    result = run_genetic(objective, GeneticSettings(), on_generation=seen.append)
    assert result.evaluations == 2000 and not result.cancelled
    assert len(objective.batches) == 40 and all(b.shape == (50, 4) for b in objective.batches)
    every = np.concatenate(objective.batches)
    assert np.all(every >= -5.0) and np.all(every <= 5.0)
    assert len(result.history) == 40 and seen == result.history
    assert [h.generation for h in result.history] == list(range(40))
    assert [h.evaluations for h in result.history] == list(range(50, 2001, 50))
    assert 1 <= len(result.candidates) <= 10
    assert result.best is result.candidates[0]
    assert result.best.cost == result.history[-1].best_so_far
    xs = np.array([c.x for c in result.candidates])
    assert len(np.unique(xs, axis=0)) == len(xs)  # distinct
    assert np.all(xs[:, 0] <= 4.0)  # valid only
    costs = [c.cost + (0 if c.torque_ok else 1e9) for c in result.candidates]
    assert costs == sorted(costs)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_genetic_reaches_near_the_optimum(seed):
    result = run_genetic(ShiftedQuadratic(), GeneticSettings(seed=seed))
    # initial random best is a few units away; the 10-bit grid step is 0.0098
    assert result.best.cost < 1.0
    assert result.best.cost < result.history[0].best_cost / 2
    best = np.array([h.best_cost for h in result.history])
    np.testing.assert_array_equal(
        [h.best_so_far for h in result.history], np.minimum.accumulate(best)
    )


def test_genetic_beats_random_search_on_average():
    seeds = range(5)
    ga = [run_genetic(ShiftedQuadratic(), GeneticSettings(seed=s)).best.cost for s in seeds]
    rs = [run_random_search(ShiftedQuadratic(), seed=s).best.cost for s in seeds]
    assert np.mean(ga) < np.mean(rs)


def test_genetic_prefers_torque_abiding_over_cheaper_violators():
    objective = ShiftedQuadratic(
        optimum=[-1.0, 1.0, 1.0, 1.0], torque_breaks=lambda x: x[:, 0] < 0.0
    )
    result = run_genetic(objective, GeneticSettings(seed=0))
    assert result.best.torque_ok and result.best.x[0] >= 0.0
    assert min(objective.violator_costs) < result.best.cost  # ranked after, by the penalty


def test_genetic_is_reproducible_by_seed():
    a = run_genetic(ShiftedQuadratic(), GeneticSettings(seed=4, generations=10))
    b = run_genetic(ShiftedQuadratic(), GeneticSettings(seed=4, generations=10))
    c = run_genetic(ShiftedQuadratic(), GeneticSettings(seed=5, generations=10))
    assert _history_rows(a) == _history_rows(b)
    np.testing.assert_array_equal([k.x for k in a.candidates], [k.x for k in b.candidates])
    assert _history_rows(a) != _history_rows(c)


def test_genetic_cancel_stops_before_the_next_evaluation():
    objective = ShiftedQuadratic()
    result = run_genetic(objective, GeneticSettings(), should_stop=_stop_after(3))
    assert result.cancelled and result.evaluations == 150
    assert len(result.history) == 3 and len(objective.batches) == 3
    at_once = run_genetic(ShiftedQuadratic(), should_stop=lambda: True)
    assert at_once.cancelled and at_once.best is None and at_once.evaluations == 0


def test_genetic_with_nothing_valid():
    result = run_genetic(NothingValid(), GeneticSettings(generations=3, population_size=6))
    assert result.best is None and result.candidates == []
    assert all(h.valid_count == 0 and math.isnan(h.best_cost) for h in result.history)
    assert result.evaluations == 18


# --- settings ----------------------------------------------------------------------------


def test_settings_defaults_round_trip_and_refusals():
    settings = GeneticSettings()
    assert (settings.population_size, settings.generations) == (50, 40)
    assert GeneticSettings.from_dict(settings.to_dict()) == settings
    assert GeneticSettings.from_dict({"population_size": 20.0}).population_size == 20
    with pytest.raises(SettingsError, match="unknown ga parameter.*popsize"):
        GeneticSettings.from_dict({"popsize": 10})
    bad = {
        "population_size": 1,
        "generations": 0,
        "crossover_probability": 1.5,
        "mutation_probability": -0.1,
        "bits_per_parameter": 40,
        "immigration_fraction": 2.0,
        "scaling_multiple": 1.0,
        "penalty_fraction": 1.0,
        "seed": -1,
    }
    for name, value in bad.items():
        with pytest.raises(SettingsError, match=f"ga.{name} must be"):
            GeneticSettings(**{name: value})
    with pytest.raises(SettingsError, match="ga.population_size"):
        GeneticSettings(population_size=True)
    with pytest.raises(SettingsError, match="ga.generations"):
        GeneticSettings(generations=2.5)


def test_bad_objective_bounds_refused():
    objective = ShiftedQuadratic()
    objective.upper = objective.upper.copy()
    objective.upper[2] = -6.0
    with pytest.raises(SettingsError, match="lower <= upper"):
        run_genetic(objective)


# --- random search and registry ----------------------------------------------------------


def test_random_search_budget_batches_and_cancel():
    objective = ShiftedQuadratic()
    result = run_random_search(objective, evaluations=130, batch_size=50, seed=1)
    assert result.evaluations == 130 and not result.cancelled
    assert [len(b) for b in objective.batches] == [50, 50, 30]
    assert [h.evaluations for h in result.history] == [50, 100, 130]
    every = np.concatenate(objective.batches)
    assert np.all(every >= -5.0) and np.all(every <= 5.0)
    assert result.best.cost == min(h.best_cost for h in result.history)
    again = run_random_search(ShiftedQuadratic(), evaluations=130, batch_size=50, seed=1)
    assert _history_rows(again) == _history_rows(result)
    stopped = run_random_search(ShiftedQuadratic(), should_stop=_stop_after(2))
    assert stopped.cancelled and stopped.evaluations == 100
    with pytest.raises(SettingsError, match="batch_size"):
        run_random_search(objective, batch_size=0)


def test_registry():
    assert OPTIMIZERS == {
        "genetic": run_genetic,
        "cmaes": run_seeded_cmaes,
        "random": run_random_search,
    }
    result = OPTIMIZERS["random"](ShiftedQuadratic(), evaluations=60)
    assert result.evaluations == 60


def _reference_archive(batches, keep):
    """The archive's rule in plain numpy, per torque group: the first occurrence of each
    distinct row (numpy's unique), sorted by cost then row, cut to ``keep``, batch by batch."""
    kept = {ok: (np.empty((0, 3)), np.empty(0)) for ok in (True, False)}
    for x, evaluation in batches:
        for ok in (True, False):
            rows = evaluation.valid & (evaluation.torque_ok == ok)
            xs = np.concatenate([kept[ok][0], x[rows]])
            cs = np.concatenate([kept[ok][1], evaluation.cost[rows]])
            first = np.unique(xs, axis=0, return_index=True)[1]
            order = first[np.argsort(cs[first], kind="stable")][:keep]
            kept[ok] = (xs[order], cs[order])
    return kept


def test_archive_keeps_what_the_plain_numpy_rule_keeps():
    """Rows repeat within and across batches, costs tie: the same rows, costs and order."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        keep = int(rng.integers(1, 12))
        archive = CandidateArchive(dimension=3, keep=keep, penalty_fraction=0.05)
        pool = rng.integers(0, 3, (30, 3)).astype(float)
        prices = rng.integers(0, 4, 30).astype(float)  # one cost per distinct row: ties
        batches = []
        for _ in range(int(rng.integers(1, 6))):
            pick = rng.integers(0, 30, int(rng.integers(1, 20)))
            evaluation = Evaluation(
                prices[pick], rng.random(pick.size) < 0.8, rng.random(pick.size) < 0.7
            )
            batches.append((pool[pick], evaluation))
            archive.add(pool[pick], evaluation)
        expected = _reference_archive(batches, keep)
        for ok in (True, False):
            xs, cs = archive._group(ok)
            np.testing.assert_array_equal(xs, expected[ok][0])
            np.testing.assert_array_equal(cs, expected[ok][1])
