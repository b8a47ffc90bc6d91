"""Which plan ran when: the executed schedule rebuilt from the plans' stamps.

The rule is the one the robot follows (msg_docs/trajectories.md): a plan runs from its stamp
(plus the ``shift_s`` the robot reported for a late delivery) until its end or the start of
the next plan; a plan published later drops the plans stamped at or after it
(:func:`mobman_ros.core.schedule.supersede`); a plan the robot refused never runs. A stub
of unknown length runs until the robot said it ended. Times are ns since the epoch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mobman_ros.core.schedule import supersede
from mobman_ros.protocol.execution import FINAL_STATES, ExecutionState
from mobman_ros.protocol.keys import KEY_SHIFT
from mobman_ros.review.plans import RecordedPlan
from mobman_ros.review.robot_events import RobotEvent, final_robot_values
from mobman_ros.review.stamps import NS


@dataclass
class Execution:
    """One plan's turn on the robot: [start_ns, end_ns) and how it ended.

    end: 'done', 'preempted by <plan>', 'running at the end of the bag', 'refused',
    'replaced before its start' or 'not started (bag ended)'. Tracking figures are None
    when they cannot be computed (:func:`mobman_ros.review.tracking.track`).
    """

    plan: RecordedPlan
    start_ns: int
    end_ns: int
    end: str
    preempted: bool = False
    shift_ns: int = 0  # how far behind its stamps the robot ran it (late delivery), ns
    samples: int = 0
    ee_max: float | None = None
    ee_rms: float | None = None
    slip_odom: float | None = None
    slip_asked: float | None = None
    diag: dict[str, str] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return max(0.0, (self.end_ns - self.start_ns) / NS)

    @property
    def ran(self) -> bool:
        return self.end_ns > self.start_ns


def executions(
    plans: Sequence[RecordedPlan], events: Sequence[RobotEvent], bag_end_ns: int | None
) -> list[Execution]:
    """Each recorded plan's turn (module docstring), in start order, the plans the robot
    refused and those replaced before their start included (they did not run); tracking
    figures are filled by :func:`mobman_ros.review.tracking.track`."""
    refused = {e.plan for e in events if e.state == ExecutionState.REFUSED}
    shifts = {
        e.plan: int(round(float(e.values[KEY_SHIFT]) * NS))
        for e in events
        if e.state in ("queued", "executing") and KEY_SHIFT in e.values
    }
    kept: list[RecordedPlan] = []
    dropped: list[RecordedPlan] = []
    for plan in plans:  # publication order
        if plan.name in refused:
            continue
        kept, replaced = supersede(kept, plan)
        dropped += replaced
    kept.sort(key=lambda p: p.stamp_ns)
    out = []
    for k, plan in enumerate(kept):
        shift = shifts.get(plan.name, 0)
        start = plan.stamp_ns + shift
        end, how, preempted = plan.end_ns + shift, "done", False
        if not plan.duration:  # a stub of unknown length: until the robot said so
            ends = [e.time_ns for e in events if e.plan == plan.name and e.state in FINAL_STATES]
            end = ends[-1] if ends else bag_end_ns if bag_end_ns is not None else start
        if k + 1 < len(kept):
            following = kept[k + 1]
            next_start = following.stamp_ns + shifts.get(following.name, 0)
            if next_start < end:
                end, how, preempted = next_start, f"preempted by {following.name}", True
        if bag_end_ns is not None and end > bag_end_ns:
            end = max(start, bag_end_ns)
            how = "running at the end of the bag" if end > start else "not started (bag ended)"
            preempted = False
        out.append(Execution(plan, start, end, how, preempted, shift))
    out += [Execution(p, p.stamp_ns, p.stamp_ns, "replaced before its start") for p in dropped]
    out += [Execution(p, p.stamp_ns, p.stamp_ns, "refused") for p in plans if p.name in refused]
    for execution in out:
        execution.diag = final_robot_values(execution.plan.name, events)
    return sorted(out, key=lambda e: e.start_ns)


def plan_time_segments(runs: Sequence[Execution]) -> list[tuple[Execution, float, float]]:
    """The executions that ran: (execution, first, last) in s of plan time (from the plan's
    stamp, plus the shift of a late delivery)."""
    out = []
    for e in runs:
        if e.ran:
            zero = e.plan.stamp_ns + e.shift_ns
            out.append((e, max(0.0, (e.start_ns - zero) / NS), (e.end_ns - zero) / NS))
    return out


def segment_samples(t: np.ndarray, first: float, last: float) -> np.ndarray:
    """Indices of the plan samples at t (S,) s inside a segment [first, last] s."""
    return np.flatnonzero((t >= first - 1e-9) & (t <= last + 1e-9))
