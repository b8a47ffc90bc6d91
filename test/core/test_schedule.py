"""The one schedule rule (mobman_ros/core/schedule.py): a newer plan drops every plan
starting at or after it, whichever start its user knows."""

from __future__ import annotations

from dataclasses import dataclass

from mobman_ros.core.schedule import supersede


@dataclass
class Stamped:
    stamp_ns: int
    shift_ns: int = 0


def test_a_newer_plan_drops_those_stamped_at_or_after_it_and_keeps_the_earlier_ones():
    a, b, c = Stamped(10), Stamped(20), Stamped(30)
    kept, dropped = supersede([a, b, c], Stamped(20))
    assert [p.stamp_ns for p in kept] == [10, 20] and dropped == [b, c]
    kept, dropped = supersede([a, b], Stamped(25))
    assert [p.stamp_ns for p in kept] == [10, 20, 25] and dropped == []


def test_the_start_can_be_the_stamp_plus_a_shift():
    late = Stamped(10, shift_ns=15)  # runs from 25
    kept, dropped = supersede([late], Stamped(20), start=lambda p: p.stamp_ns + p.shift_ns)
    assert dropped == [late] and [p.stamp_ns for p in kept] == [20]
