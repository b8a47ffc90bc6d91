"""``mobman-review BAG [--out DIR]``: summary tables and figures of a recorded run.

BAG is a rosbag2 bag directory (``metadata.yaml`` + MCAP), its ``metadata.yaml``, or a bare
``.mcap`` file; a file cut short by a killed recorder is read as far as it is complete.
Prints, in order: one line about the bag, one line per topic missing from it (and what that
costs), notes, the plans table, the executions table and the figures written (to ``--out``,
default ``<bag>/review/``, or ``<name>_review/`` beside a bare ``.mcap``). Also writes
``summary.json`` there with the tables' values (SI units, times in s from the bag's start);
``--no-figures`` prints the summary only.

Exit status 0 when the bag was read (even with topics missing), 2 with one line
``mobman-review: error: ...`` for a path that is not a readable bag.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mobman_ros.cli import OneLineArgumentParser, UsageError, fail
from mobman_ros.review.bag_reader import BagReadError, read_bag
from mobman_ros.review.figures import write_figures
from mobman_ros.review.summary import MISSING_EFFECTS, execution_rows, plan_rows, review
from mobman_ros.signals import exits_on_signals

PROG = "mobman-review"

# (row key, header, format, scale): floats are printed as format(value * scale).
PLAN_COLUMNS = (
    ("request", "request", "d", 1),
    ("source", "source", "s", 1),
    ("start_s", "start_s", ".3f", 1),
    ("planning_s", "planning_s", ".3f", 1),
    ("generations", "generations", "d", 1),
    ("evaluations", "evaluations", "d", 1),
    ("plan", "plan", "s", 1),
    ("stamp_s", "stamp_s", ".3f", 1),
    ("torque", "torque", ".6g", 1),
    ("torque_samples", "torque_samples", ".6g", 1),
    ("manipulability", "manip", ".6g", 1),
    ("manipulability_samples", "manip_samples", ".6g", 1),
    ("w_mean", "w_mean", ".6g", 1),
    ("cost", "cost", ".6g", 1),
    ("outcome", "outcome", "s", 1),
)
EXECUTION_COLUMNS = (
    ("plan", "plan", "s", 1),
    ("start_s", "start_s", ".3f", 1),
    ("duration_s", "duration_s", ".3f", 1),
    ("preempted", "preempted", "s", 1),
    ("samples", "samples", "d", 1),
    ("ee_max_m", "ee_max_mm", ".6g", 1000),
    ("ee_rms_m", "ee_rms_mm", ".6g", 1000),
    ("diag_ee_max_m", "diag_ee_max_mm", ".6g", 1000),
    ("diag_ee_rms_m", "diag_ee_rms_mm", ".6g", 1000),
    ("slip_odom_m_s", "slip_m_s", ".6g", 1),
    ("slip_asked_m_s", "slip_asked_m_s", ".6g", 1),
    ("diag_slip_m_s", "diag_slip_m_s", ".6g", 1),
    ("end", "end", "s", 1),
)
COLUMN_NOTES = (
    "Times in s from the bag's first message. start_s: when planning began; plan: the "
    "plan's stamp (sec.nanosec), which is when it starts (stamp_s). "
    "torque, manip, cost: the planner's figures over the via-points (eq 21; MODEL.md); "
    "torque_samples: integral(tau^T tau dt) over the published samples; manip_samples: "
    "sum of w at the via-points from the samples (needs the planner's via_points); w_mean: "
    "time mean of w. ee_*: end-effector tracking error against the plan (recorded; diag_*: "
    "as the robot reported it); slip_m_s: the executed platform's sideways speed (odom); "
    "slip_asked_m_s: the plan's sideways speed at the executed heading."
)


def format_cell(value: Any, spec: str, scale: float) -> str:
    """One table cell: '-' for None or nan, numbers with ``spec`` after ``scale``."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if spec == "s":
        return str(value)
    if spec == "d":
        return str(int(value))
    return format(float(value) * scale, spec)


def format_table(columns: Sequence[tuple[str, str, str, float]],
                 rows: Sequence[dict[str, Any]]) -> list[str]:
    """Aligned text lines: a header line, then one line per row (text left-aligned,
    numbers right-aligned, two spaces between columns; the last column unpadded)."""
    cells = [[header for _, header, _, _ in columns]]
    cells += [[format_cell(row.get(key), spec, scale) for key, _, spec, scale in columns]
              for row in rows]
    widths = [max(len(line[i]) for line in cells) for i in range(len(columns))]
    lines = []
    for line in cells:
        parts = []
        for i, (text, (_, _, spec, _)) in enumerate(zip(line, columns, strict=True)):
            if i == len(columns) - 1:
                parts.append(text)
            elif spec == "s":
                parts.append(text.ljust(widths[i]))
            else:
                parts.append(text.rjust(widths[i]))
        lines.append("  ".join(parts).rstrip())
    return lines


def default_out_dir(bag: Path) -> Path:
    """``<bag>/review`` for a bag directory, ``<dir>/<name>_review`` beside a bare file."""
    if bag.is_dir():
        return bag / "review"
    if bag.name == "metadata.yaml":
        return bag.parent / "review"
    return bag.with_name(f"{bag.stem}_review")


def build_parser() -> OneLineArgumentParser:
    parser = OneLineArgumentParser(
        prog=PROG,
        description="Summarise a recorded mobman run (plans, executions) and draw its figures.",
    )
    parser.add_argument("bag", type=Path, help="bag directory, its metadata.yaml, or a .mcap")
    parser.add_argument("--out", type=Path, default=None,
                        help="folder for the PNG figures and summary.json "
                        "(default: <bag>/review/)")
    parser.add_argument("--no-figures", action="store_true",
                        help="print the summary only; write no figures and no summary.json")
    return parser


@exits_on_signals
def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mobman-review``; returns the exit status (130 after SIGINT, 143 after
    SIGTERM: mobman_ros/signals.py)."""
    try:
        args = build_parser().parse_args(argv)
    except UsageError as exc:
        return fail(PROG, exc)
    try:
        contents = read_bag(args.bag)
    except BagReadError as exc:
        return fail(PROG, exc)
    r = review(contents)
    duration = 0.0
    if contents.message_count:
        ends = [m[-1].log_time_ns for m in contents.messages.values() if m]
        duration = (max(ends) - r.t0_ns) / 1e9
    print(f"bag: {args.bag} ({len(contents.messages)} topics, {contents.message_count} "
          f"messages, {duration:.3f} s)")
    for topic in r.missing:
        print(f"missing topic {topic}: {MISSING_EFFECTS[topic]}")
    for note in r.notes:
        print(f"note: {note}")
    plans, runs = plan_rows(r), execution_rows(r)
    print("\nplans")
    print("\n".join(format_table(PLAN_COLUMNS, plans)) if plans else "  (none)")
    print("\nexecutions")
    print("\n".join(format_table(EXECUTION_COLUMNS, runs)) if runs else "  (none)")
    print(f"\n{COLUMN_NOTES}")
    if args.no_figures:
        return 0
    out_dir = args.out if args.out is not None else default_out_dir(args.bag)
    try:
        written, skipped = write_figures(r, out_dir)
        summary = {"bag": str(args.bag), "missing_topics": r.missing, "notes": r.notes,
                   "plans": plans, "executions": runs}
        (out_dir / "summary.json").write_text(
            json.dumps(_plain(summary), indent=1, allow_nan=False) + "\n")
    except OSError as exc:
        return fail(PROG, f"cannot write figures to {out_dir}: {exc.strerror or exc}")
    print(f"\nfigures in {out_dir}:")
    for path in written:
        print(f"  {path.name}")
    for line in skipped:
        print(f"skipped: {line}")
    return 0


def _plain(value: Any) -> Any:
    """JSON-safe copy: numpy scalars to Python, nan to None."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


if __name__ == "__main__":
    sys.exit(main())
