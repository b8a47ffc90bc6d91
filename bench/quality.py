"""Row 4: solution quality at an equal evaluation budget, the paper's GA against its peers.

Every method drives the same :class:`~mobman_ros.core.problem.PlanningProblem` through a
:class:`Recorder` that counts evaluations and keeps the best *feasible* cost seen (valid
and within the torque bounds: a plan one would execute). Methods:

* ``genetic``: the paper's GA (section 4; population 50, 40 generations = 2,000);
* ``bench_cmaes``: the bench's own CMA-ES (bench/cmaes.py: IPOP restarts, each run from
  the best of 100 uniform scouts, sigma0 = 0.15 of the box);
* ``cmaes``: CMA-ES from the ``cma`` package, library defaults (population 8 in 4-D,
  sigma0 = 0.3 of the box), bounded by its ``BoundTransform`` in coordinates scaled to
  the box, restarted with a doubled population while budget remains (IPOP);
* ``deap``: DEAP's standard GA, ``eaSimple`` with the tutorial operators (two-point
  crossover 0.5, bit-flip mutation 0.2 with 0.05 per bit, tournament of 3, population 50)
  on the same 40-bit genome (eq 40's decoding), fitness evaluated batch-wise through
  ``toolbox.map``;
* ``random``: uniform random search (core/optimizers/random_search.py).

Two figures per run: the best feasible via-point cost (what every optimizer minimises),
and the best *publishable* cost: the cheapest evaluated individual whose finely sampled
plan passes the planner's checks (what ``plan_scenario`` would publish; see
:meth:`Recorder.publishable`). They differ where the cheapest individuals lean on eq-41
regenerations.

CMA-ES and DEAP minimise the GA's ranking key (optimizers/base.py ``penalised_cost``: the
cost, plus ``f_p = f_max / 20`` of the batch when a torque bound breaks, worst when
invalid). "Best known" is the best of one run with 50 times the budget per method (cached
in ``runs/bench``) and of every budget run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import random
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bench.cmaes import run_cmaes
from mobman_ros.core.optimizers.base import Candidate, Evaluation, cost_ceiling, penalised_cost
from mobman_ros.core.optimizers.genetic import decode, run_genetic
from mobman_ros.core.optimizers.random_search import run_random_search
from mobman_ros.core.planner import build_plan, publication_problems
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import Scenario

WORST = 1e30  # the key of an invalid individual for optimizers that need finite values
PENALTY_FRACTION = 0.05  # eq 42: f_p = f_max / 20, as the GA's default
VERSION = 4  # bump when a method changes: invalidates the best-known cache


class BudgetSpent(Exception):
    """Raised inside an optimizer's evaluation once the budget is used up."""


class Recorder:
    """The objective every method sees: counts evaluations, keeps the best feasible cost."""

    def __init__(self, problem: PlanningProblem, budget: int) -> None:
        self.problem = problem
        self.lower, self.upper = problem.lower, problem.upper
        self.budget = budget
        self.count = 0
        self.best = math.inf
        self.best_x: np.ndarray | None = None
        self._records: list[tuple[np.ndarray, ...]] = []

    @property
    def remaining(self) -> int:
        return self.budget - self.count

    def evaluate(self, x: np.ndarray) -> Evaluation:
        x = np.clip(np.atleast_2d(np.asarray(x, dtype=float)), self.lower, self.upper)
        out = self.problem.evaluate(x)
        self.count += len(x)
        feasible = out.valid & out.torque_ok & np.isfinite(out.cost)
        if feasible.any():
            i = int(np.argmin(np.where(feasible, out.cost, np.inf)))
            if out.cost[i] < self.best:
                self.best, self.best_x = float(out.cost[i]), x[i].copy()
        self._records.append((x, out.cost, feasible, out.regenerated))
        return out

    def publishable(self, tries: int = 20) -> float:
        """Cost of the cheapest evaluated individual whose sampled plan passes the planner's
        checks (MODEL.md invariants, as plan_scenario requires before publishing).

        Checked in order of cost: the ``tries`` cheapest feasible individuals and the
        ``tries`` cheapest among those without eq-41 regenerations (the planner's own
        checking order prefers those: regenerated via-points make the sampled joints
        wiggle, which the derivative checks reject). inf when none passes.
        """
        if not self._records:
            return math.inf
        x, cost, feasible, regenerated = (
            np.concatenate(a) for a in zip(*self._records, strict=True)
        )
        order = np.flatnonzero(feasible)
        order = order[np.argsort(cost[order], kind="stable")]
        _, first = np.unique(x[order], axis=0, return_index=True)
        order = order[np.sort(first)]
        chosen = np.concatenate((order[:tries], order[regenerated[order] == 0][:tries]))
        for i in sorted(set(chosen.tolist()), key=lambda i: (cost[i], i)):
            if _passes(self.problem, x[i], float(cost[i])):
                return float(cost[i])
        return math.inf

    def keys(self, x: np.ndarray) -> np.ndarray:
        """The ranking key (P,) of x: penalised cost, WORST when invalid."""
        out = self.evaluate(x)
        f_max = cost_ceiling(out.cost, out.valid, PENALTY_FRACTION)
        penalty = PENALTY_FRACTION * f_max if math.isfinite(f_max) else 0.0
        key = penalised_cost(out.cost, out.valid, out.torque_ok, penalty)
        return np.where(np.isfinite(key), key, WORST)


def _passes(problem: PlanningProblem, x: np.ndarray, cost: float) -> bool:
    """Whether plan_scenario would publish the plan of x (sampled checks all pass)."""
    plan = build_plan(problem, Candidate(x=x, cost=cost, torque_ok=True), [])
    return not publication_problems(problem, plan)


def run_paper_ga(recorder: Recorder, scenario: Scenario, seed: int) -> None:
    ga = scenario.ga
    generations = max(1, recorder.budget // ga.population_size)
    run_genetic(recorder, dataclasses.replace(ga, seed=seed, generations=generations))


def run_random(recorder: Recorder, scenario: Scenario, seed: int) -> None:
    run_random_search(recorder, evaluations=recorder.budget, batch_size=50, seed=seed)


def run_cma_package(recorder: Recorder, scenario: Scenario, seed: int) -> None:
    import cma

    lower, upper = recorder.lower, recorder.upper
    rng = np.random.default_rng(seed)
    popsize = None  # the library default, 4 + 3 ln(D)
    restart = 0
    while recorder.remaining > 0:
        options = {
            "bounds": [0.0, 1.0],
            "seed": seed * 1000 + restart + 1,
            "verbose": -9,
            "maxfevals": recorder.remaining,
        }
        if popsize is not None:
            options["popsize"] = popsize
        es = cma.CMAEvolutionStrategy(rng.random(lower.size), 0.3, options)
        while not es.stop() and recorder.remaining > 0:
            z = np.asarray(es.ask())
            take = min(len(z), recorder.remaining)
            keys = recorder.keys(lower + (upper - lower) * np.clip(z[:take], 0.0, 1.0))
            if take < len(z):
                break
            es.tell(list(z), keys.tolist())
        popsize = 2 * es.popsize
        restart += 1


def run_bench_cmaes(recorder: Recorder, scenario: Scenario, seed: int) -> None:
    run_cmaes(recorder, evaluations=recorder.budget, seed=seed)


def _deap_toolbox(bits: int):
    from deap import base, creator, tools

    if not hasattr(creator, "BenchFitnessMin"):
        creator.create("BenchFitnessMin", base.Fitness, weights=(-1.0,))
        creator.create("BenchGenome", list, fitness=creator.BenchFitnessMin)
    toolbox = base.Toolbox()
    toolbox.register("attr_bool", random.randint, 0, 1)
    toolbox.register("individual", tools.initRepeat, creator.BenchGenome, toolbox.attr_bool, bits)
    toolbox.register("population", tools.initRepeat, list, toolbox.individual)
    toolbox.register("mate", tools.cxTwoPoint)
    toolbox.register("mutate", tools.mutFlipBit, indpb=0.05)
    toolbox.register("select", tools.selTournament, tournsize=3)
    return toolbox


def run_deap(recorder: Recorder, scenario: Scenario, seed: int) -> None:
    from deap import algorithms

    ga = scenario.ga
    bits = ga.bits_per_parameter
    toolbox = _deap_toolbox(bits * recorder.lower.size)
    random.seed(seed)

    def batch_map(_evaluate, individuals):
        """toolbox.map: the whole batch in one problem call (DEAP's documented hook)."""
        individuals = list(individuals)
        if recorder.remaining <= 0:
            raise BudgetSpent
        individuals = individuals[: recorder.remaining]
        genomes = np.array(individuals, dtype=np.uint8).reshape(len(individuals), -1)
        keys = recorder.keys(decode(genomes, recorder.lower, recorder.upper, bits))
        return [(float(key),) for key in keys]

    toolbox.register("evaluate", lambda individual: None)  # unused: batch_map scores
    toolbox.register("map", batch_map)
    population = toolbox.population(n=ga.population_size)
    try:
        algorithms.eaSimple(population, toolbox, cxpb=0.5, mutpb=0.2, ngen=10**9, verbose=False)
    except BudgetSpent:
        pass


METHODS: dict[str, Callable[[Recorder, Scenario, int], None]] = {
    "genetic": run_paper_ga,
    "bench_cmaes": run_bench_cmaes,
    "cmaes": run_cma_package,
    "deap": run_deap,
    "random": run_random,
}


def available_methods() -> dict[str, Callable[[Recorder, Scenario, int], None]]:
    """METHODS whose library is installed."""
    out = {}
    for name, method in METHODS.items():
        module = {"cmaes": "cma", "deap": "deap"}.get(name)
        if module is not None:
            try:
                __import__(module)
            except ImportError:
                continue
        out[name] = method
    return out


def run(method: str, scenario: Scenario, budget: int, seed: int) -> dict[str, float]:
    recorder = Recorder(PlanningProblem(scenario), budget)
    start = time.perf_counter()
    METHODS[method](recorder, scenario, seed)
    seconds = time.perf_counter() - start
    return {
        "best": recorder.best,
        "publishable": recorder.publishable(),
        "evaluations": recorder.count,
        "seconds": seconds,
    }


def _cache_key(scenario: Scenario, budget: int, methods: list[str]) -> str:
    text = json.dumps([scenario.to_dict(), budget, sorted(methods), VERSION], sort_keys=True)
    return f"{scenario.name}:{hashlib.sha256(text.encode()).hexdigest()[:16]}"


def best_known(
    scenario: Scenario, budget: int, methods: list[str], cache: Path
) -> dict[str, object]:
    """Best feasible cost of one ``budget`` run per method (seed 10,000), cached by content."""
    key = _cache_key(scenario, budget, methods)
    stored = json.loads(cache.read_text()) if cache.exists() else {}
    if key not in stored:
        runs = {m: run(m, scenario, budget, 10_000) for m in methods}
        stored[key] = {"budget": budget, "runs": runs}
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_text(json.dumps(stored, indent=1, sort_keys=True))
    return stored[key]


def compare(
    scenarios: list[Scenario], budget: int, seeds: int, long_budget: int, cache: Path
) -> dict[str, object]:
    """Row 4 for every scenario: per method median and worst best-cost, share within 1%."""
    methods = list(available_methods())
    out: dict[str, object] = {"budget": budget, "seeds": seeds, "methods": methods}
    for scenario in scenarios:
        long = best_known(scenario, long_budget, methods, cache)
        results = {m: [run(m, scenario, budget, seed) for seed in range(seeds)] for m in methods}
        known = {
            kind: min(
                [r[kind] for r in long["runs"].values()]
                + [r[kind] for rs in results.values() for r in rs]
            )
            for kind in ("best", "publishable")
        }
        rows = {}
        for method, runs in results.items():
            row: dict[str, float] = {}
            for kind, name in (("best", "best"), ("publishable", "publishable")):
                values = [r[kind] for r in runs]
                row[f"median_{name}"] = statistics.median(values)
                row[f"worst_{name}"] = max(values)
                row[f"within_1pct_{name}"] = sum(
                    v <= known[kind] * 1.01 + 1e-12 for v in values
                ) / len(values)
                row[f"long_run_{name}"] = long["runs"][method][kind]
            row["seconds_median"] = statistics.median(r["seconds"] for r in runs)
            row["evaluations"] = runs[0]["evaluations"]
            rows[method] = row
        out[scenario.name] = {
            "best_known": known["best"],
            "best_known_publishable": known["publishable"],
            "long_budget": long_budget,
            "methods": rows,
        }
    return out
