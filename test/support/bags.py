"""Reading a bag back in the tests: mcap-ros2-support's decoding reader (imported without the
deprecation warning it gives about itself) and an MCAP file's summary."""

from __future__ import annotations

import warnings
from pathlib import Path

from mcap.reader import make_reader

with warnings.catch_warnings():  # mcap_ros2.reader warns about its own deprecation at import
    warnings.simplefilter("ignore", DeprecationWarning)
    from mcap_ros2.reader import read_ros2_messages


def mcap_summary(mcap_file: Path):
    """The summary section of ``mcap_file`` (None for a file that was never finished)."""
    with open(mcap_file, "rb") as stream:
        return make_reader(stream).get_summary()


__all__ = ["mcap_summary", "read_ros2_messages"]
