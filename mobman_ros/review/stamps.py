"""Times and plan names of a recorded run.

Times are integer ns since the Unix epoch. A plan is named by its ``header.stamp`` as
``sec.nanosec`` (``mobman_ros.nodes.conversions.stamp_text``); :func:`plan_stamp` reads
such a name back.
"""

from __future__ import annotations

import re
from typing import Any

from mobman_ros.review.bag_reader import BagMessage

NS = 1_000_000_000
_STAMP_TEXT = re.compile(r"^(\d+)\.(\d{9})$")


def stamp_ns(stamp: Any) -> int:
    """Integer ns of a decoded ``builtin_interfaces/Time``."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def message_time_ns(message: BagMessage) -> int:
    """The message's ``header.stamp`` (ns), or its receive time when it has none (zero)."""
    header = getattr(message.msg, "header", None)
    ns = stamp_ns(header.stamp) if header is not None else 0
    return ns if ns > 0 else message.log_time_ns


def plan_stamp(name: str) -> int | None:
    """The stamp (ns) of a plan name ``sec.nanosec`` (as ``stamp_text``), or None."""
    match = _STAMP_TEXT.match(name.strip())
    return int(match[1]) * NS + int(match[2]) if match else None
