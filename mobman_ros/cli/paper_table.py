"""``mobman-paper-table``: the paper's four results beside ours, over several seeds.

    mobman-paper-table [--seeds 10] [--json OUT.json] [--scenarios-dir DIR]

Plans each paper scenario (``config/scenarios/paper_*.yaml``) with GA seeds 0..N-1 and
prints a markdown table: the paper's (torque, manipulability) from section 5, ours as
median [min–max] over the feasible seeds, both as ratios to the torque-only case (the
paper's torque units are unknown, so only orderings and ratios compare), the feasible
seeds and the median wall time of one plan. :func:`check_orderings` lists the expected
orderings that fail. Exit status 0, or 2 for bad input (one line on stderr).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mobman_ros.cli import OneLineArgumentParser, UsageError, fail, positive_int
from mobman_ros.core.errors import PlanningInputError, SettingsError
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.scenario import load_scenario

PROG = "mobman-paper-table"


@dataclass(frozen=True)
class PaperCase:
    """One row's scenario file ``paper_<key>.yaml`` and the paper's figures (None: not a
    run of the paper)."""

    key: str
    label: str
    paper_torque: float | None
    paper_manipulability: float | None


# Chen & Zalzala 1995, section 5, N = 20 (MODEL.md "The genetic method").
CASES = (
    PaperCase("torque", "torque-only", 5.319, 18.925),
    PaperCase("manipulability", "manipulability-only", 13.807, 26.68),
    PaperCase("mixed", "mixed", 8.072, 25.161),
    PaperCase("obstacle", "obstacle (mixed weights)", 13.414, 23.494),
    PaperCase("mixed_balanced", "mixed, SI-balanced (not in the paper)", None, None),
)
REFERENCE = "torque"  # ratios are to the torque-only row
MIXED_TIE = 0.02  # |mixed / torque-only - 1| bound on total torque: the documented SI tie

NOTE = (
    "The paper's torque units are unknown (ours: integral of tau^T tau dt, N^2 m^2 s), so "
    "compare orderings and ratios to torque-only, never raw torque values. Ours: median "
    "[min–max] over the feasible GA seeds; manipulability is the sum of w over the N "
    "via-points, as in the paper."
)


@dataclass
class Row:
    """One scenario over all seeds.

    torque, manipulability, cost: one entry per feasible seed (total torque N^2 m^2 s,
    manipulability sum, eq 21 cost); wall_time_s: one per seed planned, s.
    """

    key: str
    label: str
    eps: float
    lam: float
    paper_torque: float | None
    paper_manipulability: float | None
    seeds: int
    torque: list[float] = field(default_factory=list)
    manipulability: list[float] = field(default_factory=list)
    cost: list[float] = field(default_factory=list)
    wall_time_s: list[float] = field(default_factory=list)

    @property
    def feasible(self) -> int:
        """Seeds that gave a feasible plan."""
        return len(self.torque)

    def median(self, figure: str) -> float:
        """Median of ``torque``, ``manipulability``, ``cost`` or ``wall_time_s``; nan if none."""
        values = getattr(self, figure)
        return float(np.median(values)) if values else math.nan

    def to_dict(self) -> dict[str, object]:
        out = dataclasses.asdict(self)
        out["feasible"] = self.feasible
        for figure in ("torque", "manipulability", "cost", "wall_time_s"):
            median = self.median(figure)
            out[f"median_{figure}"] = median if math.isfinite(median) else None
        return out


def default_scenarios_dir() -> Path:
    """``config/scenarios`` of the source tree, else ``<prefix>/share/mobman_ros/...``."""
    source = Path(__file__).resolve().parents[2] / "config" / "scenarios"
    installed = Path(sys.prefix) / "share" / "mobman_ros" / "config" / "scenarios"
    for folder in (source, installed):
        if folder.is_dir():
            return folder
    return source


def paper_table(seeds: int, scenarios_dir: str | Path) -> list[Row]:
    """Plan every case of :data:`CASES` with GA seeds ``0..seeds-1``; rows in CASES order.

    Raises PlanningInputError (SettingsError for a missing file) on bad input.
    """
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise SettingsError(f"seeds must be an integer >= 1, got {seeds!r}")
    folder = Path(scenarios_dir)
    if not folder.is_dir():
        raise SettingsError(f"scenarios directory {folder} does not exist")
    rows = []
    for case in CASES:
        scenario = load_scenario(folder / f"paper_{case.key}.yaml")
        row = Row(
            case.key,
            case.label,
            scenario.eps,
            scenario.lam,
            case.paper_torque,
            case.paper_manipulability,
            seeds,
        )
        for seed in range(seeds):
            run = scenario.with_changes(ga=dataclasses.replace(scenario.ga, seed=seed))
            result = plan_scenario(run)
            row.wall_time_s.append(result.wall_time_s)
            if result.plan is not None:
                row.torque.append(float(result.plan.metrics["total_torque"]))
                row.manipulability.append(float(result.plan.metrics["manipulability_sum"]))
                row.cost.append(float(result.plan.metrics["cost"]))
        rows.append(row)
    return rows


def _by_key(rows: Sequence[Row]) -> dict[str, Row]:
    return {row.key: row for row in rows}


def _spread(values: Sequence[float], digits: int) -> str:
    if not values:
        return "none feasible"
    return f"{np.median(values):.{digits}f} [{min(values):.{digits}f}–{max(values):.{digits}f}]"


def _ratio(value: float | None, reference: float | None) -> str:
    if value is None or reference is None or not math.isfinite(value / reference):
        return "–"
    return f"{value / reference:.2f}"


def format_markdown(rows: Sequence[Row]) -> str:
    """The markdown table of ``rows`` and the note on units; ratios are to the torque-only
    row (``–`` where there is none or the paper has no figure)."""
    reference = _by_key(rows).get(REFERENCE)
    ref_torque = reference.median("torque") if reference else None
    ref_manip = reference.median("manipulability") if reference else None
    ref_paper_torque = reference.paper_torque if reference else None
    ref_paper_manip = reference.paper_manipulability if reference else None
    header = (
        "scenario",
        "eps",
        "lam",
        "paper torque",
        "paper manipulability",
        "ours torque, median [min–max]",
        "ours manipulability, median [min–max]",
        "torque / torque-only, paper vs ours",
        "manipulability / torque-only, paper vs ours",
        "feasible seeds",
        "median wall time per plan",
    )
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        torque_ratio = (
            f"{_ratio(row.paper_torque, ref_paper_torque)} vs "
            f"{_ratio(row.median('torque'), ref_torque)}"
        )
        manip_ratio = (
            f"{_ratio(row.paper_manipulability, ref_paper_manip)} vs "
            f"{_ratio(row.median('manipulability'), ref_manip)}"
        )
        cells = (
            row.label,
            f"{row.eps:g}",
            f"{row.lam:g}",
            "–" if row.paper_torque is None else f"{row.paper_torque:g}",
            "–" if row.paper_manipulability is None else f"{row.paper_manipulability:g}",
            _spread(row.torque, 0),
            _spread(row.manipulability, 2),
            torque_ratio,
            manip_ratio,
            f"{row.feasible}/{row.seeds}",
            f"{row.median('wall_time_s'):.2f} s",
        )
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n\n" + NOTE + "\n"


def check_orderings(rows: Sequence[Row]) -> list[str]:
    """The expected orderings (on the medians) that FAIL; empty when all hold.

    torque: torque-only < manipulability-only, mixed < manipulability-only,
    torque-only < balanced < manipulability-only; manipulability: manipulability-only >
    balanced > torque-only, manipulability-only > mixed; cost: obstacle > mixed; and the
    SI tie: mixed total torque within MIXED_TIE (2 %) of torque-only. A missing row or a
    row without a feasible seed fails every ordering it appears in.
    """
    by_key = _by_key(rows)

    def median(key: str, figure: str) -> float:
        return by_key[key].median(figure) if key in by_key else math.nan

    def label(key: str) -> str:
        return by_key[key].label if key in by_key else f"{key} (missing)"

    checks = (
        ("torque", "torque", "manipulability"),
        ("torque", "mixed", "manipulability"),
        ("torque", "torque", "mixed_balanced"),
        ("torque", "mixed_balanced", "manipulability"),
        ("manipulability", "mixed_balanced", "manipulability"),
        ("manipulability", "torque", "mixed_balanced"),
        ("manipulability", "mixed", "manipulability"),
        ("cost", "mixed", "obstacle"),
    )
    failures = []
    for figure, lower, higher in checks:
        low, high = median(lower, figure), median(higher, figure)
        if not low < high:  # nan fails too
            failures.append(
                f"{figure}: expected {label(lower)} ({low:.6g}) < {label(higher)} ({high:.6g})"
            )
    mixed, torque_only = median("mixed", "torque"), median("torque", "torque")
    if not abs(mixed / torque_only - 1.0) <= MIXED_TIE:
        failures.append(
            f"torque: expected {label('mixed')} ({mixed:.6g}) within {MIXED_TIE:.0%} of "
            f"{label('torque')} ({torque_only:.6g})"
        )
    return failures


def build_parser() -> OneLineArgumentParser:
    parser = OneLineArgumentParser(
        prog=PROG, description="The paper's table (Chen & Zalzala 1995, section 5) beside ours."
    )
    parser.add_argument(
        "--seeds", type=positive_int, default=10, help="GA seeds 0..N-1 per scenario (10)"
    )
    parser.add_argument("--json", type=Path, help="also write the rows and checks as JSON")
    parser.add_argument(
        "--scenarios-dir",
        type=Path,
        default=None,
        help="folder holding paper_*.yaml (default: the package's config/scenarios)",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table, the note and the ordering check; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
    except UsageError as exc:
        return fail(PROG, exc)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    folder = args.scenarios_dir or default_scenarios_dir()
    try:
        rows = paper_table(args.seeds, folder)
    except PlanningInputError as exc:
        return fail(PROG, exc)
    failures = check_orderings(rows)
    print(format_markdown(rows))
    if failures:
        print("Orderings that fail: " + "; ".join(failures) + ".")
    else:
        print("Orderings: all expected orderings hold (check_orderings).")
    if args.json is not None:
        data = {
            "seeds": args.seeds,
            "rows": [row.to_dict() for row in rows],
            "failed_orderings": failures,
            "note": NOTE,
        }
        try:
            args.json.write_text(json.dumps(data, indent=1))
        except OSError as exc:
            return fail(PROG, f"cannot write {args.json}: {exc.strerror or exc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
