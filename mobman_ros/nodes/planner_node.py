"""``mobman_planner``: plans end-effector paths with the paper's GA and publishes trajectories.

Interface (msg_docs/planner_node.md): ``ee_path`` (nav_msgs/Path), ``obstacles``
(geometry_msgs/PolygonInstanceStamped), ``odom`` and ``joint_states`` in; ``arm_trajectory``,
``wheel_trajectory``, ``base_trajectory``, ``planned_path``, ``markers`` (all latched) and
``/diagnostics`` out; services ``~/replan`` and ``~/cancel`` (std_srvs/Trigger).

Its rooms: this module wires topics, services, parameters and the heartbeat; the planning
half (worker thread) is :mod:`~mobman_ros.nodes.planner_planning`, the safety half
:mod:`~mobman_ros.nodes.planner_safety`; ROS-free pieces are ``start_choice``,
``robot_state_cache``, ``progress``, ``timeline``, ``worker`` and ``safety``.

Threads: the executor (callbacks, services) never plans. One worker thread plans the latest
request (:mod:`mobman_ros.nodes.worker`); a newer request stops the running GA at its next
generation, and a plan is published only while its request is still the latest.

Where a plan starts (msg_docs/trajectories.md, "Handover"): while a published plan is still
executing, at the handover time ``t_h = now + handover_delay`` from the state that plan has
then (positions and velocities), stamped ``t_h``; a plan that is not ready by ``t_h`` is
dropped and planned again with a later ``t_h``. Otherwise at rest, from the robot's state
(odom + joint_states, fresher than ``state_timeout``) or else from the ``start.*``
parameters, stamped ``start_lead`` after it is published.
"""

from __future__ import annotations

import math
import sys
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PolygonInstanceStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from mobman_ros.core.errors import PlanningInputError
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.diagnostics import guarded, log_line, publish_status
from mobman_ros.nodes.lifecycle import run_node
from mobman_ros.nodes.obstacle_store import ObstacleStore
from mobman_ros.nodes.parameters import (
    PlannerSettings,
    current_values,
    declare,
    given_parameters,
    plain_value,
    planner_settings,
    planner_specs,
    unknown_parameters,
)
from mobman_ros.nodes.plan_publisher import PlanPublisher
from mobman_ros.nodes.planner_planning import PlannerPlanning
from mobman_ros.nodes.planner_safety import SAFETY_PERIOD_S, PlannerSafety
from mobman_ros.nodes.qos import EVENTS, LATCHED, REQUESTS, STOP_ANNOUNCEMENTS
from mobman_ros.nodes.robot_state_cache import RobotStateCache
from mobman_ros.nodes.safety import Verdict
from mobman_ros.nodes.safety_parameters import safety_specs
from mobman_ros.nodes.start_choice import PathRequest
from mobman_ros.nodes.timeline import NS, PlanTimeline, PublishedPlan
from mobman_ros.nodes.worker import LatestRequestWorker, Request
from mobman_ros.protocol import names as sn
from mobman_ros.protocol.keys import KEY_OUTCOME
from mobman_ros.protocol.levels import Level
from mobman_ros.protocol.records import Outcome, RequestStopped

NODE_NAME = sn.PLANNER_NODE
# Published as "<fully qualified node name>: <topic>" (mobman_ros/protocol/names.py).
STATUS_PLANNING = sn.PLANNER_PLANNING
STATUS_INPUTS = sn.PLANNER_INPUTS
STATUS_ROBOT_STATE = sn.PLANNER_ROBOT_STATE
STATE_ERROR_PERIOD_S = 1.0  # at most one robot-state ERROR a second (odom arrives at 50 Hz)
STATUS_STATE = sn.PLANNER_STATE
HEARTBEAT_PERIOD_S = 1.0
# GIL switch interval of the process (Python's default 5 ms). The planning thread is busy
# in Python and numpy between its kernels; each executor callback takes the GIL back dozens
# of times (every rcl call releases it), so at 5 ms a callback waited up to ~1.5 s under a
# 100 Hz path storm (~/replan p50 1 s); at 0.5 ms, p99 50 ms (test/stress/test_replan_storm).
GIL_SWITCH_INTERVAL_S = 0.0005


class PlannerNode(PlannerPlanning, PlannerSafety, Node):
    """The planner: inputs to requests, requests to plans in a worker, plans to messages."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self._fqn = self.get_fully_qualified_name()  # names its statuses, e.g. /robot1/...
        self._specs = planner_specs()
        self._settings: PlannerSettings = planner_settings(declare(self, self._specs))
        self._safety_values = declare(self, safety_specs())  # read-only, msg_docs/safety.md
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self._lock = threading.RLock()  # inputs, settings, timeline
        self._obstacles = ObstacleStore(self._settings.static_obstacles)
        self._last_path: PathRequest | None = None
        self._robot = RobotStateCache()
        self._state_error_at = -math.inf
        self._timeline = PlanTimeline()
        self._marker_ids: set[tuple[str, int]] = set()
        self._refused: tuple[str, int] = ("", 0)  # last refused obstacle message, time
        self._robot_fresh = False  # the last look at odom + joint_states found them fresh
        self._closed = False  # set once the worker has stopped: nothing is published after

        group = ReentrantCallbackGroup()
        self._plans = PlanPublisher(self)
        self._marker_pub = self.create_publisher(MarkerArray, "markers", LATCHED)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", EVENTS)
        self.create_subscription(
            Path, "ee_path", self._guard(self._on_path), REQUESTS, callback_group=group
        )
        # Latched and volatile obstacle publishers are both heard; an unchanged polygon is
        # ignored, so hearing one twice replans once.
        for qos in (LATCHED, REQUESTS):
            self.create_subscription(
                PolygonInstanceStamped,
                "obstacles",
                self._guard(self._on_obstacle),
                qos,
                callback_group=group,
            )
        self.create_subscription(
            Odometry,
            "odom",
            self._guard(self._on_odom),
            qos_profile_sensor_data,
            callback_group=group,
        )
        self.create_subscription(
            JointState,
            "joint_states",
            self._guard(self._on_joints),
            qos_profile_sensor_data,
            callback_group=group,
        )
        self.create_service(Trigger, "~/replan", self._guard(self._on_replan), callback_group=group)
        self.create_service(Trigger, "~/cancel", self._guard(self._on_cancel), callback_group=group)
        # safe execution (msg_docs/safety.md): the decisions are nodes/safety.py's
        self._detour: tuple[int, Verdict] | None = None  # (request id, pending DETOUR verdict)
        self._stop_pub = self.create_publisher(Header, "stop_plans", STOP_ANNOUNCEMENTS)
        self.create_service(Trigger, "~/stop", self._guard(self._on_stop), callback_group=group)
        self.create_timer(SAFETY_PERIOD_S, self._guard(self._safety_tick), callback_group=group)
        self._worker = LatestRequestWorker(
            self._plan_request, self._on_worker_error, warm_up=self._warm_up
        )
        self.create_timer(HEARTBEAT_PERIOD_S, self._guard(self._heartbeat), callback_group=group)
        if self._settings.static_obstacles:
            self._publish_markers(self._timeline.last)
        self.get_logger().info(
            f"ready: planning in '{self._settings.frame_id}', "
            f"{len(self._settings.static_obstacles)} static obstacle(s)"
        )
        for line in unknown_parameters(given_parameters(self), [*self._specs, *safety_specs()]):
            self._report(STATUS_INPUTS, Level.ERROR, line, {})

    # -- parameters ------------------------------------------------------------------------
    def _check_parameters(self, parameters: list) -> SetParametersResult:
        values = current_values(self, self._specs)
        values.update({p.name: plain_value(p.value) for p in parameters})
        try:
            planner_settings(values)
        except PlanningInputError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list) -> None:
        settings = planner_settings(current_values(self, self._specs))
        with self._lock:
            self._settings = settings
            changed = self._obstacles.set_static(settings.static_obstacles)
        names = ", ".join(p.name for p in parameters)
        self.get_logger().info(f"parameters set ({names}); they apply to the next plan")
        if changed:
            self._obstacles_changed("static_obstacles")

    # -- inputs ----------------------------------------------------------------------------
    def _on_path(self, msg: Path) -> None:
        try:
            waypoints, times = cv.path_waypoints(msg, self._settings.frame_id)
        except PlanningInputError as exc:
            self._report(STATUS_INPUTS, Level.ERROR, f"ee_path refused: {exc}", {})
            return
        request = PathRequest(waypoints, times)
        with self._lock:
            self._last_path = request
        self._submit("ee_path", request)

    def _on_obstacle(self, msg: PolygonInstanceStamped) -> None:
        try:
            obstacle_id, polygon = cv.polygon_points(msg, self._settings.frame_id)
        except PlanningInputError as exc:
            key = (str(msg), self._now_ns())
            with self._lock:  # the same message heard by both subscriptions: report once
                repeated = self._refused[0] == key[0] and key[1] - self._refused[1] < NS // 2
                self._refused = key
            if repeated:
                return
            self._report(
                STATUS_INPUTS,
                Level.ERROR,
                f"obstacle refused (not stored): {exc}",
                {"id": msg.polygon.id},
            )
            return
        with self._lock:
            changed = self._obstacles.upsert(obstacle_id, polygon)
        if changed:
            what = "removed" if polygon is None else "set"
            self._obstacles_changed(f"obstacle id {obstacle_id} {what}")

    def _obstacles_changed(self, what: str) -> None:
        with self._lock:
            count = len(self._obstacles.polygons())
            path, replan = self._last_path, self._settings.replan_on_obstacles
        self._watch_obstacles(replan and path is not None)  # first: a stop may be due
        self._report(STATUS_INPUTS, Level.OK, f"{what}; {count} obstacle(s)", {"obstacles": count})
        self._publish_markers(self._timeline.last)

    def _on_odom(self, msg: Odometry) -> None:
        with self._lock:
            self._robot.on_odom(msg, self._now_ns())
        self._check_robot_state()
        self._robot_heard()

    def _on_joints(self, msg: JointState) -> None:
        with self._lock:
            self._robot.on_joints(msg, self._now_ns())
        self._check_robot_state()
        self._robot_heard()

    def _check_robot_state(self) -> None:
        """ERROR (at most once a second) when the latest odom + joint_states cannot be used:
        wrong frame, wrong or missing joint names, non-finite values."""
        with self._lock:
            reason = self._robot.problem(self._settings.frame_id)
        now = time.monotonic()
        if reason is None or now - self._state_error_at < STATE_ERROR_PERIOD_S:
            return
        self._state_error_at = now
        message = f"robot state not used (plans start from the start parameters): {reason}"
        self._report(STATUS_ROBOT_STATE, Level.ERROR, message, {})
        self.get_logger().error(message)

    def _robot_heard(self) -> None:
        """Report once when plans start from the robot's state (again)."""
        with self._lock:
            if self._robot_fresh or not self._robot.heard:
                return
            state = self._fresh_robot_state(self._now_ns())
            self._robot_fresh = state is not None
        if state is not None:
            self._report(
                STATUS_INPUTS,
                Level.OK,
                "robot state heard: plans from rest start from it",
                {"x": float(state[0][0]), "y": float(state[0][1]), "heading": float(state[0][2])},
            )

    def _fresh_robot_state(self, now: int) -> tuple[np.ndarray, np.ndarray] | None:
        settings = self._settings
        return self._robot.fresh(now, settings.state_timeout, settings.frame_id)

    def _on_replan(self, _request: Trigger.Request, response: Trigger.Response):
        with self._lock:
            path = self._last_path
        if path is None:
            response.success = False
            response.message = "nothing to replan: no valid path has arrived on ee_path yet"
            return response
        request = self._submit("replan", None)
        response.success = True
        response.message = f"request {request.id} queued: replan of the last path"
        return response

    def _on_cancel(self, _request: Trigger.Request, response: Trigger.Response):
        ids = self._worker.cancel()
        response.success = bool(ids)
        response.message = (
            f"cancelled request {', '.join(map(str, ids))}" if ids else "nothing to cancel"
        )
        return response

    def _submit(self, source: str, path: PathRequest | None) -> Request:
        """Queue a request for ``path``; None means the last path when planning starts, so
        a replan never plans a path older than one that arrived meanwhile."""
        request, dropped = self._worker.submit(source, path)
        if dropped is not None:
            reason = f"superseded by request {request.id} before it started"
            self._report_planning(RequestStopped(dropped.id, dropped.source, reason, request.id))
        self.get_logger().info(f"request {request.id} ({source}) queued")
        return request

    # -- outputs ---------------------------------------------------------------------------
    def _heartbeat(self) -> None:
        """The node's state once a second: request being planned, robot state, obstacles."""
        now = self._now_ns()
        with self._lock:
            heard = self._robot.heard
            fresh = heard and self._fresh_robot_state(now) is not None
            pose = self._robot.pose()
            last = self._timeline.last
            busy = self._timeline.busy(now)
            count = len(self._obstacles.polygons())
        running = self._worker.running
        robot = "fresh" if fresh else ("stale" if heard else "not heard")
        message = f"planning request {running.id}" if running else "idle"
        values = {
            "robot_state": robot,
            "obstacles": count,
            "last_plan": cv.stamp_text(last.stamp_ns) if last else "",
            "plan_executing": busy,
        }
        if pose is not None:  # the platform pose a plan now would start from (last odom)
            values.update(robot_x=float(pose[0]), robot_y=float(pose[1]))
            values.update(robot_heading=float(pose[2]))
        name = STATUS_STATE.full_name(self._fqn)
        publish_status(self._diag_pub, now, name, Level.OK, message, values, self._fqn)

    def _publish_markers(self, record: PublishedPlan | None) -> None:
        with self._lock:
            named = self._obstacles.named()
            robot, frame = self._settings.template.robot, self._settings.frame_id
        now = self._now_ns()
        markers = cv.obstacle_markers(named, frame, now)
        if record is not None:
            markers += cv.plan_markers(record.plan, robot, frame, record.stamp_ns)
        with self._lock:
            if self._closed:
                return
            stale = cv.deleted_markers(self._marker_ids, markers, frame, now)
            self._marker_ids = {(m.ns, m.id) for m in markers}
            self._marker_pub.publish(MarkerArray(markers=stale + markers))

    def _report(self, status: sn.StatusName, level: Level, message: str, values: dict) -> None:
        if self._closed:  # (no lock: callbacks must not queue behind each other's publish)
            return
        name = status.full_name(self._fqn)
        publish_status(self._diag_pub, self._now_ns(), name, level, message, values, self._fqn)
        if status == STATUS_PLANNING and values.get(KEY_OUTCOME) == Outcome.PROGRESS:
            return  # progress goes to /diagnostics only
        log_line(self.get_logger(), level, message)

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _guard(self, callback):
        return guarded(callback, self.get_logger())

    def destroy_node(self) -> None:
        """Stop the planning thread first (a running GA stops at its next generation and may
        still report, the context being alive), then nothing more is published."""
        self._worker.stop()
        self._closed = True
        if self._worker.alive:
            self.get_logger().warn("planning thread still busy at shutdown: its output is dropped")
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Entry point ``planner_node``: init, spin a MultiThreadedExecutor, shut down."""
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    run_node(PlannerNode, lambda: MultiThreadedExecutor(num_threads=4), NODE_NAME, args)


if __name__ == "__main__":
    main()
