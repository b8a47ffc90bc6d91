"""Times and headers (``builtin_interfaces``, ``std_msgs/Header``).

Plan stamps are integer nanoseconds of the ROS clock (``stamp_ns``), so equal stamps compare
exactly; durations (``time_from_start``) are float seconds.
"""

from __future__ import annotations

from builtin_interfaces.msg import Duration, Time
from std_msgs.msg import Header


def time_msg(stamp_ns: int) -> Time:
    """``builtin_interfaces/Time`` of integer nanoseconds."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def time_ns(stamp: Time) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def duration_msg(seconds: float) -> Duration:
    """``builtin_interfaces/Duration`` of float seconds (>= 0), rounded to the nanosecond."""
    sec, nanosec = divmod(int(round(seconds * 1e9)), 1_000_000_000)
    return Duration(sec=sec, nanosec=nanosec)


def duration_seconds(duration: Duration) -> float:
    """Float seconds of a ``builtin_interfaces/Duration``."""
    return duration.sec + duration.nanosec * 1e-9


def stamp_text(stamp_ns: int) -> str:
    """A plan's identity as text, ``sec.nanosec`` with 9 digits (as ``ros2 topic echo``)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return f"{sec}.{nanosec:09d}"


def header_msg(stamp_ns: int, frame_id: str) -> Header:
    """A ``std_msgs/Header`` stamped ``stamp_ns`` (integer ns) in ``frame_id``."""
    return Header(stamp=time_msg(stamp_ns), frame_id=frame_id)
