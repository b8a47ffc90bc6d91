"""The fake robot's execution statuses as typed records (ROS-free).

Each status of ``mobman_fake_robot: execution`` (msg_docs/fake_robot_node.md) is a
:class:`ExecutionStatus`: its level, its state (:class:`ExecutionState`, the ``state`` value), its
message (for humans and logs) and its values (``plan``, the tracking figures). A reader
takes the record from the values with :meth:`ExecutionStatus.from_values` and never parses
message text.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum

from mobman_ros.protocol.keys import KEY_PLAN, KEY_STATE
from mobman_ros.protocol.levels import Level


class ExecutionState(StrEnum):
    """What the fake robot reports about a plan or itself (the ``state`` value)."""

    QUEUED = "queued"
    EXECUTING = "executing"
    DONE = "done"
    PREEMPTED = "preempted"
    REFUSED = "refused"
    IDLE = "idle"
    REFERENCE = "reference"  # a planned_path or base trajectory taken as the reference only
    STOPPING = "stopping"
    STOPPED = "stopped"  # a stop plan (msg_docs/safety.md): executing, done


# Every state's text (``in ExecutionState`` refuses a plain string on Python 3.11).
_STATES = frozenset(s.value for s in ExecutionState)


def execution_state(values: Mapping[str, str]) -> ExecutionState | None:
    """The ``state`` value of a status's values, or None when it is not an execution state
    (a status of another kind)."""
    state = values.get(KEY_STATE, "")
    return ExecutionState(state) if state in _STATES else None


# The states that end a plan's execution.
FINAL_STATES = frozenset({ExecutionState.DONE, ExecutionState.PREEMPTED, ExecutionState.STOPPED})


@dataclass
class ExecutionStatus:
    """One execution status: level, state, message and values (``plan``, figures)."""

    level: Level
    state: ExecutionState
    message: str
    values: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.state = ExecutionState(self.state)  # a state's text is taken; another refused

    @property
    def plan(self) -> str:
        """The plan's stamp text, or "" for a status about the robot itself."""
        return str(self.values.get(KEY_PLAN, ""))

    def to_values(self) -> dict:
        """The status's values as published: ``state`` first, then its own values."""
        return {KEY_STATE: self.state.value, **self.values}

    @classmethod
    def from_values(
        cls, level: Level, message: str, values: Mapping[str, str]
    ) -> ExecutionStatus | None:
        """The record of a published status, or None when its ``state`` value is not a
        robot state (a status of another kind)."""
        state = execution_state(values)
        if state is None:
            return None
        own = {k: v for k, v in values.items() if k != KEY_STATE}
        return cls(level, state, message, own)
