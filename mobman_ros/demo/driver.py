"""The demo's own ROS node: publishes the scenario's inputs and follows the diagnostics."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PolygonInstanceStamped
from nav_msgs.msg import Path
from rclpy.node import Node

from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.qos import LATCHED
from mobman_ros.protocol import names as sn
from mobman_ros.protocol.execution import ExecutionState, execution_state
from mobman_ros.protocol.keys import KEY_OUTCOME
from mobman_ros.protocol.levels import Level
from mobman_ros.protocol.records import Outcome

# The planner's outputs that the fake robot and the recorder both subscribe to.
PLAN_TOPICS = ("arm_trajectory", "wheel_trajectory", "base_trajectory", "planned_path")


@dataclass
class DemoState:
    """What the diagnostics have said so far."""

    progress: str = "waiting for the nodes"
    published: list[dict[str, str]] = field(default_factory=list)  # planner outcomes (OK)
    errors: list[str] = field(default_factory=list)
    robot_state: str = ""
    robot_plan: str = ""
    done_plans: list[str] = field(default_factory=list)
    executing_since: dict[str, float] = field(default_factory=dict)  # plan -> elapsed_s seen


class DemoDriver(Node):
    """Publishes ee paths and obstacles (map frame) and tracks planner and robot status."""

    def __init__(self) -> None:
        super().__init__("mobman_demo")
        self.state = DemoState()
        self._path_pub = self.create_publisher(Path, "ee_path", 10)
        self._obstacle_pub = self.create_publisher(PolygonInstanceStamped, "obstacles", LATCHED)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 100)

    def ready(self) -> bool:
        """Planner and recorder both listen to ee_path, the fake robot reports, and both the
        fake robot and the recorder subscribe to the planner's outputs (the recorder subscribes
        a topic only once it has discovered its publisher, so nothing of the run is missed)."""
        return (
            self._path_pub.get_subscription_count() >= 2
            and bool(self.state.robot_state)
            and all(self.count_subscribers(topic) >= 2 for topic in PLAN_TOPICS)
        )

    def publish_obstacle(self, polygon: np.ndarray, obstacle_id: int) -> None:
        self._obstacle_pub.publish(cv.polygon_msg(polygon, obstacle_id, "map", self._now_ns()))

    def publish_path(self, waypoints: np.ndarray) -> None:
        """An untimed path: the planner times it over its `duration` parameter, rest to rest."""
        self._path_pub.publish(cv.path_msg(np.asarray(waypoints), "map", self._now_ns()))

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = cv.status_values(status)
            # the nodes of the driver's own namespace (the demo starts all in the same one)
            if sn.PLANNER_PLANNING.matches(status.name, self.get_namespace()):
                self._on_planner(status.level, status.message, values)
            elif sn.ROBOT_EXECUTION.matches(status.name, self.get_namespace()):
                self._on_robot(status.message, values)

    def _on_planner(self, level: bytes, message: str, values: dict[str, str]) -> None:
        """Progress and published plans by the status's ``outcome`` value (the message is
        only shown: an error's text is what the demo prints)."""
        if Level.of(level) >= Level.ERROR:
            self.state.errors.append(message)
        outcome = values.get(KEY_OUTCOME)
        if outcome == Outcome.PROGRESS:
            self.state.progress = (
                f"planning request {values.get('request')}: generation {values['generation']}, "
                f"best cost {values.get('best_so_far', '?')}"
            )
        elif outcome == Outcome.PUBLISHED:
            self.state.published.append(values)
            self.state.progress = f"plan {values['plan']} published ({values.get('start')})"

    def _on_robot(self, message: str, values: dict[str, str]) -> None:
        self.state.robot_state = execution_state(values) or ""
        plan = values.get("plan", "")
        if self.state.robot_state == ExecutionState.EXECUTING and plan:
            self.state.robot_plan = plan
            elapsed = float(values.get("elapsed_s", values.get("joined_at_s", 0.0)) or 0.0)
            self.state.executing_since[plan] = elapsed
            error = values.get("ee_error_max_m")
            self.state.progress = f"executing plan {plan}: t = {elapsed:.1f} s" + (
                f", end-effector error {float(error) * 1e3:.2f} mm" if error else ""
            )
        elif (
            self.state.robot_state == ExecutionState.DONE
            and plan
            and plan not in self.state.done_plans
        ):
            self.state.done_plans.append(plan)
            self.state.progress = f"done plan {plan}"
