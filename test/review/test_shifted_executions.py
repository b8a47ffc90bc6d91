"""The review times a plan the robot ran behind its stamps (late delivery) from its shift."""

from __future__ import annotations

from mobman_ros.review.plans import RecordedPlan
from mobman_ros.review.robot_events import RobotEvent
from mobman_ros.review.schedule import executions

NS = 1_000_000_000
T0 = 1_700_000_000 * NS


def test_a_shifted_run_and_its_handover_are_timed_from_the_reported_shift():
    first = RecordedPlan(T0, published_ns=T0 - NS, reported_duration=5.0)
    second = RecordedPlan(T0 + 2 * NS, published_ns=T0 + 2 * NS, reported_duration=5.0)
    shift = {"shift_s": "1.5"}
    events = [
        RobotEvent(T0 + 1 * NS, "WARN", "queued", first.name, "", {"plan": first.name, **shift}),
        RobotEvent(T0 + 3 * NS, "OK", "queued", second.name, "", {"plan": second.name, **shift}),
    ]
    ran = executions([first, second], events, bag_end_ns=T0 + 20 * NS)
    assert [(e.plan.name, e.shift_ns) for e in ran] == [
        (first.name, 3 * NS // 2),
        (second.name, 3 * NS // 2),
    ]
    assert ran[0].start_ns == T0 + 3 * NS // 2 and ran[0].end_ns == T0 + 7 * NS // 2
    assert ran[0].preempted and ran[0].end == f"preempted by {second.name}"
    assert ran[1].start_ns == T0 + 7 * NS // 2 and ran[1].end_ns == T0 + 17 * NS // 2
    assert ran[1].end == "done"


def test_without_a_shift_the_stamps_rule():
    plan = RecordedPlan(T0, published_ns=T0 - NS, reported_duration=5.0)
    (ran,) = executions([plan], [], bag_end_ns=T0 + 20 * NS)
    assert (ran.start_ns, ran.end_ns, ran.shift_ns) == (T0, T0 + 5 * NS, 0)
