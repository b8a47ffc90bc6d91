"""Rows 1 and 2: how fast a plan comes back, and what vectorised evaluation buys.

Row 1 times :func:`~mobman_ros.core.planner.plan_scenario` on the paper scenarios (GA of
population 50 over 40 generations, N = 20 via-points), one seed per run, problem set-up
included, and splits each run into set-up, GA evaluations, the GA's own operators and the
final sampling and checks. The same runs on the numpy reference backend
(``PlanningProblem(..., backend="numpy")``) give the speed-up the compiled kernels earn.

Row 2 drives the same GA through an objective that scores one individual per call, as a
DEAP or PyGAD fitness function does, and compares its wall time with the vectorised call.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from mobman_ros.core import kernels
from mobman_ros.core.optimizers.base import Evaluation
from mobman_ros.core.optimizers.genetic import run_genetic
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import Scenario, load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "config" / "scenarios"
PAPER = ("paper_torque", "paper_manipulability", "paper_mixed", "paper_obstacle")


def paper_scenario(name: str, seed: int = 0, generations: int | None = None) -> Scenario:
    """One of the paper scenarios with the GA seed (and optionally its length) replaced."""
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    ga = dataclasses.replace(scenario.ga, seed=seed)
    if generations is not None:
        ga = dataclasses.replace(ga, generations=generations)
    return scenario.with_changes(ga=ga)


def backend_name(use_kernels: bool) -> str:
    """The problems' backend: the compiled kernels (where numba is installed) or numpy."""
    return "compiled" if use_kernels and kernels.AVAILABLE else "numpy"


class _TimedEvaluate:
    """Wraps ``problem.evaluate``: total seconds and individuals, and a snapshot hook."""

    def __init__(self, problem: PlanningProblem) -> None:
        self.inner = problem.evaluate
        self.seconds = 0.0
        self.individuals = 0

    def __call__(self, x: np.ndarray):
        start = time.perf_counter()
        out = self.inner(x)
        self.seconds += time.perf_counter() - start
        self.individuals += len(out.cost)
        return out


def time_plan(scenario: Scenario, backend: str = "auto") -> dict[str, float]:
    """One plan on ``backend``: wall time (s) and its parts; feasible flag; GA evaluations."""
    start = time.perf_counter()
    problem = PlanningProblem(scenario, backend=backend)
    setup = time.perf_counter() - start
    timed = _TimedEvaluate(problem)
    problem.evaluate = timed  # instance attribute: the planner and the GA call it
    at_last_generation = [0.0, 0]

    def snapshot(_record) -> None:
        at_last_generation[:] = [timed.seconds, timed.individuals]

    result = plan_scenario(scenario, problem=problem, on_generation=snapshot)
    total = time.perf_counter() - start
    ga = result.optimizer.elapsed_s
    return {
        "total_s": total,
        "setup_s": setup,
        "ga_evaluate_s": at_last_generation[0],
        "ga_operators_s": ga - at_last_generation[0],
        "sample_and_check_s": total - setup - ga,
        "evaluations": float(at_last_generation[1]),
        "feasible": float(result.feasible),
    }


def _summary(values: list[float]) -> dict[str, float]:
    return {
        "median": statistics.median(values),
        "min": min(values),
        "max": max(values),
    }


def planning_time(names: tuple[str, ...], seeds: int, use_kernels: bool = True) -> dict:
    """Row 1 for each scenario: plan time median and range over ``seeds`` seeds (ms)."""
    out = {}
    backend = backend_name(use_kernels)
    time_plan(paper_scenario(names[0], 0), backend)  # warm: kernels loaded, caches filled
    for name in names:
        runs = [time_plan(paper_scenario(name, seed), backend) for seed in range(seeds)]
        evaluate_s = sum(r["ga_evaluate_s"] for r in runs)
        evaluations = sum(r["evaluations"] for r in runs)
        out[name] = {
            "plan_ms": {k: 1e3 * v for k, v in _summary([r["total_s"] for r in runs]).items()},
            "parts_ms_median": {
                part: 1e3 * statistics.median(r[f"{part}_s"] for r in runs)
                for part in ("setup", "ga_evaluate", "ga_operators", "sample_and_check")
            },
            "evaluations_per_s": evaluations / evaluate_s,
            "plan_evaluations_per_s": evaluations / sum(r["total_s"] for r in runs),
            "feasible": sum(r["feasible"] for r in runs) / len(runs),
            "seeds": seeds,
            "kernels": backend == "compiled",
        }
    return out


class OneAtATime:
    """An objective that scores one individual per call, the way a DEAP/PyGAD fitness does.

    ``evaluate(x (P, 4))`` calls ``fitness(x[i])`` for every row: the GA itself is
    unchanged, only the evaluation is no longer vectorised.
    """

    def __init__(self, problem: PlanningProblem) -> None:
        self.problem = problem
        self.lower, self.upper = problem.lower, problem.upper
        self.calls = 0

    def fitness(self, individual: np.ndarray) -> tuple[float, bool, bool]:
        """(cost, valid, torque_ok) of one parameter vector (4,)."""
        self.calls += 1
        one = self.problem.evaluate(individual[None, :])
        return float(one.cost[0]), bool(one.valid[0]), bool(one.torque_ok[0])

    def evaluate(self, x: np.ndarray) -> Evaluation:
        scores = [self.fitness(row) for row in x]
        cost, valid, torque_ok = (np.array(column) for column in zip(*scores, strict=True))
        return Evaluation(cost=cost, valid=valid, torque_ok=torque_ok)


def _time_ga(objective, scenario: Scenario) -> tuple[float, float]:
    start = time.perf_counter()
    result = run_genetic(objective, scenario.ga)
    return time.perf_counter() - start, result.best.cost if result.best else float("nan")


def one_at_a_time(name: str, seeds: int, generations: int | None = None) -> dict:
    """Row 2: GA wall time with per-individual calls against the vectorised call.

    Four ways, each the same GA with the same seeds (so the same populations and the same
    best cost, checked): vectorised through the kernels (what the planner does),
    vectorised through numpy, one individual per call through numpy (a Python fitness
    function), one individual per call through the kernels.
    """
    ways: dict[str, tuple[bool, Callable[[PlanningProblem], object]]] = {
        "vectorised_kernels": (True, lambda p: p),
        "vectorised_numpy": (False, lambda p: p),
        "one_at_a_time_numpy": (False, OneAtATime),
        "one_at_a_time_kernels": (True, OneAtATime),
    }
    times: dict[str, list[float]] = {way: [] for way in ways}
    best: dict[str, list[float]] = {way: [] for way in ways}
    calls = 0
    # kernels loaded before anything is timed
    PlanningProblem(paper_scenario(name), backend_name(True)).evaluate(np.zeros((1, 4)))
    for seed in range(seeds):
        scenario = paper_scenario(name, seed, generations)
        for way, (use_kernels, wrap) in ways.items():
            objective = wrap(PlanningProblem(scenario, backend_name(use_kernels)))
            seconds, cost = _time_ga(objective, scenario)
            times[way].append(seconds)
            best[way].append(cost)
            if isinstance(objective, OneAtATime):
                calls = objective.calls
    same = all(np.allclose(best[way], best["vectorised_kernels"], rtol=1e-9) for way in ways)
    median = {way: statistics.median(values) for way, values in times.items()}
    return {
        "scenario": name,
        "seeds": seeds,
        "fitness_calls_per_run": calls,
        "ga_s_median": median,
        "same_best_cost": same,
        "ratio_one_at_a_time_numpy_to_vectorised_kernels": median["one_at_a_time_numpy"]
        / median["vectorised_kernels"],
        "ratio_one_at_a_time_numpy_to_vectorised_numpy": median["one_at_a_time_numpy"]
        / median["vectorised_numpy"],
        "ratio_one_at_a_time_kernels_to_vectorised_kernels": median["one_at_a_time_kernels"]
        / median["vectorised_kernels"],
    }
