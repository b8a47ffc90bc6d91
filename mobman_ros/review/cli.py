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
from mobman_ros.review.assembly import review
from mobman_ros.review.bag_reader import BagReadError, read_bag
from mobman_ros.review.figures import write_figures
from mobman_ros.review.report import COLUMN_NOTES, EXECUTION_COLUMNS, PLAN_COLUMNS, format_table
from mobman_ros.review.rows import execution_rows, plan_rows
from mobman_ros.review.topics import MISSING_EFFECTS
from mobman_ros.signals import exits_on_signals

PROG = "mobman-review"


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
    parser.add_argument(
        "--out",
        type=Path,
        help="folder for the PNG figures and summary.json (default: <bag>/review/)",
    )
    parser.add_argument(
        "--no-figures",
        action="store_true",
        help="print the summary only; write no figures and no summary.json",
    )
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
    end_ns = contents.end_ns
    duration = 0.0 if end_ns is None else (end_ns - r.t0_ns) / 1e9
    print(
        f"bag: {args.bag} ({len(contents.messages)} topics, {contents.message_count} "
        f"messages, {duration:.3f} s)"
    )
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
        summary = {
            "bag": str(args.bag),
            "missing_topics": r.missing,
            "notes": r.notes,
            "plans": plans,
            "executions": runs,
        }
        (out_dir / "summary.json").write_text(
            json.dumps(_plain(summary), indent=1, allow_nan=False) + "\n"
        )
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
