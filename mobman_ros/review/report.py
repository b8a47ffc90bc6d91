"""The printed tables: their columns (header, number format, unit scale), the note that
explains them, and the aligned text of the rows from :mod:`.rows`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

# How each row value is printed, by its key: (header, format, scale); floats are printed as
# format(value * scale).
COLUMNS = {
    "request": ("request", "d", 1),
    "source": ("source", "s", 1),
    "start_s": ("start_s", ".3f", 1),
    "planning_s": ("planning_s", ".3f", 1),
    "generations": ("generations", "d", 1),
    "evaluations": ("evaluations", "d", 1),
    "plan": ("plan", "s", 1),
    "stamp_s": ("stamp_s", ".3f", 1),
    "torque": ("torque", ".6g", 1),
    "torque_samples": ("torque_samples", ".6g", 1),
    "manipulability": ("manip", ".6g", 1),
    "manipulability_samples": ("manip_samples", ".6g", 1),
    "w_mean": ("w_mean", ".6g", 1),
    "cost": ("cost", ".6g", 1),
    "outcome": ("outcome", "s", 1),
    "duration_s": ("duration_s", ".3f", 1),
    "preempted": ("preempted", "s", 1),
    "samples": ("samples", "d", 1),
    "ee_max_m": ("ee_max_mm", ".6g", 1000),
    "ee_rms_m": ("ee_rms_mm", ".6g", 1000),
    "diag_ee_max_m": ("diag_ee_max_mm", ".6g", 1000),
    "diag_ee_rms_m": ("diag_ee_rms_mm", ".6g", 1000),
    "slip_odom_m_s": ("slip_m_s", ".6g", 1),
    "slip_asked_m_s": ("slip_asked_m_s", ".6g", 1),
    "diag_slip_m_s": ("diag_slip_m_s", ".6g", 1),
    "end": ("end", "s", 1),
}


def columns(keys: str) -> tuple[tuple[str, str, str, float], ...]:
    """The (row key, header, format, scale) of each space-separated key, in order."""
    return tuple((key, *COLUMNS[key]) for key in keys.split())


# The two tables' columns, in order.
PLAN_COLUMNS = columns(
    "request source start_s planning_s generations evaluations plan stamp_s torque "
    "torque_samples manipulability manipulability_samples w_mean cost outcome"
)
EXECUTION_COLUMNS = columns(
    "plan start_s duration_s preempted samples ee_max_m ee_rms_m diag_ee_max_m diag_ee_rms_m "
    "slip_odom_m_s slip_asked_m_s diag_slip_m_s end"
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


def format_table(
    columns: Sequence[tuple[str, str, str, float]], rows: Sequence[dict[str, Any]]
) -> list[str]:
    """Aligned text lines: a header line, then one line per row (text left-aligned,
    numbers right-aligned, two spaces between columns; the last column unpadded)."""
    cells = [[header for _, header, _, _ in columns]]
    cells += [
        [format_cell(row.get(key), spec, scale) for key, _, spec, scale in columns] for row in rows
    ]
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
