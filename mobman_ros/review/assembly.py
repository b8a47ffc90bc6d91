"""The review of a read bag, put together from its stages.

Everything is computed from the recorded messages where they allow it, and set beside what
the nodes said in ``/diagnostics``: :mod:`.plans` (the plans' trajectories),
:mod:`.planner_requests` and :mod:`.robot_events` (what the nodes reported),
:mod:`.executed_motion` (what the robot did), :mod:`.schedule` (which plan ran when) and
:mod:`.tracking` (how well). Times are ns since the epoch inside, seconds from the bag's
first message in the tables. Robot geometry (link lengths for w and forward kinematics) is
``RobotParams()``: the bag does not carry it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mobman_ros.core.robot import RobotParams
from mobman_ros.review.bag_reader import BagContents
from mobman_ros.review.diagnostics import statuses
from mobman_ros.review.executed_motion import Executed, executed_motion
from mobman_ros.review.planner_requests import PlanRequest, plan_requests
from mobman_ros.review.plans import RecordedPlan, recorded_plans, with_stubs
from mobman_ros.review.robot_events import RobotEvent, robot_events
from mobman_ros.review.scene_inputs import obstacle_polygons, requested_paths
from mobman_ros.review.schedule import Execution, executions
from mobman_ros.review.stamps import NS
from mobman_ros.review.topics import EXPECTED_TOPICS
from mobman_ros.review.tracking import track


@dataclass
class Review:
    """Everything the tables and figures show; t0_ns is the bag's first message."""

    contents: BagContents
    robot: RobotParams
    t0_ns: int
    plans: list[RecordedPlan]
    requests: list[PlanRequest]
    events: list[RobotEvent]
    executed: Executed
    executions: list[Execution]
    obstacles: list[np.ndarray]
    ee_paths: list[tuple[int, np.ndarray]]
    missing: list[str]
    notes: list[str]

    def seconds(self, time_ns: int | None) -> float | None:
        """A time (ns since the epoch) as s from the bag's first message, or None."""
        return None if time_ns is None else (time_ns - self.t0_ns) / NS

    def plan_seconds(self, zero_ns: int, elapsed: np.ndarray) -> np.ndarray:
        """Times ``elapsed`` (s after ``zero_ns``, ns since the epoch) as s from the bag's
        first message."""
        return (zero_ns - self.t0_ns) / NS + elapsed

    def plan_by_name(self, name: str | None) -> RecordedPlan | None:
        return next((p for p in self.plans if p.name == name), None)


def review(contents: BagContents, robot: RobotParams | None = None) -> Review:
    """Assemble the review of a read bag."""
    robot = robot or RobotParams()
    notes = list(contents.notes)
    missing = [t for t in EXPECTED_TOPICS if not contents.find(t)]
    plans = recorded_plans(contents, notes)
    all_statuses = statuses(contents)
    events = robot_events(all_statuses)
    requests = plan_requests(all_statuses)
    plans = with_stubs(plans, requests, events)
    executed = executed_motion(contents, robot, notes)
    bag_end = executed.last_ns()
    if bag_end is None:
        bag_end = contents.end_ns
    runs = executions(plans, events, bag_end)
    for execution in runs:
        track(execution, executed, robot)
    return Review(
        contents,
        robot,
        contents.start_ns or 0,
        plans,
        requests,
        events,
        executed,
        runs,
        obstacle_polygons(contents, notes),
        requested_paths(contents),
        missing,
        notes,
    )
