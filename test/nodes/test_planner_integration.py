"""planner_node as its own process: parameters, bad inputs, obstacles, latest wins, cancel.

One planner process (config/planner.yaml, no robot: plans start from the start.*
parameters) serves the tests of this module. No test depends on another or on their order:
before each one, ``fresh_planner`` brings the node back to the same state (the file's
parameters, no obstacles, no request planning, no plan executing), waiting on the node's
own heartbeat, and the tests read request numbers from what the node says, never count them.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PolygonInstanceStamped
from nav_msgs.msg import Path as PathMsg
from visualization_msgs.msg import MarkerArray

from mobman_ros.core.geometry import ObstacleSet
from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES, RobotParams
from mobman_ros.core.scenario import load_scenario
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.qos import LATCHED
from mobman_ros.protocol import names as sn
from mobman_ros.protocol.records import Outcome
from support.probe import LATCHED_IN
from support.scenes import box_on_the_neutral_path

pytestmark = pytest.mark.integration

NODE = sn.PLANNER_NODE
PAPER_LINE = np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]])
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
OBSTACLE_IDS = (3, 7, 8)  # every obstacle id the tests set
SETTLE_S = 60.0  # generous: a plan from rest lasts 5 s, and the heartbeat is 1 Hz


@pytest.fixture(scope="module")
def planner(launch, config_dir):
    graph = launch(
        [("mobman_ros.nodes.planner_node", ["--params-file", str(config_dir / "planner.yaml")])]
    )
    graph.path_pub = graph.probe.publisher("ee_path", PathMsg)
    graph.obstacle_pub = graph.probe.publisher("obstacles", PolygonInstanceStamped, LATCHED)
    # removals on a volatile, deep queue: several in a row must all arrive (latched is depth 1)
    graph.removal_pub = graph.probe.publisher("obstacles", PolygonInstanceStamped)
    graph.probe.subscribe("markers", MarkerArray, LATCHED_IN)
    yield graph
    graph.close()


def publish_path(graph, points, frame="map") -> int:
    mark = graph.mark()
    graph.path_pub.publish(cv.path_msg(np.asarray(points, float), frame))
    return mark


def publish_obstacle(graph, points, obstacle_id) -> int:
    mark = graph.mark()
    graph.obstacle_pub.publish(cv.polygon_msg(np.asarray(points, float), obstacle_id, "map"))
    return mark


def outcome(graph, since, level=OK, text="published", timeout=20.0):
    return graph.wait_status(
        lambda s: sn.is_planner(s.name) and s.level == level and text in s.message,
        since,
        timeout,
    )


def heartbeat(graph, predicate, since: int | None = None, timeout: float = SETTLE_S):
    """The first planner heartbeat (``mobman_planner: state``, 1 Hz) from ``since`` (default:
    now) whose ``(message, values)`` satisfy ``predicate``."""
    since = graph.mark() if since is None else since
    return graph.wait_status(
        lambda s: sn.PLANNER_STATE.matches(s.name) and predicate(s.message, cv.status_values(s)),
        since,
        timeout,
    )


def wait_until_idle(graph, executing: bool | None = False) -> None:
    """Until a heartbeat sent after this call says no request is planning (and, unless
    ``executing`` is None, that a plan is or is not executing)."""
    heartbeat(
        graph,
        lambda m, v: m == "idle" and (executing is None or v["plan_executing"] == str(executing)),
    )


@pytest.fixture(autouse=True)
def fresh_planner(planner, config_dir, params_from_file):
    """The same node state before every test, whatever ran before: no obstacles, no request
    planning, no plan executing, the file's parameters."""
    set_ok(planner, {"replan_on_obstacles": False, "static_obstacles": ""})
    for obstacle_id in OBSTACLE_IDS:  # fewer than 3 points: removes the id (if set)
        planner.removal_pub.publish(cv.polygon_msg(np.zeros((0, 2)), obstacle_id, "map"))
    planner.trigger(f"/{NODE}/cancel")
    heartbeat(
        planner,
        lambda m, v: m == "idle" and v["plan_executing"] == "False" and v["obstacles"] == "0",
    )
    values = params_from_file(config_dir / "planner.yaml")
    current = planner.get_parameters(NODE, list(values))
    changed = {
        k: v
        for k, v in values.items()
        if (list(current[k]) if isinstance(v, list) else current[k]) != v
    }
    if changed:
        set_ok(planner, changed)
    yield


def start_in_collision(graph, polygon) -> int:
    mark = publish_obstacle(graph, polygon, 7)
    graph.wait_status(lambda s: "obstacle id 7 set" in s.message, mark)
    return publish_path(graph, PAPER_LINE)


def first_progress(graph, since):
    return graph.wait_status(lambda s: cv.status_outcome(s) == Outcome.PROGRESS, since)


def request_of(status) -> int:
    return int(cv.status_values(status)["request"])


def set_ok(graph, values) -> None:
    results = graph.set_parameters(NODE, values)
    assert all(r.successful for r in results), [r.reason for r in results]


def test_parameters_from_the_file_are_in_effect(planner, config_dir, params_from_file):
    values = params_from_file(config_dir / "planner.yaml")
    got = planner.get_parameters(NODE, list(values))
    for name, value in values.items():
        if isinstance(value, float) and math.isnan(value):  # .nan: automatic
            assert math.isnan(got[name]), name
            continue
        assert (list(got[name]) if isinstance(value, list) else got[name]) == value, name
    # (~/replan before any path: test/nodes/test_several_robots.py, on a fresh node)


def test_invalid_parameter_sets_are_refused_with_a_reason(planner):
    (result,) = planner.set_parameters(NODE, {"robot.wheel_radius": -0.05})
    assert not result.successful
    assert "robot.wheel_radius must be a finite number > 0" in result.reason
    (result,) = planner.set_parameters(NODE, {"ga.crossover_probability": 1.5})
    assert not result.successful and result.reason  # outside the declared range [0, 1]
    eps, lam = planner.set_parameters(NODE, {"weights.eps": 0.0, "weights.lam": 0.0})
    assert eps.successful and not lam.successful and "both 0" in lam.reason
    (result,) = planner.set_parameters(NODE, {"handover_delay": 0.1})
    assert not result.successful and "must exceed start_lead" in result.reason
    (result,) = planner.set_parameters(NODE, {"static_obstacles": "[[[0, 0], [1, 1], [2, 2]]]"})
    assert not result.successful and "static_obstacles[0]" in result.reason
    set_ok(planner, {"weights.eps": 1.0})
    got = planner.get_parameters(
        NODE, ["robot.wheel_radius", "ga.crossover_probability", "weights.lam", "handover_delay"]
    )
    assert got == {
        "robot.wheel_radius": 0.05,
        "ga.crossover_probability": 0.8,
        "weights.lam": 1.0,
        "handover_delay": 1.0,
    }


def test_each_bad_input_is_an_error_diagnostic_and_replan_still_answers(planner):
    bow_tie = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]
    around_start = [[2.8, -0.9], [3.5, -0.9], [3.5, -0.2], [2.8, -0.2]]
    nan_line = PAPER_LINE.copy()
    nan_line[1, 2] = math.nan
    cases = [
        (lambda: publish_path(planner, np.zeros((0, 3))), "ee_path has no poses"),
        (lambda: publish_path(planner, nan_line), "pose 1 has a non-finite position"),
        (lambda: publish_path(planner, PAPER_LINE, frame="odom"), "in frame 'odom'"),
        (lambda: publish_obstacle(planner, bow_tie, 3), "obstacle polygon id 3"),
        (lambda: publish_path(planner, [[10.0, 10.0, 1.0], [11.0, 10.0, 1.0]]), "out of the arm"),
        # an obstacle on the start pose, then the paper path: it starts in collision
        (lambda: start_in_collision(planner, around_start), "puts the platform footprint on"),
    ]
    before = set(planner.plans())
    for publish, expected in cases:
        mark = publish()
        status = planner.wait_status(
            lambda s, e=expected: s.level == ERROR and e in s.message, mark
        )
        assert sn.is_planner(status.name)
        response = planner.trigger(f"/{NODE}/replan")
        assert response.message.startswith("request ") or "no valid path" in response.message
    assert set(planner.plans()) == before  # nothing was published
    assert planner.processes[0].process.poll() is None
    set_ok(planner, {"replan_on_obstacles": False})  # remove obstacle 7 without a replan
    mark = publish_obstacle(planner, [], 7)  # fewer than 3 points: removes id 7
    planner.wait_status(lambda s: "obstacle id 7 removed; 0 obstacle(s)" in s.message, mark)
    set_ok(planner, {"replan_on_obstacles": True})


def test_robot_state_with_wrong_joint_names_is_an_error_diagnostic(planner):
    """odom + joint_states whose joints are not theta4..6: one ERROR on the robot-state status
    (and in the log), the state is not used, and the node still answers ~/replan."""
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState

    odom_pub = planner.probe.publisher("odom", Odometry)
    joints_pub = planner.probe.publisher("joint_states", JointState)
    mark = planner.mark()
    deadline = time.monotonic() + 10.0
    found = None
    while found is None and time.monotonic() < deadline:  # until both are discovered
        odom_pub.publish(cv.odometry_msg(0, "map", "base_link", [3.163, -0.581, 2.6779], [0, 0]))
        joints_pub.publish(cv.joint_state_msg(0, ["shoulder", "elbow"], [0.1, 0.2], [0, 0], [0, 0]))
        found = planner.probe.wait_for(
            lambda: next(
                (
                    s
                    for s in planner.statuses(mark)
                    if sn.PLANNER_ROBOT_STATE.matches(s.name) and s.level == ERROR
                ),
                None,
            ),
            0.5,
        )
    assert found is not None, "no robot-state ERROR"
    assert "robot state not used" in found.message and "theta4" in found.message
    response = planner.trigger(f"/{NODE}/replan")
    assert response.message.startswith("request ") or "no valid path" in response.message
    assert planner.processes[0].process.poll() is None


def test_cancel_stops_the_running_request(planner):
    set_ok(planner, {"ga.generations": 2000})
    before = set(planner.plans())
    mark = publish_path(planner, [[2.0, 0.0, 1.0], [-2.0, 2.2, 1.9]])
    running = request_of(first_progress(planner, mark))  # the only request (fresh_planner)
    response = planner.trigger(f"/{NODE}/cancel")
    assert response.success and response.message == f"cancelled request {running}"
    outcome(planner, mark, WARN, f"request {running} cancelled by ~/cancel")
    set_ok(planner, {"ga.generations": 40})
    wait_until_idle(planner)  # the worker is done: a plan of the request would be out by now
    assert set(planner.plans()) == before
    assert planner.trigger(f"/{NODE}/cancel").message == "nothing to cancel"


def test_only_the_latest_request_is_ever_published(planner):
    set_ok(planner, {"ga.generations": 2000})  # a slow plan
    before = set(planner.plans())
    mark = publish_path(planner, [[2.0, 0.0, 1.0], [-2.0, 2.2, 1.9]])
    first = request_of(first_progress(planner, mark))
    set_ok(planner, {"ga.generations": 40})  # applies to the next plan
    last_line = np.array([[2.0, 0.0, 1.0], [-1.5, 1.8, 1.8]])
    publish_path(planner, last_line)
    outcome(planner, mark, WARN, f"request {first} superseded by request {first + 1}")
    status = outcome(planner, mark)
    values = cv.status_values(status)
    assert request_of(status) == first + 1 and values["generations"] == "40"
    assert values["start"] == "start parameters"
    parts = planner.wait_plan(values["plan"])
    wait_until_idle(planner, executing=None)  # the worker is done: a stale plan would be out
    new = set(planner.plans()) - before
    assert [cv.stamp_text(s) for s in new] == [values["plan"]]
    arm = cv.joint_trajectory_arrays(parts["arm_trajectory"], ARM_JOINT_NAMES)
    q, _, _ = cv.whole_body_motion(cv.base_trajectory_arrays(parts["base_trajectory"]), arm)
    np.testing.assert_allclose(forward_kinematics(RobotParams(), q[-1]), last_line[-1], atol=1e-3)


def test_a_handover_plan_that_is_not_ready_in_time_is_not_published(planner):
    mark = publish_path(planner, [[2.0, 0.0, 1.0], [-1.5, 1.8, 1.8]])  # a plan, 5 s long
    planner.wait_plan(cv.status_values(outcome(planner, mark))["plan"])
    # while it executes, a slow plan is a handover 0.3 s ahead: it cannot be ready in time
    set_ok(planner, {"ga.generations": 2000, "handover_delay": 0.3, "handover_retries": 1})
    before = set(planner.plans())
    mark = publish_path(planner, [[2.0, 0.0, 1.0], [-2.0, 2.2, 1.9]])
    retry = outcome(planner, mark, WARN, "retrying with a later handover")
    outcome(planner, mark, WARN, "giving up")
    failed = outcome(planner, mark, ERROR, "no plan ready before the handover in 2 attempt(s)")
    assert request_of(failed) == request_of(retry)
    assert set(planner.plans()) == before


def test_planning_threads_say_how_many_threads_searched_and_change_no_plan(planner):
    line = [[2.0, 0.0, 1.0], [-1.5, 1.8, 1.8]]
    costs = {}
    try:
        for count in (1, 2):  # config/planner.yaml's 1, then two
            set_ok(planner, {"planning_threads": count})
            values = cv.status_values(outcome(planner, publish_path(planner, line)))
            assert values["threads"] == str(count)
            assert values["start"] == "start parameters"  # not a handover from the one before
            costs[count] = values["cost"]
            planner.wait_plan(values["plan"])
            wait_until_idle(planner)  # its plan is over: the next starts where this one did
    finally:
        set_ok(planner, {"planning_threads": 1})
    assert costs[2] == costs[1]  # the rows split over two threads: the same plan to the bit


def test_an_obstacle_makes_the_next_plan_avoid_it(planner, config_dir):
    set_ok(planner, {"replan_on_obstacles": False})
    scenario = load_scenario(config_dir / "scenarios" / "paper_obstacle.yaml")
    polygon = scenario.obstacles[0].astype(np.float32).astype(float)  # Point32 is float32
    mark = publish_obstacle(planner, polygon, 8)
    planner.wait_status(lambda s: "obstacle id 8 set; 1 obstacle(s)" in s.message, mark)
    set_ok(planner, {"replan_on_obstacles": True})

    mark = publish_path(planner, PAPER_LINE)
    status = outcome(planner, mark)
    values = cv.status_values(status)
    assert values["start"] == "start parameters" and values["obstacles"] == "1"
    parts = planner.wait_plan(values["plan"])
    stamps = {cv.time_ns(m.header.stamp) for m in parts.values()}
    assert len(stamps) == 1  # all four parts share the plan's stamp

    # the node's template: the general method with automatic goals (config/planner.yaml)
    node_template = scenario.with_changes(
        obstacles=(polygon,), method="general", goal_heading=None, goal_shoulder=None
    )
    expected = plan_scenario(node_template).plan
    arm = cv.joint_trajectory_arrays(parts["arm_trajectory"], ARM_JOINT_NAMES)
    wheels = cv.joint_trajectory_arrays(parts["wheel_trajectory"], WHEEL_JOINT_NAMES)
    base = cv.base_trajectory_arrays(parts["base_trajectory"])
    q, qd, _ = cv.whole_body_motion(base, arm)
    np.testing.assert_allclose(arm.t, expected.t, atol=1e-9)
    np.testing.assert_allclose(q, expected.q, atol=1e-9)
    np.testing.assert_allclose(qd, expected.qd, atol=1e-9)
    np.testing.assert_allclose(arm.effort, expected.tau[:, 2:], atol=1e-9)
    np.testing.assert_allclose(wheels.effort, expected.tau[:, :2], atol=1e-9)
    assert float(values["total_torque"]) == pytest.approx(expected.metrics["total_torque"], 1e-5)

    robot = scenario.robot
    obstacle = ObstacleSet([polygon])
    hits = obstacle.collides(q[:, :2], q[:, 2], robot.platform_length, robot.platform_width)
    assert not hits.any()
    free_scenario = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")
    free = plan_scenario(free_scenario.with_changes(method="general")).plan
    assert obstacle.collides(
        free.q[:, :2], free.q[:, 2], robot.platform_length, robot.platform_width
    ).any()  # without the obstacle the plan would drive through it
    drawn = planner.probe.wait_for(
        lambda: [
            m
            for a in planner.probe.messages("markers")
            for m in a.markers
            if m.ns == "plan_ee_path" and m.header.stamp == parts["arm_trajectory"].header.stamp
        ],
        10.0,
    )
    assert drawn  # the plan is drawn in markers too


def test_static_obstacles_and_markers(planner):
    text = "[[[10.0, 10.0], [11.0, 10.0], [11.0, 11.0]]]"
    mark = planner.mark()
    set_ok(planner, {"static_obstacles": text})
    planner.wait_status(lambda s: "static_obstacles; 1 obstacle(s)" in s.message, mark)
    markers = planner.probe.wait_for(
        lambda: [
            m
            for a in planner.probe.messages("markers")
            for m in a.markers
            if m.ns == "obstacles" and m.action == m.ADD and m.points and m.points[0].x == 10.0
        ],
        10.0,
    )
    assert markers and len(markers[-1].points) == 4  # closed triangle
    set_ok(planner, {"static_obstacles": ""})


def test_search_retries_say_what_they_searched_and_can_be_turned_off(planner, config_dir):
    # the node's template (config/planner.yaml): the paper's mixed scenario, general method,
    # automatic goals; a 0.3 m box on its neutral platform path makes its three seeds collide
    template = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml").with_changes(
        method="general", goal_heading=None, goal_shoulder=None
    )
    box = box_on_the_neutral_path(template)
    set_ok(planner, {"replan_on_obstacles": False, "ga.population_size": 3})
    set_ok(planner, {"ga.generations": 1, "search_retries": False})
    mark = publish_obstacle(planner, box, 3)
    planner.wait_status(lambda s: "obstacle id 3 set; 1 obstacle(s)" in s.message, mark)

    mark = publish_path(planner, PAPER_LINE)  # 3 evaluations, the seeds: all collide
    alone = outcome(planner, mark, ERROR, "no feasible motion found in 3 evaluations")
    assert "searched again" not in alone.message

    set_ok(planner, {"search_retries": True})
    mark = publish_path(planner, PAPER_LINE)
    retried = outcome(planner, mark, ERROR, "no feasible motion found in 3 evaluations")
    assert "searched again without one (cmaes over 3 shape terms" in retried.message
    assert "genetic over 6 shape terms" in retried.message


def test_an_unknown_parameter_in_a_params_file_is_reported_not_ignored(launch, tmp_path):
    extra = tmp_path / "old.yaml"
    extra.write_text("/**:\n  ros__parameters:\n    repair.seed: 3\n    handover_retrys: 1\n")
    graph = launch([("mobman_ros.nodes.planner_node", ["--params-file", str(extra)])])
    try:
        (process,) = graph.processes
        assert process.wait_for_line("repair.seed is not a parameter of this node", 60.0)
        assert "it was renamed regeneration.seed" in process.output()
        assert process.wait_for_line("handover_retrys is not a parameter of this node", 60.0)
        assert graph.get_parameters(NODE, ["regeneration.seed"])["regeneration.seed"] == 0
    finally:
        graph.close()
