"""The level of a ``diagnostic_msgs/DiagnosticStatus``, as an enum (ROS-free)."""

from __future__ import annotations

from enum import IntEnum


class Level(IntEnum):
    """A status level; the values are DiagnosticStatus's byte constants (OK=0 ... STALE=3)."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3

    @classmethod
    def of(cls, level: Level | int | bytes) -> Level:
        """The level of a message field: an int, or the one-byte ``bytes`` rclpy gives
        (``b"\\x01"`` -> ``Level.WARN``). ValueError for anything outside 0..3."""
        if isinstance(level, bytes):
            level = int.from_bytes(level, "little")
        return cls(level)
