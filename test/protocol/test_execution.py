"""The fake robot's execution statuses as records (mobman_ros/protocol/execution.py)."""

from __future__ import annotations

import pytest

from mobman_ros.protocol.execution import (
    FINAL_STATES,
    ExecutionState,
    ExecutionStatus,
    execution_state,
)
from mobman_ros.protocol.keys import KEY_PLAN, KEY_STATE
from mobman_ros.protocol.levels import Level
from mobman_ros.protocol.records import text_values


@pytest.mark.parametrize("state", list(ExecutionState))
def test_a_status_reads_back_from_its_published_values(state):
    status = ExecutionStatus(Level.OK, state, f"{state} plan 12.5", {KEY_PLAN: "12.5", "x": 1.5})
    values = text_values(status.to_values())
    assert values[KEY_STATE] == state.value
    back = ExecutionStatus.from_values(Level.OK, status.message, values)
    assert back.state is state
    assert back.plan == "12.5"
    assert back.values == {KEY_PLAN: "12.5", "x": values["x"]}
    assert KEY_STATE not in back.values


def test_a_status_of_another_kind_is_no_execution_status():
    assert execution_state({"outcome": "published"}) is None
    assert execution_state({KEY_STATE: "flying"}) is None
    # the message is never read: a first word that names a state does not make one
    assert ExecutionStatus.from_values(Level.OK, "done plan 3", {KEY_PLAN: "3"}) is None


def test_final_states_end_a_plan_and_compare_equal_to_their_text():
    assert FINAL_STATES == {"done", "preempted", "stopped"}
    assert ExecutionState.EXECUTING not in FINAL_STATES
    assert ExecutionStatus(Level.OK, ExecutionState.IDLE, "idle").plan == ""


def test_a_status_takes_a_states_text_and_refuses_another():
    assert ExecutionStatus(Level.OK, "executing", "").state is ExecutionState.EXECUTING
    with pytest.raises(ValueError):
        ExecutionStatus(Level.OK, "flying", "")
