"""A replanning storm: new paths at 100 Hz while a client keeps calling ``~/replan``.

One planner process (config/planner.yaml), warmed up on the paper path. Path ``i`` is the
paper line ending at ``x = -1.5 - 0.45 i / count`` (y = 2, z = 2): every one is plannable,
and its end point identifies it in a published plan (the plan's last pose, by forward
kinematics, is the path's last waypoint to 1e-12 m). A second probe calls ``~/replan`` every
0.2 s during the storm and times each answer in the test process. The client stops, then
the last path is published. Checks:

- every ``~/replan`` call is answered (latency figures p50/p99/max are recorded, not
  asserted: the machine is shared);
- latest wins: the plans published, in the order of their stamps, are for strictly newer
  paths, the last published plan is for the last path, and no plan arrives after it;
- the node is alive, its callback guard caught nothing, and its resident memory after the
  storm is within ``RSS_BOUND_MB`` of the memory before it.
"""

from __future__ import annotations

import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.robot import ARM_JOINT_NAMES, RobotParams
from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol import names as sn
from support.hardening import short_and_full
from support.probe import LATCHED_IN

NODE = sn.PLANNER_NODE
PATH_RATE_HZ = 100.0
REPLAN_PERIOD_S = 0.2
ANSWER_TIMEOUT_S = 5.0  # a call unanswered this long counts as not answered
RSS_BOUND_MB = 30.0
DEEP = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
GUARD_LINE = r"failed: \w+\(|internal error|Traceback"


def storm_path(i: int, count: int) -> np.ndarray:
    return np.array([[2.0, 0.0, 1.0], [-1.5 - 0.45 * i / count, 2.0, 2.0]])


def path_index(end_point: np.ndarray, count: int) -> int:
    """The storm path whose last waypoint is ``end_point`` (within 1e-6 m)."""
    i = int(round((-1.5 - end_point[0]) * count / 0.45))
    assert np.allclose(end_point, storm_path(i, count)[-1], atol=1e-6), end_point
    return i


class ReplanClient:
    """Calls ``~/replan`` every REPLAN_PERIOD_S in a thread; ``latencies_s`` per answer."""

    def __init__(self, probe) -> None:
        self.client = probe.node.create_client(Trigger, f"/{NODE}/replan")
        assert self.client.wait_for_service(timeout_sec=10.0), "~/replan not found"
        self.latencies_s: list[float] = []
        self.unanswered = 0
        self.messages: list[str] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def call(self) -> None:
        done = threading.Event()
        started = time.perf_counter()
        future = self.client.call_async(Trigger.Request())
        future.add_done_callback(lambda _f: done.set())
        if done.wait(ANSWER_TIMEOUT_S):
            self.latencies_s.append(time.perf_counter() - started)
            self.messages.append(future.result().message)
        else:
            self.unanswered += 1

    def _run(self) -> None:
        next_at = time.monotonic()
        while not self._stop.is_set():
            self.call()
            next_at += REPLAN_PERIOD_S
            self._stop.wait(max(0.0, next_at - time.monotonic()))

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(ANSWER_TIMEOUT_S + 1.0)


def published_plans(probe) -> list[tuple[int, np.ndarray]]:
    """(stamp ns, q (S, 6)) of every complete plan received (arm + base), by stamp."""
    arms = {cv.time_ns(m.header.stamp): m for m in probe.messages("arm_trajectory")}
    bases = {cv.time_ns(m.header.stamp): m for m in probe.messages("base_trajectory")}
    out = []
    for stamp in sorted(set(arms) & set(bases)):
        arm = cv.joint_trajectory_arrays(arms[stamp], ARM_JOINT_NAMES)
        q, _, _ = cv.whole_body_motion(cv.base_trajectory_arrays(bases[stamp]), arm)
        out.append((stamp, q))
    return out


def run_storm(seconds, start_node, probe_for, figures, config_dir, name) -> None:
    figure = figures(name)
    planner = start_node(
        "mobman_ros.nodes.planner_node", ["--params-file", str(config_dir / "planner.yaml")]
    )
    probe = probe_for(planner)
    probe.subscribe("/diagnostics", DiagnosticArray)
    probe.subscribe("arm_trajectory", JointTrajectory, LATCHED_IN)
    probe.subscribe("base_trajectory", MultiDOFJointTrajectory, LATCHED_IN)
    paths = probe.publisher("ee_path", PathMsg, DEEP)
    client = ReplanClient(probe_for(planner))  # its own executor: answers are not delayed
    robot = RobotParams()  # by this probe's traffic
    count = int(seconds * PATH_RATE_HZ)

    # warm-up: one plan (compiled kernels loaded), wait until it has "executed", then
    # measure; the storm's paths then plan from the start parameters
    paths.publish(cv.path_msg(np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]]), "map"))
    warm = probe.wait_for(lambda: published_plans(probe), 60.0)
    assert warm, "the warm-up plan was not published"
    stamp, q = warm[-1]
    time.sleep(max(0.0, (stamp - time.time_ns()) / 1e9 + 5.5))
    client.call()  # the service is matched and warm
    client.latencies_s.clear()
    client.messages.clear()
    rss_before = planner.rss_mb()
    before = len(published_plans(probe))

    client.start()
    started = time.monotonic()
    late = 0.0  # the most this process fell behind its schedule (s)
    for i in range(count):
        due = started + i / PATH_RATE_HZ
        time.sleep(max(0.0, due - time.monotonic()))
        late = max(late, time.monotonic() - due)
        paths.publish(cv.path_msg(storm_path(i, count), "map"))
    storm_s = time.monotonic() - started
    client.stop()
    paths.publish(cv.path_msg(storm_path(count, count), "map"))  # the last path

    def last_plan_is_for_the_last_path():
        plans = published_plans(probe)[before:]
        if plans:
            end = forward_kinematics(robot, plans[-1][1][-1])
            return np.allclose(end, storm_path(count, count)[-1], atol=1e-6)
        return False

    done = probe.wait_for(last_plan_is_for_the_last_path, 60.0)
    time.sleep(1.5)  # a stale plan would arrive now
    rss_after = planner.rss_mb()
    plans = published_plans(probe)[before:]
    order = [path_index(forward_kinematics(robot, q[-1]), count) for _, q in plans]
    latencies = np.array(client.latencies_s) * 1e3
    guard_errors = [line for line in planner.output().splitlines() if "Traceback" in line]
    figure.update(
        storm_s=storm_s,
        paths_sent=count + 1,
        path_rate_hz=count / storm_s,
        publisher_max_late_ms=late * 1e3,
        replan_calls=len(latencies) + client.unanswered,
        replan_unanswered=client.unanswered,
        replan_p50_ms=float(np.percentile(latencies, 50)) if latencies.size else None,
        replan_p99_ms=float(np.percentile(latencies, 99)) if latencies.size else None,
        replan_max_ms=float(latencies.max()) if latencies.size else None,
        replan_over_100ms=int(np.sum(latencies > 100.0)),
        plans_published=len(plans),
        published_path_indices=order,
        last_path_index=count,
        crashes=0 if planner.alive() else 1,
        guard_errors=planner.count(GUARD_LINE),
        rss_before_mb=rss_before,
        rss_after_mb=rss_after,
        rss_growth_mb=rss_after - rss_before,
        rss_bound_mb=RSS_BOUND_MB,
    )

    assert planner.alive() and not guard_errors, planner.output()[-3000:]
    assert planner.count(GUARD_LINE) == 0
    assert client.unanswered == 0 and len(latencies) >= 2  # answered; how fast: the figures
    assert all(m.startswith("request ") for m in client.messages), client.messages[:3]
    assert done, f"no plan for the last path; plans for paths {order}"
    assert order == sorted(set(order)), f"an older path was published after a newer: {order}"
    assert order[-1] == count
    assert rss_after - rss_before < RSS_BOUND_MB


@short_and_full(
    ("seconds", "name"), (2.0, "replan_storm_fast"), (10.0, "replan_storm"), ("2s", "10s")
)
def test_a_storm_keeps_the_node_answering_and_publishes_only_the_latest(
    seconds, name, start_node, probe_for, figures, config_dir
):
    run_storm(seconds, start_node, probe_for, figures, config_dir, name)
