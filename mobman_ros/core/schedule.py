"""The one schedule rule of mobman's plans (msg_docs/trajectories.md): a plan runs from its
start and a newly published plan drops every plan starting at or after it (they never
start). The planner's timeline, the fake robot's queue and the review all apply it, with
the start each of them knows (the stamp; the robot: stamp plus its late-delivery shift).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeVar

PlanT = TypeVar("PlanT")


def stamp_of(plan) -> int:
    """A plan's ``stamp_ns`` (ns): the default start."""
    return plan.stamp_ns


def supersede(
    kept: Sequence[PlanT], plan: PlanT, start: Callable[[PlanT], int] = stamp_of
) -> tuple[list[PlanT], list[PlanT]]:
    """The plans still scheduled once ``plan`` arrives (in order, ``plan`` last) and the ones
    it dropped: those whose ``start`` (ns) is at or after its own."""
    at = start(plan)
    dropped = [k for k in kept if start(k) >= at]
    return [k for k in kept if start(k) < at] + [plan], dropped
