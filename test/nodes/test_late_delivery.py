"""Late delivery (msg_docs/trajectories.md): plans that reach the robot after their stamp.

The planner's four trajectory topics are remapped to ``late/...``; a relay in the test holds
every message DELAY_S before republishing it on the fake robot's topics, much longer than the
planner's start_lead (0.2 s), as a loaded machine did (issue 11: 1.7 s). The plan from rest
must run whole, shifted behind its stamps; the handover plan that follows must inherit the
shift and switch without a refusal.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Path as PathMsg

from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.qos import LATCHED
from mobman_ros.protocol import names as sn
from mobman_ros.protocol.records import Outcome
from support.probe import LATCHED_IN

from .conftest import PLAN_TOPICS

pytestmark = pytest.mark.integration

DELAY_S = 1.5
NS = 1_000_000_000
# Room for a loaded machine: 8 s plans and a handover 2 s ahead (retries 4 and 8 s ahead),
# so the handover falls inside the first plan even after a slow plan and a retry, and the
# delayed handover plan still arrives before its shifted start.
ROOM = ["-p", "duration:=8.0", "-p", "handover_delay:=2.0"]


class DelayedRelay:
    """Republishes ``late/<topic>`` on ``<topic>`` DELAY_S after each message arrived."""

    def __init__(self, probe, delay_s: float) -> None:
        self.probe, self.delay_ns = probe, int(delay_s * NS)
        self.publishers = {}
        for topic, msg_type in PLAN_TOPICS.items():
            probe.subscribe(f"late/{topic}", msg_type, LATCHED_IN)
            self.publishers[topic] = probe.node.create_publisher(msg_type, topic, LATCHED)
        self.forwarded = {topic: 0 for topic in PLAN_TOPICS}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="relay")
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(0.01):
            for topic, publisher in self.publishers.items():
                received = self.probe.received(f"late/{topic}")
                for arrived, msg in received[self.forwarded[topic] :]:
                    if time.time_ns() < arrived + self.delay_ns:
                        break
                    publisher.publish(msg)
                    self.forwarded[topic] += 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)


@pytest.fixture
def late_graph(launch, config_dir):
    remaps = [arg for topic in PLAN_TOPICS for arg in ("-r", f"{topic}:=late/{topic}")]
    graph = launch(
        [
            (
                "mobman_ros.nodes.planner_node",
                ["--params-file", str(config_dir / "planner.yaml"), *ROOM, *remaps],
            ),
            (
                "mobman_ros.nodes.fake_robot_node",
                ["--params-file", str(config_dir / "fake_robot.yaml")],
            ),
        ]
    )
    relay = DelayedRelay(graph.probe, DELAY_S)
    graph.wait_status(lambda s: cv.status_values(s).get("robot_state") == "fresh", timeout=60)
    yield graph
    relay.close()
    graph.close()


def robot_status(graph, state: str, plan: str, since: int = 0, timeout: float = 30.0):
    """The robot's first ``state`` event for ``plan`` (for "executing": the start event, with
    ``joined_at_s``, not the periodic status, which can come first in the same tick)."""

    def match(s):
        values = cv.status_values(s)
        return (
            sn.ROBOT_EXECUTION.matches(s.name)
            and values.get("state") == state
            and plan in s.message
            and (state != "executing" or "joined_at_s" in values)
        )

    return graph.wait_status(match, since, timeout)


def published(graph, since: int) -> dict:
    status = graph.wait_status(
        lambda s: (
            sn.PLANNER_PLANNING.matches(s.name)
            and (cv.status_outcome(s) == Outcome.PUBLISHED or s.level == DiagnosticStatus.ERROR)
        ),
        since,
        timeout=30,
    )
    assert status.level == DiagnosticStatus.OK, status.message
    return cv.status_values(status)


def test_plans_delivered_late_run_shifted_and_hand_over_without_a_refusal(late_graph):
    try:
        _late_run(late_graph)
    except (AssertionError, KeyError) as exc:  # with the last diagnostics and the node logs
        late_graph.fail_with_logs(f"{exc}")


def _late_run(late_graph) -> None:
    graph = late_graph
    path_pub = graph.probe.publisher("ee_path", PathMsg)
    mark = graph.mark()
    path_pub.publish(cv.path_msg(np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]]), "map"))
    first = published(graph, mark)
    assert first["start"] == "robot state"

    queued = cv.status_values(robot_status(graph, "queued", first["plan"], mark))
    shift = float(queued["shift_s"])
    assert DELAY_S - 0.5 < shift < DELAY_S + 5.0, queued  # late by the delay minus the lead
    executing = cv.status_values(robot_status(graph, "executing", first["plan"], mark))
    assert float(executing["joined_at_s"]) == 0.0

    # a second path while the first runs (robot time 0.5 s in): a handover plan, also late
    graph.wait_status(
        lambda s: (
            sn.ROBOT_EXECUTION.matches(s.name)
            and first["plan"] in s.message
            and float(cv.status_values(s).get("elapsed_s", 0.0)) >= 0.5
        ),
        mark,
    )
    mark = graph.mark()
    path_pub.publish(cv.path_msg(np.array([[0.5, 0.5, 1.2]]), "map"))
    second = published(graph, mark)
    assert second["start"] == "handover"
    queued = cv.status_values(robot_status(graph, "queued", second["plan"], mark))
    assert float(queued["shift_s"]) == pytest.approx(shift)  # the shift carries over
    switch = cv.status_values(robot_status(graph, "executing", second["plan"], mark))
    assert float(switch["start_mismatch"]) < 2e-3
    done = cv.status_values(robot_status(graph, "done", second["plan"], mark, timeout=60.0))
    assert float(done["ee_error_max_m"]) < 0.01 and float(done["slip_max_m_s"]) < 1e-3
    refusals = [s.message for s in graph.statuses() if s.level == DiagnosticStatus.ERROR]
    assert refusals == []
