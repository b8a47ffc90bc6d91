"""The fake robot's execution statuses in ``/diagnostics`` as events: which plan was queued,
executing, done, preempted or refused when, and the tracking figures it reported
(``mobman_ros.nodes.fake_robot_node``)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from mobman_ros.protocol import names as sn
from mobman_ros.protocol.execution import FINAL_STATES, ExecutionState, execution_state
from mobman_ros.protocol.keys import KEY_EE_MAX, KEY_PLAN
from mobman_ros.review.diagnostics import Status


@dataclass
class RobotEvent:
    """A fake-robot execution status: time (ns), level, state, plan name and values."""

    time_ns: int
    level: str
    state: ExecutionState
    plan: str
    message: str
    values: dict[str, str]


def robot_events(all_statuses: Sequence[Status]) -> list[RobotEvent]:
    """The fake robot's execution statuses, by their ``state`` value (the message is only
    shown)."""
    out = []
    for status in all_statuses:
        if not _is_robot(status):
            continue
        state = execution_state(status.values)
        if state is None:
            continue
        out.append(
            RobotEvent(
                status.time_ns,
                status.level,
                state,
                status.values.get(KEY_PLAN, ""),
                status.message,
                status.values,
            )
        )
    return out


def final_robot_values(name: str, events: Sequence[RobotEvent]) -> dict[str, str]:
    """The last tracking figures the robot reported for plan ``name``: its done or
    preempted event, else its last executing status."""
    final = [e for e in events if e.plan == name and e.state in FINAL_STATES]
    running = [
        e
        for e in events
        if e.plan == name
        and e.state in (ExecutionState.EXECUTING, ExecutionState.STOPPING)
        and KEY_EE_MAX in e.values
    ]
    chosen = final[-1] if final else running[-1] if running else None
    return dict(chosen.values) if chosen else {}


def _is_robot(status: Status) -> bool:
    return sn.ROBOT_EXECUTION.matches(status.name) or sn.is_node(
        status.hardware_id, sn.FAKE_ROBOT_NODE
    )
