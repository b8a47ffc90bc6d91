"""The plans of a recorded run, read from their trajectory messages.

A plan is the ``arm_trajectory``, ``wheel_trajectory``, ``base_trajectory`` and
``planned_path`` of one ``header.stamp`` (its start time and identity, named
``sec.nanosec``). A plan the diagnostics name whose trajectories are not in the bag is kept
as a stub (its length from the planner's ``duration_s``), so its execution still has a row
(:func:`with_stubs`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from mobman_ros.core.errors import PlanningInputError
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES
from mobman_ros.core.trajectory_set import JointSamples, TrajectorySet
from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol.keys import KEY_DURATION
from mobman_ros.review.bag_reader import BagContents, BagMessage
from mobman_ros.review.diagnostics import number
from mobman_ros.review.planner_requests import PlanRequest
from mobman_ros.review.robot_events import RobotEvent
from mobman_ros.review.stamps import plan_stamp, stamp_ns
from mobman_ros.review.topics import TOPIC_ARM, TOPIC_BASE, TOPIC_PLANNED_PATH, TOPIC_WHEEL


@dataclass
class RecordedPlan(TrajectorySet):
    """The trajectory messages of one stamp (ns) as a trajectory set, each part None when
    not recorded. published_ns: when the first part was received."""

    published_ns: int = 0
    reported_duration: float | None = None  # s, the planner's duration_s (for stubs)

    @property
    def name(self) -> str:
        return cv.stamp_text(self.stamp_ns)

    @property
    def recorded(self) -> bool:
        """Whether any trajectory part was recorded (else a stub known from diagnostics)."""
        return any(p is not None for p in (self.arm, self.wheels, self.base, self.path))

    @property
    def duration(self) -> float:
        """The set's duration, s; for a stub the planner's duration_s, else 0."""
        if self.recorded:
            return super().duration
        return self.reported_duration or 0.0


def recorded_plans(contents: BagContents, notes: list[str]) -> list[RecordedPlan]:
    """Every stamp's trajectory parts, in the order the plans were published. A part heard
    twice (latched replays) keeps its first copy; a malformed part is skipped with a note."""
    plans: dict[int, RecordedPlan] = {}

    def plan_of(message: BagMessage) -> RecordedPlan:
        stamp = stamp_ns(message.msg.header.stamp)
        if stamp not in plans:
            plans[stamp] = RecordedPlan(stamp, published_ns=message.log_time_ns)
        plan = plans[stamp]
        plan.published_ns = min(plan.published_ns, message.log_time_ns)
        return plan

    def arm(msg: Any) -> JointSamples:
        return cv.joint_trajectory_arrays(msg, ARM_JOINT_NAMES, "arm_trajectory")

    def wheels(msg: Any) -> JointSamples:
        return cv.joint_trajectory_arrays(msg, WHEEL_JOINT_NAMES, "wheel_trajectory")

    parts = (
        (TOPIC_ARM, "arm", arm),
        (TOPIC_WHEEL, "wheels", wheels),
        (TOPIC_BASE, "base", cv.base_trajectory_arrays),
        (TOPIC_PLANNED_PATH, "path", cv.planned_path_arrays),
    )
    for topic, attribute, convert in parts:
        for message in contents.find(topic):
            plan = plan_of(message)
            if getattr(plan, attribute) is not None:
                continue
            try:
                setattr(plan, attribute, convert(message.msg))
            except PlanningInputError as exc:
                notes.append(f"{topic} of plan {plan.name} skipped: {exc}")
    return sorted(plans.values(), key=lambda p: (p.published_ns, p.stamp_ns))


def with_stubs(
    plans: list[RecordedPlan], requests: Sequence[PlanRequest], events: Sequence[RobotEvent]
) -> list[RecordedPlan]:
    """The recorded plans plus a stub (no parts) for each plan the diagnostics name but the
    bag lacks the trajectories of, in publication order: executions still get a row."""
    known = {p.name for p in plans}
    stubs: dict[str, RecordedPlan] = {}
    mentions = [
        (r.outcome_ns, r.plan_name, number(r.values, KEY_DURATION))
        for r in requests
        if r.plan_name and r.outcome_ns is not None
    ]
    mentions += [
        (e.time_ns, e.plan, None)
        for e in events
        if e.state in ("queued", "executing", "done", "preempted", "refused")
    ]
    for time_ns, name, duration in mentions:
        stamp = plan_stamp(name or "")
        if stamp is None or name in known:
            continue
        stub = stubs.setdefault(name, RecordedPlan(stamp, published_ns=time_ns))
        stub.published_ns = min(stub.published_ns, time_ns)
        stub.reported_duration = stub.reported_duration or duration
    return sorted(plans + list(stubs.values()), key=lambda p: (p.published_ns, p.stamp_ns))
