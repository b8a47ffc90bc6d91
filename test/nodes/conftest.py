"""Fixtures for the node integration tests: node processes and a probe in their domain.

`launch` (session) starts nodes as their own processes (`python -m mobman_ros.nodes.X
--ros-args ...`, :class:`support.processes.NodeProcess`) in a fresh ROS domain with a
:class:`Graph` probe; the test modules wrap it in module-scoped fixtures so a few processes
serve several tests.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Path as PathMsg
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter as RclpyParameter
from rclpy.parameter import parameter_value_to_python
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol import names as sn
from mobman_ros.protocol.records import Outcome
from support.probe import LATCHED_IN, GraphProbe
from support.processes import NodeProcess, node_environment

DISCOVERY_S = 10.0  # generous: wait_for_service had outliers of 3.3 s (shared notes §1)
PLAN_TOPICS = {
    "arm_trajectory": JointTrajectory,
    "wheel_trajectory": JointTrajectory,
    "base_trajectory": MultiDOFJointTrajectory,
    "planned_path": PathMsg,
}


class Graph:
    """A probe subscribed to every output, with the helpers the tests share."""

    def __init__(self, domain_id: int, processes: list[NodeProcess]) -> None:
        self.processes = processes
        self.probe = GraphProbe(domain_id)
        for topic, msg_type in PLAN_TOPICS.items():
            self.probe.subscribe(topic, msg_type, LATCHED_IN)
        self.probe.subscribe("/diagnostics", DiagnosticArray)

    # diagnostics ------------------------------------------------------------------------
    def statuses(self, since: int = 0) -> list:
        """Every DiagnosticStatus received, in order (from index ``since``)."""
        return [s for d in self.probe.messages("/diagnostics") for s in d.status][since:]

    def mark(self) -> int:
        return len(self.statuses())

    def wait_status(self, predicate: Callable, since: int = 0, timeout: float = 20.0):
        """The first status from ``since`` on that satisfies ``predicate`` (or fail)."""
        found = self.probe.wait_for(
            lambda: next((s for s in self.statuses(since) if predicate(s)), None), timeout
        )
        if found is None:
            self.fail_with_logs(f"no matching diagnostic in {timeout} s")
        return found

    def plan_outcome(self, since: int, timeout: float = 20.0):
        """The planner's first status with outcome ``published``, or any ERROR status, from
        ``since`` on."""
        return self.wait_status(
            lambda s: (
                (sn.PLANNER_PLANNING.matches(s.name) and cv.status_outcome(s) == Outcome.PUBLISHED)
                or s.level == DiagnosticStatus.ERROR
            ),
            since,
            timeout,
        )

    def robot_event(self, state: str, plan: str, since: int = 0, timeout: float = 20.0):
        """The fake robot's first execution status in ``state`` naming ``plan``."""

        def match(s) -> bool:
            robot = sn.ROBOT_EXECUTION.matches(s.name)
            return robot and cv.status_values(s).get("state") == state and plan in s.message

        return self.wait_status(match, since, timeout)

    def robot_state_is(self, state: str, since: int = 0, timeout: float = 60.0):
        """The fake robot's first execution status in ``state`` (e.g. ``idle``: at rest with
        nothing queued, whatever ran before) from index ``since`` on."""

        def match(s) -> bool:
            return sn.ROBOT_EXECUTION.matches(s.name) and cv.status_values(s).get("state") == state

        return self.wait_status(match, since, timeout)

    def fail_with_logs(self, message: str) -> None:
        recent = [f"{s.level!r} {s.name}: {s.message}" for s in self.statuses()[-15:]]
        logs = "\n".join(f"--- {p.name}\n{p.output()[-3000:]}" for p in self.processes)
        pytest.fail(f"{message}\nlast diagnostics:\n" + "\n".join(recent) + f"\n{logs}")

    # plans --------------------------------------------------------------------------------
    def plans(self) -> dict[int, dict[str, object]]:
        """Received plan parts by stamp: ``{stamp_ns: {topic: msg}}``."""
        out: dict[int, dict[str, object]] = {}
        for topic in PLAN_TOPICS:
            for msg in self.probe.messages(topic):
                out.setdefault(cv.time_ns(msg.header.stamp), {})[topic] = msg
        return out

    def wait_plan(self, stamp_text: str, timeout: float = 10.0) -> dict[str, object]:
        """All four parts of the plan named ``stamp_text``."""

        def complete():
            for stamp, parts in self.plans().items():
                if cv.stamp_text(stamp) == stamp_text and len(parts) == len(PLAN_TOPICS):
                    return parts
            return None

        parts = self.probe.wait_for(complete, timeout)
        if parts is None:
            self.fail_with_logs(f"plan {stamp_text} did not arrive complete")
        return parts

    # services and parameters --------------------------------------------------------------
    def trigger(self, name: str) -> Trigger.Response:
        response = self.probe.call(Trigger, name, Trigger.Request(), timeout=DISCOVERY_S)
        assert response is not None, f"{name} did not answer"
        return response

    def get_parameters(self, node: str, names: list[str]) -> dict:
        request = GetParameters.Request(names=names)
        response = self.probe.call(GetParameters, f"/{node}/get_parameters", request, DISCOVERY_S)
        assert response is not None
        return {
            n: parameter_value_to_python(v) for n, v in zip(names, response.values, strict=True)
        }

    def set_parameters(self, node: str, values: dict | list[Parameter]) -> list:
        """SetParameters (one by one, as `ros2 param set`) of ``{name: value}`` or Parameter
        messages; returns the SetParametersResults."""
        parameters = (
            [RclpyParameter(n, value=v).to_parameter_msg() for n, v in values.items()]
            if isinstance(values, dict)
            else values
        )
        request = SetParameters.Request(parameters=parameters)
        response = self.probe.call(SetParameters, f"/{node}/set_parameters", request, DISCOVERY_S)
        assert response is not None
        return list(response.results)

    def close(self) -> None:
        if self.processes is None:
            return
        self.probe.close()
        for process in self.processes:
            process.stop()
        self.processes = None


def raw_parameter(name: str, value: float) -> Parameter:
    """A Parameter message with a DOUBLE value (to set a mistyped value)."""
    return Parameter(
        name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    )


@pytest.fixture(scope="session")
def launch(make_ros_env, repo_root):
    """Factory: ``launch([(module, ros_args), ...]) -> Graph`` in a fresh domain; every
    graph made is closed at the end of the session (modules close theirs earlier)."""
    graphs: list[Graph] = []

    def start(nodes: list[tuple[str, list[str]]]) -> Graph:
        env = node_environment(make_ros_env(), repo_root)
        processes = [NodeProcess(m, args, env, repo_root) for m, args in nodes]
        graph = Graph(int(env["ROS_DOMAIN_ID"]), processes)
        graphs.append(graph)
        time.sleep(0.1)
        for process in processes:
            if process.process.poll() is not None:
                graph.fail_with_logs(f"{process.name} exited at start")
        return graph

    yield start
    for graph in graphs:
        graph.close()


@pytest.fixture(scope="session")
def planner_and_robot(launch, config_dir):
    """Factory: a planner and a fake robot from the config files, in a fresh domain, with
    the probe on ``joint_states`` and ``odom`` and ``graph.path_pub`` on ``ee_path``;
    returned once the planner hears the robot (its state heartbeat says so)."""
    from nav_msgs.msg import Odometry
    from nav_msgs.msg import Path as PathMsg
    from sensor_msgs.msg import JointState

    from mobman_ros.nodes import conversions as cv

    def start() -> Graph:
        graph = launch(
            [
                (module, ["--params-file", str(config_dir / f"{config}.yaml")])
                for module, config in (
                    ("mobman_ros.nodes.planner_node", "planner"),
                    ("mobman_ros.nodes.fake_robot_node", "fake_robot"),
                )
            ]
        )
        graph.probe.subscribe("joint_states", JointState)
        graph.probe.subscribe("odom", Odometry)
        graph.path_pub = graph.probe.publisher("ee_path", PathMsg)
        graph.wait_status(lambda s: cv.status_values(s).get("robot_state") == "fresh")
        return graph

    return start


def _flatten(mapping: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in mapping.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


@pytest.fixture(scope="session")
def params_from_file() -> Callable[[Path], dict]:
    """``yaml_path -> {dotted.parameter.name: value}`` of a ``--params-file`` (its one key is
    ``/**``: it applies to its node in any namespace, msg_docs/several_robots.md)."""
    import yaml

    def read(path: Path) -> dict:
        data = yaml.safe_load(Path(path).read_text())
        assert list(data) == ["/**"], f"{path}: keys {list(data)}, expected only /**"
        return _flatten(data["/**"]["ros__parameters"])

    return read
