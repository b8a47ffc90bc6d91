"""mobman_ros.protocol.records: planning records survive to_values -> KeyValue text ->
from_values, carry their outcome, and refuse values that are not theirs."""

from __future__ import annotations

import math
from dataclasses import fields, replace

import pytest

from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol import keys
from mobman_ros.protocol.levels import Level
from mobman_ros.protocol.records import (
    RECORDS,
    GenerationProgress,
    Outcome,
    PlanPublished,
    ProtocolError,
    Record,
    RequestFailed,
    RequestStopped,
    planning_record,
    text_values,
)

PROGRESS = GenerationProgress(
    request=3,
    generation=17,
    best_cost=12.345678912,
    mean_cost=math.inf,  # a generation with no valid individual
    best_so_far=math.nan,
    total_torque=1234.56789,
    manipulability_sum=0.0123456789,
    valid=0,
    evaluations=1800,
    elapsed_s=0.4321,
)
PUBLISHED = PlanPublished(
    request=4,
    source="ee_path",
    plan="1797306622.411209712",
    start="robot state",
    starts_in_s=0.412345678,
    duration_s=10.0,
    total_torque=98765.4321,
    manipulability_sum=3.14159265,
    cost=-2.5e-7,
    generations=3,
    evaluations=300,
    wall_time_s=0.0789,
    obstacles=2,
    via_points=20,
    history_best_cost=(5.0, math.nan, 3.25),
    history_mean_cost=(9.0, math.nan, 4.5),
    history_best_so_far=(5.0, 5.0, 3.25),
)
FAILED = RequestFailed(5, "replan", "no feasible motion: a: b, c")
STOPPED = RequestStopped(6, "ee_path", "superseded by request 7 before it started", by=7)
CANCELLED = RequestStopped(8, "obstacles", "cancelled by ~/cancel")
ALL = (PROGRESS, PUBLISHED, FAILED, STOPPED, CANCELLED)


def through_a_message(record: Record) -> dict[str, str]:
    """The record's values as a DiagnosticStatus carries them, read back as text."""
    status = cv.diagnostic_status("x: planning", record.LEVEL, record.message, record.to_values())
    assert Level.of(status.level) is record.LEVEL
    return cv.status_values(status)


def same_up_to_6_digits(a: Record, b: Record) -> None:
    assert type(a) is type(b)
    for f in fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, float):
            assert y == pytest.approx(x, rel=1e-5, nan_ok=True), f.name
        elif isinstance(x, tuple):
            assert y == pytest.approx(x, rel=1e-5, nan_ok=True), f.name
        else:
            assert y == x, f.name


@pytest.mark.parametrize("record", ALL, ids=lambda r: f"{type(r).__name__}-{r.request}")
def test_a_record_survives_the_message_round_trip(record: Record) -> None:
    text = through_a_message(record)
    assert text == text_values(record.to_values())  # the node and the protocol write alike
    assert text[keys.KEY_OUTCOME] == record.OUTCOME.value
    back = planning_record(text)
    same_up_to_6_digits(record, back)
    # once written as text, the values are a fixed point
    assert through_a_message(back) == text


def test_values_keep_the_keys_readers_know() -> None:
    """Field names are the documented value keys; the published plan's keys are those
    the planner emitted before the records (plus outcome)."""
    published = PUBLISHED.to_values()
    assert list(published)[:1] == [keys.KEY_OUTCOME]
    assert set(published) == {
        "outcome", "request", "source", "plan", "start", "starts_in_s", "duration_s",
        "total_torque", "manipulability_sum", "cost", "generations", "evaluations",
        "wall_time_s", "obstacles", "via_points", "history_best_cost", "history_mean_cost",
        "history_best_so_far",
    }  # fmt: skip
    known = {v for k, v in vars(keys).items() if k.startswith("KEY_")}
    for record in ALL:
        assert set(record.to_values()) <= known, type(record).__name__
    assert published["history_best_cost"] == "[5, nan, 3.25]"
    assert through_a_message(PUBLISHED)["cost"] == "-2.5e-07"


def test_optional_values_are_left_out_and_read_back_as_none() -> None:
    bare = replace(PUBLISHED, via_points=None, history_best_cost=None)
    values = text_values(bare.to_values())
    assert keys.KEY_VIA_POINTS not in values and keys.KEY_HISTORY_BEST not in values
    back = PlanPublished.from_values(values)
    assert back.via_points is None and back.history_best_cost is None
    assert back.history_mean_cost == pytest.approx(PUBLISHED.history_mean_cost, nan_ok=True)
    assert "by" not in CANCELLED.to_values()
    assert RequestStopped.from_values(text_values(CANCELLED.to_values())).by is None


def test_messages_are_the_ones_humans_and_logs_read() -> None:
    assert PROGRESS.message == "request 3: generation 17"
    assert PUBLISHED.message == "request 4: plan 1797306622.411209712 published (robot state)"
    assert FAILED.message == "request 5 failed: no feasible motion: a: b, c"
    assert STOPPED.message == "request 6 superseded by request 7 before it started"
    assert [r.LEVEL for r in (PROGRESS, PUBLISHED, FAILED, CANCELLED)] == [
        Level.OK,
        Level.OK,
        Level.ERROR,
        Level.WARN,
    ]


def test_every_outcome_has_one_record() -> None:
    assert set(RECORDS) == {o.value for o in Outcome}
    assert all(RECORDS[o.value].OUTCOME is o for o in Outcome)


def test_values_that_are_not_the_record_are_refused() -> None:
    good = text_values(PUBLISHED.to_values())
    assert planning_record({"request": "4", "attempt": "1"}) is None  # a handover retry
    with pytest.raises(ProtocolError, match="outcome 'failed'"):
        RequestFailed.from_values(good)
    with pytest.raises(ProtocolError, match="unknown outcome 'maybe'"):
        planning_record({**good, "outcome": "maybe"})
    with pytest.raises(ProtocolError, match="needs the value 'plan'"):
        planning_record({k: v for k, v in good.items() if k != "plan"})
    with pytest.raises(ProtocolError, match="'generations'"):
        planning_record({**good, "generations": "many"})
    with pytest.raises(ProtocolError, match="list of numbers"):
        planning_record({**good, "history_mean_cost": "[1, two]"})
