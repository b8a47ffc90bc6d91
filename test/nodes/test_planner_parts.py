"""The planner node's ROS-free parts: plan timeline, obstacle store, latest-wins worker."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from mobman_ros.core.handover import state_at
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.scenario import load_scenario
from mobman_ros.nodes.conversions import wheel_motion
from mobman_ros.nodes.obstacle_store import ObstacleStore
from mobman_ros.nodes.timeline import NS, PlanTimeline, PublishedPlan
from mobman_ros.nodes.worker import LatestRequestWorker

T0 = 1_000 * NS


@pytest.fixture(scope="module")
def paper(config_dir):
    scenario = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")
    return scenario, plan_scenario(scenario).plan


def record(scenario, plan, stamp_ns, wheels=(0.0, 0.0)):
    return PublishedPlan(stamp_ns, plan, *wheel_motion(plan, scenario.robot, wheels))


# -- timeline -------------------------------------------------------------------------------


def test_timeline_follows_the_last_started_plan_and_rests_at_its_end(paper):
    scenario, plan = paper
    timeline = PlanTimeline()
    assert not timeline.busy(T0)
    timeline.add(record(scenario, plan, T0))
    second = T0 + 2 * NS
    timeline.add(record(scenario, plan, second, wheels=(5.0, 6.0)))
    assert timeline.busy(second + 4 * NS) and not timeline.busy(second + 5 * NS)
    q, qd, wheels = timeline.state(T0 + NS)  # the first plan, 1 s in
    expected_q, expected_qd, _ = state_at(plan, 1.0)
    np.testing.assert_allclose(q, expected_q)
    np.testing.assert_allclose(qd, expected_qd)
    q, _, wheels = timeline.state(second)  # the second plan at its start
    np.testing.assert_allclose(q, plan.q[0])
    np.testing.assert_allclose(wheels, [5.0, 6.0])
    q, qd, _ = timeline.state(second + 60 * NS)  # long after: at rest at the end
    np.testing.assert_allclose(q, plan.q[-1])
    np.testing.assert_allclose(qd, np.zeros(6), atol=1e-9)
    q, _, _ = timeline.state(T0 - NS)  # before anything starts: the first plan's start
    np.testing.assert_allclose(q, plan.q[0])


def test_a_plan_drops_the_recorded_plans_stamped_after_it(paper):
    scenario, plan = paper
    timeline = PlanTimeline()
    timeline.add(record(scenario, plan, T0))
    timeline.add(record(scenario, plan, T0 + 10 * NS))  # starts later ...
    timeline.add(record(scenario, plan, T0 + 1 * NS))  # ... replaced before it started
    assert timeline.last.stamp_ns == T0 + NS
    assert timeline.active(T0 + 12 * NS).stamp_ns == T0 + NS
    assert not timeline.busy(T0 + 7 * NS)


def test_wheel_angles_continue_from_the_plan_being_left(paper):
    scenario, plan = paper
    first = record(scenario, plan, T0, wheels=(1.0, 2.0))
    _, _, wheels = first.state(T0 + int(2.5 * NS))
    k = int(np.argmin(np.abs(plan.t - 2.5)))
    np.testing.assert_allclose(wheels, first.wheel_angles[k], atol=1e-9)


# -- obstacle store -------------------------------------------------------------------------


def test_obstacles_upsert_by_id_and_report_changes():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    triangle = np.array([[5.0, 5.0], [6.0, 5.0], [6.0, 6.0]])
    store = ObstacleStore((triangle,))
    assert store.upsert(3, square) is True
    assert store.upsert(3, square.copy()) is False  # heard again: no change, no replan
    assert store.upsert(1, square + 2.0) is True
    assert list(store.named()) == ["static 0", "id 1", "id 3"]
    np.testing.assert_array_equal(store.polygons()[1], square + 2.0)
    assert store.upsert(3, square + 1.0) is True
    assert store.upsert(3, None) is True and store.upsert(3, None) is False
    assert len(store.polygons()) == 2
    assert store.set_static(()) is True and store.set_static(()) is False
    assert list(store.named()) == ["id 1"]


# -- worker ---------------------------------------------------------------------------------


class BlockingHandler:
    """Records requests; a request whose payload is "block" runs until it must stop."""

    def __init__(self) -> None:
        self.started: list[int] = []
        self.finished: list[tuple[int, str]] = []
        self.running = threading.Event()
        self.done = threading.Event()
        self.worker: LatestRequestWorker | None = None

    def __call__(self, request, should_stop) -> None:
        self.started.append(request.id)
        self.running.set()
        while request.payload == "block" and not should_stop():
            threading.Event().wait(0.005)
        with self.worker.lock:
            published = self.worker.is_current(request.id)
        outcome = "published" if published else self.worker.stop_reason(request.id)
        self.finished.append((request.id, outcome))
        self.done.set()


def make_worker():
    handler = BlockingHandler()
    worker = LatestRequestWorker(handler)
    handler.worker = worker
    return handler, worker


def test_a_new_request_stops_the_running_one_and_only_the_latest_publishes():
    handler, worker = make_worker()
    try:
        first, _ = worker.submit("ee_path", "block")
        assert handler.running.wait(5)
        second, dropped = worker.submit("ee_path", "quick")
        assert dropped is None  # the first had started: it is stopped, not dropped
        assert wait_until(lambda: len(handler.finished) == 2)
        assert handler.finished == [
            (first.id, f"superseded by request {second.id}"),
            (second.id, "published"),
        ]
    finally:
        worker.stop()


def test_a_waiting_request_is_replaced_without_running():
    handler, worker = make_worker()
    try:
        worker.submit("ee_path", "block")
        assert handler.running.wait(5)
        _, dropped_none = worker.submit("obstacles", "quick")
        third, dropped = worker.submit("replan", "quick")
        assert dropped_none is None and dropped is not None and dropped.id == 2
        assert wait_until(lambda: len(handler.finished) == 2)
        assert [r for r, _ in handler.finished] == [1, third.id]
        assert 2 not in handler.started
    finally:
        worker.stop()


def test_cancel_stops_the_running_request_and_names_it():
    handler, worker = make_worker()
    try:
        first, _ = worker.submit("ee_path", "block")
        assert handler.running.wait(5)
        assert worker.cancel() == [first.id]
        assert wait_until(lambda: handler.finished)
        assert handler.finished == [(first.id, "cancelled by ~/cancel")]
        assert worker.cancel() == []
    finally:
        worker.stop()


def test_a_failing_handler_does_not_kill_the_worker():
    errors = []
    calls = []

    def handler(request, should_stop):
        calls.append(request.id)
        if request.payload == "boom":
            raise RuntimeError("boom")

    worker = LatestRequestWorker(handler, on_error=lambda r, e: errors.append((r.id, str(e))))
    try:
        worker.submit("x", "boom")
        assert wait_until(lambda: errors)
        worker.submit("x", "fine")
        assert wait_until(lambda: len(calls) == 2)
        assert errors == [(1, "boom")]
    finally:
        worker.stop()


def wait_until(predicate, timeout: float = 5.0) -> bool:
    event = threading.Event()
    for _ in range(int(timeout / 0.005)):
        if predicate():
            return True
        event.wait(0.005)
    return bool(predicate())


# -- guarded callbacks ----------------------------------------------------------------------


class RecordingLogger:
    def __init__(self) -> None:
        self.errors: list[str] = []

    def error(self, message: str) -> None:
        self.errors.append(message)


def test_a_failing_callback_is_logged_and_a_service_answers_unsuccessfully():
    from std_srvs.srv import Trigger

    from mobman_ros.nodes.diagnostics import guarded

    logger = RecordingLogger()

    def on_message(msg):
        raise KeyError(msg)

    def on_service(request, response):
        raise RuntimeError("broken")

    assert guarded(on_message, logger)("x") is None
    response = guarded(on_service, logger)(Trigger.Request(), Trigger.Response())
    assert response.success is False and "RuntimeError('broken')" in response.message
    assert len(logger.errors) == 2 and "on_message failed: KeyError('x')" in logger.errors[0]
    assert guarded(lambda a, b: b, logger)(1, 2) == 2  # results pass through


def test_the_warm_up_runs_before_the_first_request():
    order = []
    release = threading.Event()

    def warm_up():
        release.wait(5)
        order.append("warm-up")

    worker = LatestRequestWorker(lambda r, s: order.append(r.id), warm_up=warm_up)
    try:
        worker.submit("ee_path", None)  # waits for the warm-up
        release.set()
        assert wait_until(lambda: len(order) == 2)
        assert order == ["warm-up", 1]
    finally:
        worker.stop()
