"""``mobman-plan``: plan one scenario offline, write the plan file, print one row.

    mobman-plan SCENARIO.yaml --output PLAN.json [--eps E] [--lam L] [--seed S]
                [--plot PLOT.png] [--optimizer cmaes|genetic|random]

Exit status: 0 with a plan written; 1 when no feasible plan was found (the reason on
stderr, no plan file); 2 for bad input (arguments, scenario file, an unreachable path, a
start on an obstacle, an unwritable output), reported as one line
``mobman-plan: error: <what is wrong>`` on stderr.

The search uses every core the process may run on (``MOBMAN_ROS_THREADS=N`` sets N;
``taskset`` narrows it): the same plan either way (:mod:`mobman_ros.core.threads`).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from mobman_ros.cli import (
    OneLineArgumentParser,
    UsageError,
    fail,
    finite_non_negative,
    non_negative_int,
    one_line,
)
from mobman_ros.core.errors import PlanningInputError
from mobman_ros.core.optimizers import OPTIMIZERS
from mobman_ros.core.plan import Plan
from mobman_ros.core.planner import PlanResult, plan_scenario
from mobman_ros.core.scenario import Scenario, load_scenario

PROG = "mobman-plan"
NO_PLAN = 1  # exit status when the planner found no feasible plan

# The printed row: header names, in order.
COLUMNS = (
    "total_torque",
    "manipulability_sum",
    "cost",
    "feasible",
    "generations",
    "evaluations",
    "wall_time_s",
)


def build_parser() -> OneLineArgumentParser:
    parser = OneLineArgumentParser(
        prog=PROG,
        description="Plan a scenario offline (Chen & Zalzala 1995) and write the plan file.",
    )
    parser.add_argument("scenario", type=Path, help="scenario YAML (see config/scenarios/)")
    parser.add_argument("--output", "-o", type=Path, required=True, help="plan file to write")
    parser.add_argument(
        "--eps", type=finite_non_negative, help="torque weight of eq 21 (overrides the file)"
    )
    parser.add_argument(
        "--lam", type=finite_non_negative, help="manipulability weight of eq 21 (idem)"
    )
    parser.add_argument("--seed", type=non_negative_int, help="optimizer seed (idem)")
    parser.add_argument("--plot", type=Path, help="PNG of cost vs generation and the top view")
    parser.add_argument(
        "--optimizer",
        choices=sorted(OPTIMIZERS),
        default=None,
        help="default: genetic (the general method may use cmaes: README, Benchmarks 6b)",
    )
    return parser


def configured_scenario(
    path: Path, eps: float | None, lam: float | None, seed: int | None
) -> Scenario:
    """The scenario file with the command-line overrides; raises PlanningInputError."""
    scenario = load_scenario(path)
    changes: dict[str, object] = {}
    if eps is not None:
        changes["eps"] = eps
    if lam is not None:
        changes["lam"] = lam
    if seed is not None:
        changes["ga"] = dataclasses.replace(scenario.ga, seed=seed)
    return scenario.with_changes(**changes) if changes else scenario


def result_row(result: PlanResult) -> dict[str, object]:
    """The row's values: plan metrics (nan without a plan) and the run's counts."""
    metrics = result.plan.metrics if result.plan is not None else {}
    return {
        "total_torque": float(metrics.get("total_torque", math.nan)),
        "manipulability_sum": float(metrics.get("manipulability_sum", math.nan)),
        "cost": float(metrics.get("cost", math.nan)),
        "feasible": bool(metrics.get("feasible", False)),
        "generations": len(result.optimizer.history),
        "evaluations": int(result.optimizer.evaluations),
        "wall_time_s": float(result.wall_time_s),
    }


def format_row(values: dict[str, object]) -> str:
    """Two aligned lines: the header and the values (floats to 9 significant digits, the
    wall time to ms)."""

    def text(name: str, value: object) -> str:
        if name == "wall_time_s":
            return f"{value:.3f}"
        if isinstance(value, float):
            return f"{value:.9g}"
        return str(value)

    cells = [text(name, values[name]) for name in COLUMNS]
    widths = [max(len(name), len(cell)) for name, cell in zip(COLUMNS, cells, strict=True)]
    header = "  ".join(name.rjust(w) for name, w in zip(COLUMNS, widths, strict=True))
    row = "  ".join(cell.rjust(w) for cell, w in zip(cells, widths, strict=True))
    return f"{header}\n{row}"


def save_plot(plan: Plan, path: Path, title: str = "") -> None:
    """The paper's figure pair as a PNG: cost vs generation (left), top view (right)."""
    from matplotlib.figure import Figure

    from mobman_ros.core.robot import RobotParams
    from mobman_ros.figures.convergence import draw_convergence, history_arrays
    from mobman_ros.figures.scene import draw_scene

    robot = RobotParams.from_dict(plan.robot)
    figure = Figure(figsize=(13, 5.5), layout="constrained")
    left, right = figure.subplots(1, 2, width_ratios=(1, 1.2))
    if plan.history:
        history = history_arrays(plan.history)
        draw_convergence(
            left,
            history["generation"],
            history["best_cost"],
            history["mean_cost"],
            history["best_so_far"],
        )
    draw_scene(
        right,
        plan.t,
        plan.ee_ref,
        plan.q[:, :2],
        plan.q[:, 2],
        robot.platform_length,
        robot.platform_width,
        obstacles=plan.obstacles,
    )
    if title:
        figure.suptitle(title)
    figure.savefig(path, dpi=100)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; returns the exit status (0 plan, 1 no plan, 2 bad input)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        return fail(PROG, exc)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    try:
        scenario = configured_scenario(args.scenario, args.eps, args.lam, args.seed)
        result = plan_scenario(scenario, optimizer=args.optimizer)
    except PlanningInputError as exc:
        return fail(PROG, exc)
    if result.plan is None:
        print(format_row(result_row(result)))
        print(f"{PROG}: no plan: {one_line(result.message)}", file=sys.stderr)
        return NO_PLAN
    try:
        result.plan.save(args.output)
    except OSError as exc:
        return fail(PROG, f"cannot write plan file {args.output}: {exc.strerror or exc}")
    if args.plot is not None:
        weights = f"eps = {scenario.eps:g}, lam = {scenario.lam:g}"
        try:
            save_plot(result.plan, args.plot, f"{scenario.name} ({weights})")
        except OSError as exc:
            return fail(PROG, f"cannot write plot {args.plot}: {exc.strerror or exc}")
    print(format_row(result_row(result)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
