"""``mobman_fake_robot``: executes the planner's trajectories like a differential-drive robot.

Interface (msg_docs/fake_robot_node.md): ``arm_trajectory``, ``wheel_trajectory``,
``base_trajectory`` and ``planned_path`` in (latched, as the planner publishes them);
``joint_states``, ``odom``, ``ee_pose``, ``markers`` and ``/diagnostics`` out at ``rate``.

A plan is the arm and wheel trajectories of one ``header.stamp``; it is checked (joint
names, strictly increasing ``time_from_start``, finite values), queued, and started at its
stamp if the robot is then within ``start_tolerance`` of it (a plan from rest that arrives
late starts on arrival, shifted; msg_docs/trajectories.md, "Late delivery");
base_trajectory (else planned_path) is the tracking reference. The motion itself is
:class:`mobman_ros.nodes.execution.PlanFollower`.
"""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from mobman_ros.core.errors import PlanningInputError
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.diagnostics import guarded, log_line, publish_status
from mobman_ros.nodes.executable_plan import ExecutablePlan
from mobman_ros.nodes.execution import PlanFollower
from mobman_ros.nodes.lifecycle import run_node
from mobman_ros.nodes.parameters import (
    declare,
    fake_robot_settings,
    fake_robot_specs,
    given_parameters,
    unknown_parameters,
)
from mobman_ros.nodes.qos import EVENTS, LATCHED, LATCHED_IN, STATE
from mobman_ros.protocol import names as sn
from mobman_ros.protocol.execution import ExecutionState, ExecutionStatus
from mobman_ros.protocol.levels import Level

NODE_NAME = sn.FAKE_ROBOT_NODE
STATUS_NAME = sn.ROBOT_EXECUTION  # published as "<fully qualified node name>: execution"
STATUS_PERIOD_S = 0.5
KEEP_STAMPS = 8  # stamps whose parts are kept (the latest received) while the plan completes


class FakeRobotNode(Node):
    """Simulated mobile manipulator following the published plans."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self._fqn = self.get_fully_qualified_name()  # names its statuses, e.g. /robot1/...
        self._settings = fake_robot_settings(declare(self, fake_robot_specs()))
        s = self._settings
        self._follower = PlanFollower(
            s.robot,
            s.initial_q,
            self._now_ns(),
            s.start_tolerance,
            s.substeps,
            max_delivery_delay=s.max_delivery_delay,
        )
        self._parts: dict[int, dict[str, object]] = {}
        self._started: set[int] = set()
        self._joint_pub = self.create_publisher(JointState, "joint_states", STATE)
        self._odom_pub = self.create_publisher(Odometry, "odom", STATE)
        self._ee_pub = self.create_publisher(PoseStamped, "ee_pose", STATE)
        self._marker_pub = self.create_publisher(MarkerArray, "markers", LATCHED)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", EVENTS)
        self.create_subscription(
            JointTrajectory, "arm_trajectory", guarded(self._on_arm, self.get_logger()), LATCHED_IN
        )
        self.create_subscription(
            JointTrajectory,
            "wheel_trajectory",
            guarded(self._on_wheels, self.get_logger()),
            LATCHED_IN,
        )
        self.create_subscription(
            MultiDOFJointTrajectory,
            "base_trajectory",
            guarded(self._on_base, self.get_logger()),
            LATCHED_IN,
        )
        self.create_subscription(
            Path, "planned_path", guarded(self._on_path, self.get_logger()), LATCHED_IN
        )
        # the planner announces the stamps of its stop plans (msg_docs/safety.md)
        self._stop_stamps: list[int] = []
        self.create_subscription(
            Header, "stop_plans", guarded(self._on_stop_plan, self.get_logger()), LATCHED_IN
        )
        self._marker_every = max(1, round(s.rate / s.marker_rate))
        self._status_every = max(1, round(s.rate * STATUS_PERIOD_S))
        self._ticks = 0
        self.create_timer(1.0 / s.rate, guarded(self._tick, self.get_logger()))
        q = s.initial_q
        self.get_logger().info(
            f"ready at x={q[0]:.3f} y={q[1]:.3f} heading={q[2]:.4f}, arm "
            f"[{q[3]:.4f}, {q[4]:.4f}, {q[5]:.4f}] rad, {s.rate:g} Hz"
        )
        for line in unknown_parameters(given_parameters(self), fake_robot_specs()):
            name = STATUS_NAME.full_name(self._fqn)
            publish_status(self._diag_pub, self._now_ns(), name, Level.ERROR, line, {}, self._fqn)
            log_line(self.get_logger(), Level.ERROR, line)

    # -- trajectory parts ------------------------------------------------------------------
    def _on_arm(self, msg: JointTrajectory) -> None:
        self._part(
            msg, "arm", lambda: cv.joint_trajectory_arrays(msg, ARM_JOINT_NAMES, "arm_trajectory")
        )

    def _on_wheels(self, msg: JointTrajectory) -> None:
        self._part(
            msg,
            "wheels",
            lambda: cv.joint_trajectory_arrays(msg, WHEEL_JOINT_NAMES, "wheel_trajectory"),
        )

    def _on_base(self, msg: MultiDOFJointTrajectory) -> None:
        self._part(msg, "base", lambda: cv.base_trajectory_arrays(msg))

    def _on_path(self, msg: Path) -> None:
        self._part(msg, "path", lambda: cv.planned_path_arrays(msg))

    def _part(self, msg, kind: str, convert) -> None:
        stamp = cv.time_ns(msg.header.stamp)
        name = cv.stamp_text(stamp)
        try:
            value = convert()
        except PlanningInputError as exc:
            if kind in ("arm", "wheels"):
                refused = f"refused plan {name}: {exc}"
                self._emit(
                    ExecutionStatus(Level.ERROR, ExecutionState.REFUSED, refused, {"plan": name})
                )
                self._parts.setdefault(stamp, {})["refused"] = True
            else:
                ignored = f"plan {name}: {kind} ignored: {exc}"
                self._emit(
                    ExecutionStatus(Level.WARN, ExecutionState.REFERENCE, ignored, {"plan": name})
                )
            return
        parts = self._parts.setdefault(stamp, {})
        parts[kind] = value
        for plan in self._follower.plans():  # a reference arriving after its plan
            if plan.stamp_ns == stamp and kind == "base":
                plan.base = value
            if plan.stamp_ns == stamp and kind == "path" and plan.path is None:
                plan.path = value
        if stamp not in self._started and "arm" in parts and "wheels" in parts:
            if parts.get("refused"):
                return
            self._started.add(stamp)
            plan = ExecutablePlan(
                stamp, parts["arm"], parts["wheels"], parts.get("base"), parts.get("path")
            )
            plan.stop = stamp in self._stop_stamps
            try:
                self._follower.offer(plan, self._now_ns())
            except PlanningInputError as exc:
                refused = f"refused plan {name}: {exc}"
                self._emit(
                    ExecutionStatus(Level.ERROR, ExecutionState.REFUSED, refused, {"plan": name})
                )
            self._flush_events()
        for old in list(self._parts)[:-KEEP_STAMPS]:  # the first received go first
            del self._parts[old]
        self._started = {s for s in self._started if s in self._parts}

    def _on_stop_plan(self, msg: Header) -> None:
        stamp = cv.time_ns(msg.stamp)
        self._stop_stamps = [*self._stop_stamps[-KEEP_STAMPS + 1 :], stamp]
        self._follower.mark_stop(stamp)
        self._flush_events()

    # -- simulation ------------------------------------------------------------------------
    def _tick(self) -> None:
        now = self._now_ns()
        self._follower.step(now)
        state = self._follower.state
        s = self._settings
        q = state.q
        self._joint_pub.publish(
            cv.joint_state_msg(
                now,
                ARM_JOINT_NAMES + WHEEL_JOINT_NAMES,
                np.concatenate((state.arm, state.wheel_angles)),
                np.concatenate((state.arm_rates, state.wheel_rates)),
                np.concatenate((state.effort[2:5], state.effort[0:2])),
            )
        )
        self._odom_pub.publish(
            cv.odometry_msg(now, s.frame_id, s.child_frame_id, state.pose, state.twist)
        )
        self._ee_pub.publish(cv.ee_pose_msg(s.robot, q, now, s.frame_id))
        if self._ticks % self._marker_every == 0:
            self._marker_pub.publish(
                MarkerArray(markers=cv.robot_markers(s.robot, q, s.frame_id, now))
            )
        if self._ticks % self._status_every == 0:
            self._emit(self._follower.status())
        self._flush_events()
        self._ticks += 1

    def _flush_events(self) -> None:
        events, self._follower.events = self._follower.events, []
        for event in events:
            self._emit(event)

    def _emit(self, event: ExecutionStatus) -> None:
        values = event.to_values()
        publish_status(
            self._diag_pub,
            self._now_ns(),
            STATUS_NAME.full_name(self._fqn),
            event.level,
            event.message,
            values,
            self._fqn,
        )
        periodic = "elapsed_s" in values or (
            event.state is ExecutionState.STOPPED and not event.plan
        )
        if event.state is not ExecutionState.IDLE and not periodic:
            figures = ", ".join(
                f"{k} {v:.4g}" for k, v in event.values.items() if isinstance(v, float)
            )
            log_line(
                self.get_logger(), event.level, event.message + (f" ({figures})" if figures else "")
            )

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds


def main(args: list[str] | None = None) -> None:
    """Entry point ``fake_robot_node``: init, spin, shut down."""
    run_node(FakeRobotNode, SingleThreadedExecutor, NODE_NAME, args)


if __name__ == "__main__":
    main()
