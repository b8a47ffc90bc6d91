"""Two robots in one ROS domain: a planner and a fake robot in /robot1 and two in /robot2.

All four nodes load the same config files (config/planner.yaml, config/fake_robot.yaml,
keyed ``/**``) and run under ``-r __ns:=/robotN``. Each robot plans and executes its own
path; a probe in each namespace shows that neither hears the other's topics or services,
and the shared ``/diagnostics`` names every status by its node's fully qualified name
(msg_docs/several_robots.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol import names as sn
from mobman_ros.protocol.records import Outcome
from support.probe import LATCHED_IN, GraphProbe

pytestmark = pytest.mark.integration

NAMESPACES = ("/robot1", "/robot2")
# a different path for each robot, both from the paper start, so their plans differ
PATHS = {
    "/robot1": np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]]),
    "/robot2": np.array([[2.0, 0.0, 1.0], [-1.5, 1.8, 1.8]]),
}
PLAN_TOPICS = {
    "arm_trajectory": JointTrajectory,
    "wheel_trajectory": JointTrajectory,
    "base_trajectory": MultiDOFJointTrajectory,
    "planned_path": PathMsg,
}
WAIT_S = 90.0  # generous: four nodes and two plans on two shared cores


@pytest.fixture(scope="module")
def robots(launch, config_dir):
    nodes = []
    for ns in NAMESPACES:
        remap = ["-r", f"__ns:={ns}"]
        for module, params in (
            ("planner_node", "planner.yaml"),
            ("fake_robot_node", "fake_robot.yaml"),
        ):
            nodes.append(
                (f"mobman_ros.nodes.{module}", [*remap, "--params-file", str(config_dir / params)])
            )
    graph = launch(nodes)  # its probe is in the root namespace: it must hear no plan
    domain = graph.probe.context.get_domain_id()
    graph.probes = {}
    try:
        for ns in NAMESPACES:
            probe = GraphProbe(domain, "mobman_probe", namespace=ns)
            for topic, msg_type in PLAN_TOPICS.items():
                probe.subscribe(topic, msg_type, LATCHED_IN)
            probe.subscribe("ee_pose", PoseStamped)
            probe.subscribe("/diagnostics", DiagnosticArray)
            probe.path_pub = probe.node.create_publisher(PathMsg, "ee_path", 10)
            graph.probes[ns] = probe
        yield graph
    finally:
        for probe in graph.probes.values():
            probe.close()
        graph.close()


def own_statuses(probe: GraphProbe, ns: str) -> list:
    return [
        s
        for d in probe.messages("/diagnostics")
        for s in d.status
        if sn.is_planner(s.name, ns) or sn.is_robot(s.name, ns)
    ]


def wait_own(graph, ns: str, predicate, what: str):
    probe = graph.probes[ns]
    found = probe.wait_for(
        lambda: next((s for s in own_statuses(probe, ns) if predicate(s)), None), WAIT_S
    )
    if found is None:
        graph.fail_with_logs(f"{ns}: no {what} in {WAIT_S} s")
    return found


def test_two_namespaces_plan_and_execute_their_own_paths(robots):
    graph = robots
    for ns in NAMESPACES:  # each planner hears its own robot
        wait_own(
            graph,
            ns,
            lambda s: (
                sn.PLANNER_STATE.matches(s.name)
                and cv.status_values(s).get("robot_state") == "fresh"
            ),
            "heartbeat with a fresh robot state",
        )
        # the files applied under the namespace (a node-name key would leave the defaults)
        planner = graph.get_parameters(f"{ns[1:]}/{sn.PLANNER_NODE}", ["start.x", "goal.shoulder"])
        assert planner["start.x"] == 3.163  # and goal.shoulder .nan (automatic): from the file
        assert math.isnan(planner["goal.shoulder"])
        robot = graph.get_parameters(f"{ns[1:]}/{sn.FAKE_ROBOT_NODE}", ["initial.x", "initial.ee"])
        assert robot["initial.x"] == 3.163 and list(robot["initial.ee"]) == [2.0, 0.0, 1.0]

    def replan(ns: str) -> str:
        response = graph.probes[ns].call(  # a relative name: in the probe's namespace
            Trigger, f"{sn.PLANNER_NODE}/replan", Trigger.Request(), timeout=20.0
        )
        assert response is not None, f"{ns}: ~/replan did not answer"
        return response.message

    plans: dict[str, str] = {}
    ends: dict[str, int] = {}  # each plan's end, ns
    for k, ns in enumerate(NAMESPACES):
        probe = graph.probes[ns]
        assert probe.wait_for(lambda p=probe: p.path_pub.get_subscription_count() >= 1, WAIT_S)
        for other in NAMESPACES[k:]:  # no path has reached a planner whose robot is not served
            assert "no valid path" in replan(other), other
        probe.path_pub.publish(cv.path_msg(PATHS[ns], "map"))
        published = wait_own(
            graph,
            ns,
            lambda s: (
                (sn.PLANNER_PLANNING.matches(s.name) and cv.status_outcome(s) == Outcome.PUBLISHED)
                or s.level == DiagnosticStatus.ERROR
            ),
            "planner outcome",
        )
        assert published.level == DiagnosticStatus.OK, published.message
        values = cv.status_values(published)
        assert values["start"] == "robot state"
        plans[ns] = values["plan"]
        seconds, nanoseconds = values["plan"].split(".")
        ends[ns] = int(seconds) * 1_000_000_000 + int(nanoseconds)
        ends[ns] += int(float(values["duration_s"]) * 1e9)
    assert plans["/robot1"] != plans["/robot2"]

    for ns in NAMESPACES:  # each robot executes its own plan to the end of its own path
        wait_own(
            graph,
            ns,
            lambda s, p=plans[ns]: (
                sn.ROBOT_EXECUTION.matches(s.name)
                and cv.status_values(s).get("state") == "done"
                and p in s.message
            ),
            f"done plan {plans[ns]}",
        )
        probe = graph.probes[ns]

        def after_end(p=probe, end=ends[ns]) -> list:  # "done" may overtake the last ticks
            return [m for m in p.messages("ee_pose") if cv.time_ns(m.header.stamp) >= end]

        late = probe.wait_for(after_end, WAIT_S)
        assert late, f"{ns}: no ee_pose stamped after the end of plan {plans[ns]}"
        last = late[0].pose.position
        np.testing.assert_allclose([last.x, last.y, last.z], PATHS[ns][-1], atol=0.01)

    for ns in NAMESPACES:
        probe = graph.probes[ns]
        # topics: each namespace's probe received only its own plan, complete
        for topic in PLAN_TOPICS:
            stamps = {cv.stamp_text(cv.time_ns(m.header.stamp)) for m in probe.messages(topic)}
            assert stamps == {plans[ns]}, (ns, topic, stamps)
        # diagnostics: every status of this namespace's nodes names only this robot's plans
        mentioned = {
            cv.status_values(s)["plan"]
            for s in own_statuses(probe, ns)
            if "plan" in cv.status_values(s) and cv.status_values(s)["plan"]
        }
        assert mentioned == {plans[ns]}, (ns, mentioned)
    # nothing of ours in the root namespace (another run that shares the ROS domain by
    # chance may publish there: the checks are on our plans and our nodes, not on silence)
    ours = set(plans.values())
    for topic in PLAN_TOPICS:
        leaked = {cv.stamp_text(cv.time_ns(m.header.stamp)) for m in graph.probe.messages(topic)}
        assert not leaked & ours, (topic, leaked & ours)

    # /diagnostics: our nodes name every status by their fully qualified name, as hardware_id
    nodes = {
        sn.fully_qualified_name(ns, node)
        for ns in NAMESPACES
        for node in (sn.PLANNER_NODE, sn.FAKE_ROBOT_NODE)
    }
    statuses = graph.statuses()
    assert {s.hardware_id for s in statuses} >= nodes
    for s in statuses:
        if s.hardware_id in nodes:
            assert s.name.startswith(s.hardware_id + sn.SEPARATOR), (s.name, s.hardware_id)
        if cv.status_values(s).get("plan") in ours:  # whoever speaks of our plans is ours
            assert s.hardware_id in nodes and sn.namespace_of(s.name) in NAMESPACES, s.name
    names = {s.name for s in statuses}
    for ns in NAMESPACES:
        planner = sn.fully_qualified_name(ns, sn.PLANNER_NODE)
        robot = sn.fully_qualified_name(ns, sn.FAKE_ROBOT_NODE)
        assert sn.PLANNER_PLANNING.full_name(planner) in names  # /robot1/mobman_planner: planning
        assert sn.ROBOT_EXECUTION.full_name(robot) in names

    # services: each planner's services are under its namespace (and none in the root unless
    # a planner of another run is there)
    services = dict(graph.probe.node.get_service_names_and_types())
    for ns in NAMESPACES:
        assert f"{ns}/{sn.PLANNER_NODE}/replan" in services
    if (sn.PLANNER_NODE, "/") not in graph.probe.node.get_node_names_and_namespaces():
        assert not [name for name in services if name.startswith(f"/{sn.PLANNER_NODE}/")]
