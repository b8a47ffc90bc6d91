"""The ``/diagnostics`` statuses of a bag as records, and the values the review reads in them.

The keys and states are those of ``mobman_ros.nodes.planner_node`` and ``fake_robot_node``;
status names come from ``mobman_ros.nodes.status_names`` and match by suffix (any
namespace). Values are text: :func:`number`, :func:`integer` and :func:`number_list` read
them.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from mobman_ros.review.bag_reader import BagContents
from mobman_ros.review.stamps import message_time_ns
from mobman_ros.review.topics import TOPIC_DIAGNOSTICS

# planner progress (one per generation, throttled to 10 Hz) and outcome values
KEY_SHIFT = "shift_s"  # fake robot: how far behind its stamps a plan runs, s
KEY_REQUEST = "request"
KEY_SOURCE = "source"
KEY_GENERATION = "generation"
KEY_BEST_COST = "best_cost"
KEY_MEAN_COST = "mean_cost"
KEY_BEST_SO_FAR = "best_so_far"
KEY_TOTAL_TORQUE = "total_torque"
KEY_MANIPULABILITY = "manipulability_sum"
KEY_EVALUATIONS = "evaluations"
KEY_ELAPSED = "elapsed_s"
KEY_PLAN = "plan"  # outcome: the published plan's stamp text
KEY_COST = "cost"
KEY_GENERATIONS = "generations"
KEY_WALL_TIME = "wall_time_s"
KEY_DURATION = "duration_s"
KEY_BY = "by"  # superseded by request / preempted by plan
KEY_ATTEMPT = "attempt"  # handover missed, retried
# optional outcome keys the review uses when the planner provides them
KEY_VIA_POINTS = "via_points"  # N, for the via-point manipulability from samples
KEY_HISTORY_BEST = "history_best_cost"  # every generation's best cost, "[c0, c1, ...]"
KEY_HISTORY_MEAN = "history_mean_cost"
KEY_HISTORY_BEST_SO_FAR = "history_best_so_far"
# fake robot execution values
KEY_STATE = "state"
KEY_EE_MAX = "ee_error_max_m"
KEY_EE_RMS = "ee_error_rms_m"
KEY_SLIP = "slip_max_m_s"
ROBOT_STATES = (
    "queued",
    "executing",
    "done",
    "preempted",
    "refused",
    "idle",
    "reference",
    "stopping",
    "stopped",  # a stop plan (msg_docs/safety.md): executing, done
)
FINAL_STATES = ("done", "preempted", "stopped")

LEVEL_NAMES = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


@dataclass
class Status:
    """One DiagnosticStatus: time (header stamp, ns), level name, name, message, values."""

    time_ns: int
    level: str
    name: str
    hardware_id: str
    message: str
    values: dict[str, str]


def statuses(contents: BagContents) -> list[Status]:
    """Every status of every ``/diagnostics`` array, in receive order."""
    out = []
    for message in contents.find(TOPIC_DIAGNOSTICS):
        t = message_time_ns(message)
        for s in message.msg.status:
            level = s.level if isinstance(s.level, int) else int.from_bytes(s.level, "little")
            out.append(
                Status(
                    t,
                    LEVEL_NAMES.get(level, str(level)),
                    s.name,
                    s.hardware_id,
                    s.message,
                    {kv.key: kv.value for kv in s.values},
                )
            )
    return out


def number(values: Mapping[str, str], key: str) -> float | None:
    """A diagnostic value as float ('nan' included), or None when absent or not a number."""
    text = values.get(key)
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def integer(values: Mapping[str, str], key: str) -> int | None:
    """A diagnostic value as int, or None when absent, not a number or not finite."""
    value = number(values, key)
    return int(value) if value is not None and math.isfinite(value) else None


def number_list(text: str | None) -> np.ndarray | None:
    """``"[1.5, 2, nan]"`` (or comma/space separated) as floats; None/'null' are nan."""
    if text is None:
        return None
    items = [s for s in re.split(r"[\s,]+", text.strip().strip("[]()")) if s]
    try:
        return np.array([math.nan if s in {"None", "null"} else float(s) for s in items])
    except ValueError:
        return None
