"""mobman_ros.protocol.levels: the Level enum is DiagnosticStatus's byte constants."""

from __future__ import annotations

import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from mobman_ros.protocol.levels import Level


def test_levels_are_the_message_constants() -> None:
    for level in Level:
        constant = getattr(DiagnosticStatus, level.name)
        assert bytes([level]) == constant
        assert Level.of(constant) is level
        assert Level.of(int(level)) is level
    assert Level.OK < Level.WARN < Level.ERROR < Level.STALE


def test_an_unknown_level_is_refused() -> None:
    with pytest.raises(ValueError):
        Level.of(b"\x04")
