"""The planner's record of what it has published: which plan the robot executes when.

Stamps are honoured (msg_docs/trajectories.md): a plan runs from its ``header.stamp`` and
replaces every earlier plan from then on, so at time t the robot follows the last published
plan whose stamp is <= t (at rest at its end once it is over). A new plan therefore drops
the recorded plans stamped at or after its own stamp; they never start.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mobman_ros.core.plan import Plan
from mobman_ros.core.schedule import supersede
from mobman_ros.core.trajectory_set import NS, TrajectorySet

__all__ = ["NS", "PlanTimeline", "PublishedPlan"]  # NS: the nodes' ns per s, from here


@dataclass(frozen=True)
class PublishedPlan:
    """A published plan: stamp (ns), the core's plan and its wheel motion (S, 2) as
    published; :attr:`trajectory` is its sample arrays as the robot is given them."""

    stamp_ns: int
    plan: Plan
    wheel_angles: np.ndarray
    wheel_rates: np.ndarray
    wheel_accelerations: np.ndarray

    @cached_property
    def trajectory(self) -> TrajectorySet:
        return TrajectorySet.from_plan(
            self.stamp_ns, self.plan, self.wheel_angles, self.wheel_rates, self.wheel_accelerations
        )

    @property
    def end_ns(self) -> int:
        return self.trajectory.end_ns

    def state(self, time_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``q, qd`` (6,) and wheel angles (2,) at ROS time ``time_ns`` (clamped to the plan)."""
        reference = self.trajectory.reference_at_ns(time_ns)
        return reference.q[0], reference.qd[0], reference.wheel_angles[0]

    def acceleration(self, time_ns: int) -> np.ndarray:
        """``qdd`` (6,) at ROS time ``time_ns`` (clamped to the plan)."""
        return self.trajectory.reference_at_ns(time_ns).qdd[0]


class PlanTimeline:
    """The published plans that may still matter, oldest first (at most ``keep``)."""

    def __init__(self, keep: int = 8) -> None:
        self._plans: list[PublishedPlan] = []
        self._keep = keep

    def add(self, record: PublishedPlan) -> None:
        """Record a newly published plan; plans stamped at or after it are dropped."""
        kept, _ = supersede(self._plans, record)
        self._plans = kept[-self._keep :]

    @property
    def last(self) -> PublishedPlan | None:
        return self._plans[-1] if self._plans else None

    def busy(self, time_ns: int) -> bool:
        """Whether a published plan is executing or still to start at ``time_ns``."""
        return bool(self._plans) and time_ns < self._plans[-1].end_ns

    def active(self, time_ns: int) -> PublishedPlan | None:
        """The plan the robot follows at ``time_ns`` (the first one before any starts)."""
        if not self._plans:
            return None
        started = [p for p in self._plans if p.stamp_ns <= time_ns]
        return started[-1] if started else self._plans[0]

    def state(self, time_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``q, qd`` (6,) and wheel angles (2,) of the robot at ``time_ns`` per the plans."""
        record = self.active(time_ns)
        if record is None:
            raise LookupError("no plan has been published")
        return record.state(time_ns)

    def acceleration(self, time_ns: int) -> np.ndarray:
        """``qdd`` (6,) of the robot at ``time_ns`` per the plans (a handover starts from it)."""
        record = self.active(time_ns)
        if record is None:
            raise LookupError("no plan has been published")
        return record.acceleration(time_ns)

    def schedule(self, time_ns: int) -> list[tuple[PublishedPlan, int, int]]:
        """What the robot executes from ``time_ns`` on: ``(plan, from_ns, to_ns)`` in order,
        each plan from its stamp (or ``time_ns``) until the next one's stamp (or its end)."""
        out = []
        for k, record in enumerate(self._plans):
            end = self._plans[k + 1].stamp_ns if k + 1 < len(self._plans) else record.end_ns
            end = min(end, record.end_ns)
            start = max(record.stamp_ns, time_ns)
            if start < end:
                out.append((record, start, end))
        return out
