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

import numpy as np

from mobman_ros.core.errors import PlanningInputError
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES
from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol.keys import KEY_DURATION
from mobman_ros.review.bag_reader import BagContents, BagMessage
from mobman_ros.review.diagnostics import number
from mobman_ros.review.planner_requests import PlanRequest
from mobman_ros.review.robot_events import RobotEvent
from mobman_ros.review.stamps import NS, plan_stamp, stamp_ns
from mobman_ros.review.topics import TOPIC_ARM, TOPIC_BASE, TOPIC_PLANNED_PATH, TOPIC_WHEEL


@dataclass
class RecordedPlan:
    """The trajectory messages of one stamp (ns), each part None when not recorded.

    arm, wheels: joint trajectories (t (S,) s from the stamp; positions, velocities,
    accelerations, effort (S, 3) / (S, 2)); base: the platform trajectory; path_t (P,) s and
    path_pose (P, 3) ``[x, y, heading]`` from planned_path. published_ns: when the first part
    was received.
    """

    stamp_ns: int
    published_ns: int
    arm: cv.JointTrajectoryArrays | None = None
    wheels: cv.JointTrajectoryArrays | None = None
    base: cv.BaseTrajectoryArrays | None = None
    path_t: np.ndarray | None = None
    path_pose: np.ndarray | None = None
    reported_duration: float | None = None  # s, the planner's duration_s (for stubs)

    @property
    def name(self) -> str:
        return cv.stamp_text(self.stamp_ns)

    @property
    def recorded(self) -> bool:
        """Whether any trajectory part was recorded (else a stub known from diagnostics)."""
        return any(p is not None for p in (self.arm, self.wheels, self.base, self.path_t))

    @property
    def duration(self) -> float:
        """Longest part, s; for a stub the planner's duration_s, else 0."""
        ends = [p.duration for p in (self.arm, self.wheels, self.base) if p is not None]
        if self.path_t is not None:
            ends.append(float(self.path_t[-1]))
        return max(ends) if ends else (self.reported_duration or 0.0)

    @property
    def end_ns(self) -> int:
        return self.stamp_ns + int(round(self.duration * NS))

    def platform(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Planned platform samples: t (S,) s and ``[x, y, heading]`` (S, 3), from the base
        trajectory, else the planned path; None without either."""
        if self.base is not None:
            return self.base.t, self.base.pose
        if self.path_t is not None:
            return self.path_t, self.path_pose
        return None


def recorded_plans(contents: BagContents, notes: list[str]) -> list[RecordedPlan]:
    """Every stamp's trajectory parts, in the order the plans were published. A part heard
    twice (latched replays) keeps its first copy; a malformed part is skipped with a note."""
    plans: dict[int, RecordedPlan] = {}

    def plan_of(message: BagMessage) -> RecordedPlan:
        stamp = stamp_ns(message.msg.header.stamp)
        if stamp not in plans:
            plans[stamp] = RecordedPlan(stamp, message.log_time_ns)
        plan = plans[stamp]
        plan.published_ns = min(plan.published_ns, message.log_time_ns)
        return plan

    def arm(msg: Any) -> cv.JointTrajectoryArrays:
        return cv.joint_trajectory_arrays(msg, ARM_JOINT_NAMES, "arm_trajectory")

    def wheels(msg: Any) -> cv.JointTrajectoryArrays:
        return cv.joint_trajectory_arrays(msg, WHEEL_JOINT_NAMES, "wheel_trajectory")

    parts = (
        (TOPIC_ARM, "arm", arm),
        (TOPIC_WHEEL, "wheels", wheels),
        (TOPIC_BASE, "base", cv.base_trajectory_arrays),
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
    for message in contents.find(TOPIC_PLANNED_PATH):
        plan = plan_of(message)
        if plan.path_t is not None:
            continue
        try:
            plan.path_t, plan.path_pose = planned_path_arrays(message.msg)
        except PlanningInputError as exc:
            notes.append(f"{TOPIC_PLANNED_PATH} of plan {plan.name} skipped: {exc}")
    return sorted(plans.values(), key=lambda p: (p.published_ns, p.stamp_ns))


def planned_path_arrays(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """t (P,) s from the header stamp and ``[x, y, heading]`` (P, 3) (heading unwrapped) of a
    planned_path; PlanningInputError unless the stamps increase and the poses are finite."""
    stamp = stamp_ns(msg.header.stamp)
    t = np.array([(stamp_ns(p.header.stamp) - stamp) / NS for p in msg.poses])
    pose = np.array(
        [
            [p.pose.position.x, p.pose.position.y, cv.quaternion_yaw(p.pose.orientation)]
            for p in msg.poses
        ]
    ).reshape(-1, 3)
    if t.size < 2 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(pose)):
        raise PlanningInputError(
            "planned_path needs 2+ poses with increasing stamps and finite positions"
        )
    pose[:, 2] = np.unwrap(pose[:, 2])
    return t, pose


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
        stub = stubs.setdefault(name, RecordedPlan(stamp, time_ns))
        stub.published_ns = min(stub.published_ns, time_ns)
        stub.reported_duration = stub.reported_duration or duration
    return sorted(plans + list(stubs.values()), key=lambda p: (p.published_ns, p.stamp_ns))
