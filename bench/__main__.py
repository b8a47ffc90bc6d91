"""``python -m bench``: run the benchmark rows, print the table, write the JSON.

Options: ``--quick`` (tiny budgets: checks that the code runs, the figures mean nothing),
``--rows 1,2,3,4,5,6``, ``--seeds N`` (row 1 and row 4), ``--requests N`` (row 6, the
robustness benchmark: 300 generated requests, 12 with ``--quick``), ``--output PATH``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: one BLAS thread

import argparse  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from bench import dynamics, machine, node, quality, robustness, speed  # noqa: E402
from bench.report import render  # noqa: E402
from mobman_ros.core import threads  # noqa: E402
from mobman_ros.core.problem import PlanningProblem  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="tiny budgets (smoke run)")
    parser.add_argument("--rows", default="1,2,3,4,5,6", help="comma-separated rows to run")
    parser.add_argument("--requests", type=int, default=None, help="requests for row 6")
    parser.add_argument("--seeds", type=int, default=None, help="seeds for rows 1 and 4")
    parser.add_argument("--output", type=Path, default=ROOT / "runs" / "bench" / "results.json")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    rows = {int(r) for r in args.rows.split(",") if r.strip()}
    quick = args.quick
    seeds = args.seeds or (2 if quick else 20)
    quality_seeds = args.seeds or (2 if quick else 12)
    results: dict[str, object] = {
        "command": "make bench" if not quick else "python -m bench --quick",
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "machine": machine.describe(),
        "quick": quick,
    }
    started = time.perf_counter()
    scenarios = ("paper_mixed",) if quick else speed.PAPER
    with machine.one_core() as core:
        results["core"] = core
        if 1 in rows:
            results["planning"] = speed.planning_time(scenarios, seeds, use_kernels=True)
            results["planning_numpy"] = speed.planning_time(
                ("paper_mixed",), min(seeds, 10), use_kernels=False
            )
        if 2 in rows:
            results["one_at_a_time"] = speed.one_at_a_time(
                "paper_mixed", 1 if quick else 2, generations=2 if quick else None
            )
        if 3 in rows:
            problem = PlanningProblem(speed.paper_scenario("paper_mixed"))
            results["dynamics"] = dynamics.compare(
                problem.robot, problem, batch=500 if quick else 20_000
            )
        if 4 in rows:
            results["quality"] = quality.compare(
                [speed.paper_scenario(name) for name in scenarios],
                budget=100 if quick else 2000,
                seeds=quality_seeds,
                long_budget=300 if quick else 100_000,
                cache=args.output.parent / "best_known.json",
            )
        if 6 in rows:
            count = args.requests or (12 if quick else robustness.COUNT)
            results["robustness"] = robustness.measure(count)
    cores = threads.available_cores()
    if 6 in rows and cores > 1:
        # the default planner as a library or mobman-plan runs it, outside the one-core pin:
        # a population split over every core (core/threads; set explicitly, whatever
        # MOBMAN_ROS_THREADS the caller has)
        label = f"general, {cores} threads (every core: the default)"
        with threads.using(cores):
            block = robustness.measure(count, methods=("general",))
        results["robustness"]["methods"][label] = block["methods"]["general"]
    if 5 in rows:
        results["node_latency"] = node.measure()
    results["bench_seconds"] = time.perf_counter() - started
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(results, indent=1, default=float))
    print(render(results))
    print(f"\nwritten {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
