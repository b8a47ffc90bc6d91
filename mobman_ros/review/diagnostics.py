"""The ``/diagnostics`` statuses of a bag as records, and the values the review reads in them.

The keys, states and levels are the protocol's (``mobman_ros.protocol``); status names
match by suffix (any namespace). Values are text: :func:`number`, :func:`integer` and
:func:`number_list` read them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from mobman_ros.protocol.levels import Level
from mobman_ros.protocol.records import ProtocolError, parse_list
from mobman_ros.review.bag_reader import BagContents
from mobman_ros.review.stamps import message_time_ns
from mobman_ros.review.topics import TOPIC_DIAGNOSTICS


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
            name = Level(level).name if Level.OK <= level <= Level.STALE else str(level)
            out.append(
                Status(
                    t,
                    name,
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
    """``"[1.5, 2, nan]"`` (or comma/space separated) as floats; None/'null' are nan; None
    when absent or not a list of numbers."""
    if text is None:
        return None
    try:
        return np.array(parse_list(text), dtype=float)
    except ProtocolError:
        return None
