"""Fuzz the running planner node with malformed and hostile messages on all of its inputs.

One planner process (config/planner.yaml, the paper's configuration). After a warm-up plan
of the paper path, the test process publishes a seeded random mix of messages on ee_path,
obstacles, odom and joint_states at a bounded rate, then plans the paper path again.

What each message must do (msg_docs/planner_node.md):

- **refused** (malformed): an ee_path with no poses, a NaN or infinite position, or a frame
  other than ``map``; an obstacle (any id, huge ones included) in another frame, with a
  non-finite vertex, degenerate (collinear, repeated vertex, zero area) or self-intersecting.
  Each gives exactly one ERROR diagnostic on ``mobman_planner: inputs`` and one ERROR log
  line, and never becomes a request.
- **request** (well-formed, unplannable): an ee_path with huge coordinates (> 1e6 m, up to
  1e300), unreachable from the start, of 10,000 poses (stress version only), or with
  non-monotonic stamps (which are legal: the ``duration`` parameter times them) on an
  unreachable line. Each becomes exactly one request, and each request ends exactly once:
  ERROR ``failed`` (the refusal), or WARN ``superseded``/``stopped`` when a newer message
  replaced it first. None may be published.
- **state** (malformed robot state): joint_states with wrong joint names, NaN positions,
  position arrays shorter than the names, nothing; odom with a NaN or infinite pose, a NaN
  quaternion or another frame. Stored as they arrive (sensor streams are not refused one
  by one), never used: a plan from such a state starts from the start parameters.
- **no-op**: an obstacle of fewer than 3 points for an id that is not stored (a removal of
  nothing) and far-away valid obstacles with huge ids, each removed again.

Afterwards the node must still run (no crash, no exception caught by its callback guard),
plan the paper path from the start parameters exactly as the core does (the received
trajectories equal ``plan_scenario`` and pass ``plan_violations`` when rebuilt from the
messages), and its resident memory must have grown by less than ``RSS_BOUND_MB``.
"""

from __future__ import annotations

import math
import random
import re
import time
from collections import Counter

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PolygonInstanceStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from mobman_ros.core.geometry import ObstacleSet
from mobman_ros.core.invariants import plan_violations
from mobman_ros.core.plan import Plan
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES
from mobman_ros.core.scenario import load_scenario
from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol import names as sn
from support.probe import LATCHED_IN

NODE = sn.PLANNER_NODE
PAPER_LINE = np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]])
RATE_HZ = 150.0  # messages per second from the test process, at most
# Counted messages (refused or request) sent but not yet in the node's log, at most. The
# node's ee_path and obstacles subscriptions keep 10 messages (RELIABLE, KEEP_LAST): a burst
# beyond that, as a 10k-pose path holding up its topic for a moment makes, is dropped by DDS
# before the node sees it (by the QoS, not a fault), so the test never runs further ahead.
WINDOW = 10
# A 10k-pose path (~720 KB) is larger than Fast DDS's shared-memory segment (512 KB) and goes
# over UDP; during the fuzz one took 17-36 s to arrive (alone: 0.3 s), holding up the messages
# after it on its writer (so those paths have a writer of their own). The test waits rather
# than run ahead and overflow the node's queue.
WINDOW_TIMEOUT_S = 60.0
RSS_BOUND_MB = 50.0
SETTLE_S = 120.0  # the longest wait for the node to work through its queue
DEEP = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
PLAN_TOPICS = {
    "arm_trajectory": JointTrajectory,
    "wheel_trajectory": JointTrajectory,
    "base_trajectory": MultiDOFJointTrajectory,
    "planned_path": PathMsg,
}
# log lines (the loss-free record) of each outcome
REFUSED_LINE = r"\]: (ee_path refused|obstacle refused \(not stored\)): "
QUEUED_LINE = r"request (\d+) \((\w+)\) queued"
ENDED_LINES = (
    r"request (\d+) failed: ",
    r"request (\d+) superseded by request",
    r"request (\d+) (?:cancelled|stopped)",
    r"request (\d+): plan \S+ published",
)
GUARD_LINE = r"failed: \w+\(|internal error|Traceback"


# -- the messages --------------------------------------------------------------------------


def _path(points, frame="map", times=None) -> PathMsg:
    return cv.path_msg(np.asarray(points, float).reshape(-1, 3), frame, 0, times)


def _polygon(points, obstacle_id, frame="map", serial=0) -> PolygonInstanceStamped:
    """A polygon message; ``serial`` as its stamp makes every message distinct (the node
    reports a refused message heard twice, once per subscription, only once)."""
    return cv.polygon_msg(np.asarray(points, float), obstacle_id, frame, stamp_ns=serial)


TEN_THOUSAND = cv.path_msg(np.linspace(PAPER_LINE[0], PAPER_LINE[1], 10_000), "map")


def _ids(rng: random.Random) -> int:
    return rng.choice([2**63 - 1, -(2**63), rng.getrandbits(63), rng.randint(-5, 50)])


SPECIAL = (math.nan, math.inf, -math.inf)
HUGE = (1e7, -1e9, 1e15, 1e100, -1e300, 1e300)
SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def refused_message(rng: random.Random, serial: int):
    """(topic, message, what) that the node must refuse at the door."""
    kind = rng.choice(
        ["empty", "nonfinite", "frame", "ob_frame", "ob_nonfinite", "collinear", "repeated",
         "bowtie", "zero_area"]
    )  # fmt: skip
    line = PAPER_LINE + rng.uniform(-0.2, 0.2)
    if kind == "empty":
        return "ee_path", _path([]), kind
    if kind == "nonfinite":
        points = np.repeat(line, rng.randint(1, 3), axis=0)
        points[rng.randrange(len(points)), rng.randrange(3)] = rng.choice(SPECIAL)
        return "ee_path", _path(points), kind
    if kind == "frame":
        return "ee_path", _path(line, rng.choice(["odom", "", "base_link", "MAP", "map "])), kind
    at = np.array([rng.uniform(-20, 20), rng.uniform(-20, 20)])
    if kind == "ob_frame":
        return "obstacles", _polygon(at + SQUARE, _ids(rng), "odom", serial), kind
    if kind == "ob_nonfinite":
        points = at + SQUARE
        points[rng.randrange(4), rng.randrange(2)] = rng.choice(SPECIAL)
        return "obstacles", _polygon(points, _ids(rng), serial=serial), kind
    if kind == "collinear":
        # exactly collinear in float32 too (quarter-metre grid): Point32 rounds to float32,
        # which turns points that are collinear only in float64 into a valid sliver
        t = 0.5 * np.array(sorted(rng.sample(range(12), rng.randint(3, 6))))
        direction = rng.choice([(1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -2.0), (2.0, 1.0)])
        points = np.round(at * 4) / 4 + np.outer(t, direction)
        return "obstacles", _polygon(points, _ids(rng), serial=serial), kind
    if kind == "repeated":
        points = np.insert(at + SQUARE, 2, (at + SQUARE)[1], axis=0)
        return "obstacles", _polygon(points, _ids(rng), serial=serial), kind
    if kind == "bowtie":
        points = at + SQUARE[[0, 2, 1, 3]]
        return "obstacles", _polygon(points, _ids(rng), serial=serial), kind
    points = at + SQUARE * 1e-12  # zero area: its float32 vertices coincide
    return "obstacles", _polygon(points, _ids(rng), serial=serial), kind


def request_message(rng: random.Random, serial: int):
    """(topic, message, what): well-formed paths the node must queue and fail (or drop)."""
    kind = rng.choice(["huge", "unreachable", "nonmonotonic"])
    if kind == "huge":
        points = PAPER_LINE.copy()
        points[rng.randrange(2), rng.randrange(3)] = rng.choice(HUGE)
        return "ee_path", _path(points), kind
    far = np.array([rng.uniform(10, 1e5), rng.uniform(-1e5, 1e5), rng.uniform(-10, 10)])
    if kind == "unreachable":
        return "ee_path", _path(far + np.array([[0, 0, 0], [1.0, 1.0, 0.5]])), kind
    if kind == "nonmonotonic":
        corner = far + np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0]])
    return "ee_path", _path(corner, "map", times=[3.0, 1.0, 2.0]), kind


def state_message(rng: random.Random, serial: int):
    """(topic, message, what): a robot state the planner must never plan from."""
    kind = rng.choice(
        ["names", "nan_joints", "short", "empty", "odom_nan", "odom_quaternion", "odom_frame"]
    )
    names = list(ARM_JOINT_NAMES + WHEEL_JOINT_NAMES)
    if kind == "names":
        bad = rng.choice([["shoulder", "elbow", "wrist"], names[:2], ["theta4", "theta4", "x"]])
        return "joint_states", cv.joint_state_msg(serial, bad, [0.1] * len(bad), [], []), kind
    if kind == "nan_joints":
        positions = [0.0, 0.5, -1.0, 0.0, 0.0]
        positions[rng.randrange(3)] = rng.choice(SPECIAL)
        return "joint_states", cv.joint_state_msg(serial, names, positions, [], []), kind
    if kind == "short":
        msg = cv.joint_state_msg(serial, names, [0.0, 0.5], [0.0] * 7, [0.0])
        return "joint_states", msg, kind
    if kind == "empty":
        return "joint_states", JointState(), kind
    pose = [3.163, -0.581, 2.6779]
    msg = cv.odometry_msg(serial, "map", "base_link", pose, [0.0, 0.0])
    if kind == "odom_nan":
        setattr(msg.pose.pose.position, rng.choice("xy"), rng.choice(SPECIAL))
    elif kind == "odom_quaternion":
        msg.pose.pose.orientation.w = math.nan
    else:
        msg.header.frame_id = "odom"
    return "odom", msg, kind


def fuzz_plan(count: int, seed: int, big_paths: int = 0) -> list[tuple[str, str, object, str]]:
    """``count`` messages ``(class, topic, message, what)`` in a seeded random order (the
    first a request, so no obstacle change replans the warm-up path), ending with the
    removal of every valid obstacle it set, with ``big_paths`` 10k-pose paths spread over it
    (on their own publisher, topic key ``ee_path_big``)."""
    rng = random.Random(seed)
    out = []
    placed: list[int] = []
    for serial in range(1, count + 1):
        group = rng.choices(["refused", "request", "state", "noop"], [60, 15, 20, 5])[0]
        if serial == 1:  # first replace the warm-up path as the one obstacle changes replan
            group = "request"
        if group == "refused":
            out.append(("refused", *refused_message(rng, serial)))
        elif group == "request":
            out.append(("request", *request_message(rng, serial)))
        elif group == "state":
            out.append(("state", *state_message(rng, serial)))
        elif rng.random() < 0.5 or not placed:
            obstacle_id = _ids(rng)
            placed.append(obstacle_id)
            far = np.array([rng.uniform(100, 1000), rng.uniform(100, 1000)]) + SQUARE
            out.append(("noop", "obstacles", _polygon(far, obstacle_id, serial=serial), "set"))
        else:
            msg = _polygon([], rng.getrandbits(62) + 10**15, serial=serial)
            out.append(("noop", "obstacles", msg, "remove_unknown"))
    for k in range(big_paths):  # evenly spread, never first
        out.insert(
            (k + 1) * len(out) // (big_paths + 1),
            ("request", "ee_path_big", TEN_THOUSAND, "ten_thousand"),
        )
    for serial, obstacle_id in enumerate(placed, start=count + 1):
        out.append(("noop", "obstacles", _polygon([], obstacle_id, serial=serial), "remove"))
    return out


# -- the test --------------------------------------------------------------------------------


def statuses(probe) -> list[DiagnosticStatus]:
    return [s for d in probe.messages("/diagnostics") for s in d.status]


def wait_published(probe, since: int, timeout: float = 30.0) -> DiagnosticStatus:
    """The first 'plan ... published' status from index ``since`` on."""

    def done():
        return next(
            (
                s for s in statuses(probe)[since:]
                if sn.PLANNER_PLANNING.matches(s.name) and "published" in s.message
            ),
            None,
        )  # fmt: skip

    status = probe.wait_for(done, timeout)
    recent = [f"{s.level!r} {s.message}" for s in statuses(probe)[-10:]]
    assert status is not None, "no plan published for the paper path; last:\n" + "\n".join(recent)
    return status


def plan_parts(probe, plan_name: str, timeout: float = 10.0) -> dict[str, object]:
    def complete():
        parts = {
            t: m for t in PLAN_TOPICS for m in probe.messages(t)
            if cv.stamp_text(cv.time_ns(m.header.stamp)) == plan_name
        }  # fmt: skip
        return parts if len(parts) == len(PLAN_TOPICS) else None

    parts = probe.wait_for(complete, timeout)
    assert parts is not None, f"plan {plan_name} did not arrive complete"
    return parts


def check_paper_plan(parts, expected: Plan, scenario) -> None:
    """The received plan equals the core's and passes plan_violations rebuilt from it."""
    arm = cv.joint_trajectory_arrays(parts["arm_trajectory"], ARM_JOINT_NAMES)
    wheels = cv.joint_trajectory_arrays(parts["wheel_trajectory"], WHEEL_JOINT_NAMES)
    q, qd, qdd = cv.whole_body_motion(cv.base_trajectory_arrays(parts["base_trajectory"]), arm)
    np.testing.assert_allclose(arm.t, expected.t, atol=1e-9)
    np.testing.assert_allclose(q, expected.q, atol=1e-9)
    np.testing.assert_allclose(qd, expected.qd, atol=1e-9)
    np.testing.assert_allclose(arm.effort, expected.tau[:, 2:], atol=1e-9)
    np.testing.assert_allclose(wheels.effort, expected.tau[:, :2], atol=1e-9)
    rebuilt = Plan(
        t=arm.t, q=q, qd=qd, qdd=qdd, tau=np.hstack((wheels.effort, arm.effort)),
        ee_ref=scenario.path.sample(arm.t)[0], manipulability=np.zeros(arm.t.size), metrics={},
    )  # fmt: skip
    problem = PlanningProblem(scenario)
    assert plan_violations(rebuilt, scenario.robot, problem.q0, ObstacleSet([])) == []


def run_fuzz(count, seed, start_node, probe_for, figures, config_dir, name, big_paths) -> None:
    figure = figures(name)
    planner = start_node(
        "mobman_ros.nodes.planner_node", ["--params-file", str(config_dir / "planner.yaml")]
    )
    probe = probe_for(planner)
    probe.subscribe("/diagnostics", DiagnosticArray)
    for topic, msg_type in PLAN_TOPICS.items():
        probe.subscribe(topic, msg_type, LATCHED_IN)
    publishers = {
        "ee_path": probe.publisher("ee_path", PathMsg, DEEP),
        # a writer of its own: a 10k-pose path stuck in UDP repair holds up only itself
        "ee_path_big": probe.publisher("ee_path", PathMsg, DEEP),
        "obstacles": probe.publisher("obstacles", PolygonInstanceStamped, DEEP),
        "odom": probe.publisher("odom", Odometry, DEEP),
        "joint_states": probe.publisher("joint_states", JointState, DEEP),
    }
    # config/planner.yaml is the paper's mixed scenario planned by the general method with
    # automatic goals (README, "Model decisions")
    scenario = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml").with_changes(
        method="general", goal_heading=None, goal_shoulder=None
    )
    expected = plan_scenario(scenario).plan

    # warm-up: the paper path (loads the compiled kernels), then the baseline memory
    mark = len(statuses(probe))
    publishers["ee_path"].publish(cv.path_msg(PAPER_LINE, "map"))
    first = wait_published(probe, mark, timeout=60.0)
    parts = plan_parts(probe, cv.status_values(first)["plan"])
    check_paper_plan(parts, expected, scenario)
    # the warm-up plan "executes" until then; a path before that end is a handover from it
    warm_up_end_ns = cv.time_ns(parts["arm_trajectory"].header.stamp) + int(expected.t[-1] * 1e9)
    time.sleep(1.0)
    rss_before = planner.rss_mb()
    figure.update(rss_before_mb=rss_before)

    messages = fuzz_plan(count, seed, big_paths)
    sent = Counter(c for c, *_ in messages)
    kinds = Counter(f"{c}:{w}" for c, _, _, w in messages)
    queued_before = planner.count(QUEUED_LINE)
    mark = len(statuses(probe))
    handled = planner.counter(
        {"refused": REFUSED_LINE, "queued": r"request \d+ \(ee_path\) queued"}
    )
    outstanding = Counter()
    stalls = window_timeouts = 0
    started = time.monotonic()
    next_at = started
    for group, topic, msg, _ in messages:
        # at most RATE_HZ, and at most WINDOW counted messages the node has not handled yet
        next_at = max(next_at + 1.0 / RATE_HZ, time.monotonic())
        time.sleep(max(0.0, next_at - time.monotonic()))
        deadline = time.monotonic() + WINDOW_TIMEOUT_S
        while True:
            counts = handled.update()
            behind = (outstanding["refused"] - counts["refused"]) + (
                outstanding["request"] - counts["queued"]
            )
            if behind < WINDOW:
                break
            if time.monotonic() > deadline:  # a message lost or not handled as it should
                window_timeouts += 1
                break
            stalls += 1
            time.sleep(0.005)
        publishers[topic].publish(msg)
        outstanding[group] += 1
    publish_s = time.monotonic() - started

    # wait until every refusal is logged and every request has ended
    def settled():
        ended = sum(planner.count(p) for p in ENDED_LINES)
        return (
            planner.count(REFUSED_LINE) >= sent["refused"]
            and handled.update()["queued"] >= sent["request"]  # every path arrived
            and ended >= planner.count(QUEUED_LINE)
        )

    probe.wait_for(settled, SETTLE_S, period=0.2)
    time.sleep(1.0)  # late diagnostics
    fuzz_statuses = statuses(probe)[mark:]
    refused_diagnostics = [
        s for s in fuzz_statuses
        if sn.PLANNER_INPUTS.matches(s.name) and s.level == DiagnosticStatus.ERROR
    ]  # fmt: skip
    log = planner.output()
    queued = [int(m.group(1)) for m in re.finditer(QUEUED_LINE, log)]
    endings = Counter(int(m.group(1)) for p in ENDED_LINES for m in re.finditer(p, log))
    failed = len(re.findall(ENDED_LINES[0], log))
    published_during = [
        s for s in fuzz_statuses if sn.PLANNER_PLANNING.matches(s.name) and "published" in s.message
    ]
    guard_errors = re.findall(GUARD_LINE, log)

    # after: the paper path, from the start parameters although the last state is malformed
    publishers["odom"].publish(
        cv.odometry_msg(0, "map", "base_link", [math.nan, 0.0, 0.0], [0.0, 0.0])
    )
    publishers["joint_states"].publish(
        cv.joint_state_msg(0, ARM_JOINT_NAMES, [0.0, 0.5, -1.0], [], [])
    )
    time.sleep(max(0.2, (warm_up_end_ns - time.time_ns()) / 1e9 + 0.2))
    mark = len(statuses(probe))
    publishers["ee_path"].publish(cv.path_msg(PAPER_LINE, "map"))
    figure["planner_log"] = str(planner.log_path)
    final = wait_published(probe, mark, timeout=60.0)
    time.sleep(1.0)
    rss_after = planner.rss_mb()
    figure.update(
        messages_tried=len(messages),
        by_class=dict(sent),
        by_kind=dict(sorted(kinds.items())),
        publish_rate_hz=len(messages) / publish_s,
        publish_s=publish_s,
        backpressure_polls=stalls,
        window_timeouts=window_timeouts,
        must_refuse=sent["refused"],
        refused_error_diagnostics=len(refused_diagnostics),
        refused_log_lines=planner.count(REFUSED_LINE),
        requests_queued=len(queued) - queued_before,
        requests_failed_error=failed,
        requests_without_one_ending=sum(1 for r in queued if endings[r] != 1),
        plans_published_during_fuzz=len(published_during),
        crashes=0 if planner.alive() else 1,
        guard_errors=len(guard_errors),
        rss_after_mb=rss_after,
        rss_growth_mb=rss_after - rss_before,
        rss_bound_mb=RSS_BOUND_MB,
        final_plan_start=cv.status_values(final)["start"],
    )

    assert planner.alive(), planner.output()[-3000:]
    assert not guard_errors, guard_errors[:5]
    assert window_timeouts == 0, "the node did not handle a message within WINDOW_TIMEOUT_S"
    assert planner.count(REFUSED_LINE) == sent["refused"]
    assert len(refused_diagnostics) == sent["refused"]
    assert all(endings[r] == 1 for r in queued), "a request did not end exactly once"
    assert len(queued) - queued_before >= sent["request"] // 2  # they were not refused early
    assert not published_during  # nothing the fuzz sent is plannable
    assert cv.status_values(final)["start"] == "start parameters"
    check_paper_plan(plan_parts(probe, cv.status_values(final)["plan"]), expected, scenario)
    assert rss_after - rss_before < RSS_BOUND_MB


@pytest.mark.integration
@pytest.mark.timeout(900)  # its waits are on conditions; pytest-timeout is the hang guard only
def test_a_hundred_hostile_messages_are_refused_and_the_node_still_plans(
    start_node, probe_for, figures, config_dir
):
    # no 10k-pose path: over UDP one can take tens of seconds to arrive (see WINDOW_TIMEOUT_S).
    # Under a CPU hog with the machine at load 8.7 on 2 cores it ran past the default 300 s
    # (make test-repeat, 2026-12-15): the node handles the fuzz slower, never wrongly.
    run_fuzz(120, 7, start_node, probe_for, figures, config_dir, "planner_fuzz_fast", 0)


@pytest.mark.stress
def test_a_thousand_hostile_messages_are_refused_and_the_node_still_plans(
    start_node, probe_for, figures, config_dir
):
    run_fuzz(1200, 11, start_node, probe_for, figures, config_dir, "planner_fuzz", 4)
