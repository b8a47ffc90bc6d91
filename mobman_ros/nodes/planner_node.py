"""``mobman_planner``: plans end-effector paths with the paper's GA and publishes trajectories.

Interface (msg_docs/planner_node.md): ``ee_path`` (nav_msgs/Path), ``obstacles``
(geometry_msgs/PolygonInstanceStamped), ``odom`` and ``joint_states`` in; ``arm_trajectory``,
``wheel_trajectory``, ``base_trajectory``, ``planned_path``, ``markers`` (all latched) and
``/diagnostics`` out; services ``~/replan`` and ``~/cancel`` (std_srvs/Trigger).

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
from collections.abc import Callable
from dataclasses import dataclass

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
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from mobman_ros.core import kernels
from mobman_ros.core.errors import PlanningInputError
from mobman_ros.core.geometry import ObstacleSet
from mobman_ros.core.handover import scenario_from_state
from mobman_ros.core.optimizers.base import GenerationRecord
from mobman_ros.core.planner import PlanResult, plan_scenario
from mobman_ros.core.problem import PlanningProblem, ProblemEvaluation
from mobman_ros.core.scenario import Scenario
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes import status_names as sn
from mobman_ros.nodes.diagnostics import guarded, log_line, publish_status
from mobman_ros.nodes.lifecycle import run_node
from mobman_ros.nodes.obstacle_store import ObstacleStore
from mobman_ros.nodes.parameters import (
    PlannerSettings,
    current_values,
    declare,
    plain_value,
    planner_settings,
    planner_specs,
)
from mobman_ros.nodes.qos import EVENTS, LATCHED, REQUESTS, STOP_ANNOUNCEMENTS
from mobman_ros.nodes.safety import Action, SafetyMonitor, StopRecord, Verdict
from mobman_ros.nodes.safety_parameters import safety_settings, safety_specs
from mobman_ros.nodes.timeline import NS, PlanTimeline, PublishedPlan
from mobman_ros.nodes.worker import LatestRequestWorker, Request

NODE_NAME = sn.PLANNER_NODE
# Published as "<fully qualified node name>: <topic>" (mobman_ros/nodes/status_names.py).
STATUS_PLANNING = sn.PLANNER_PLANNING
STATUS_INPUTS = sn.PLANNER_INPUTS
STATUS_ROBOT_STATE = sn.PLANNER_ROBOT_STATE
STATE_ERROR_PERIOD_S = 1.0  # at most one robot-state ERROR a second (odom arrives at 50 Hz)
STATUS_STATE = sn.PLANNER_STATE
STATUS_SAFETY = sn.PLANNER_SAFETY
SAFETY_PERIOD_S = 0.02  # how often a pending detour's deadline is checked
# A stop plan must be out this long before its stamp, else it is made again with twice the
# lead (the machine is slow now), at most STOP_ATTEMPTS times; the last one goes out anyway.
STOP_DELIVERY_S = 0.005
STOP_ATTEMPTS = 4
PROGRESS_PERIOD_S = 0.1  # per-generation diagnostics at most at 10 Hz
HEARTBEAT_PERIOD_S = 1.0
# GIL switch interval of the process (Python's default 5 ms). The planning thread is busy
# in Python and numpy between its kernels; each executor callback takes the GIL back dozens
# of times (every rcl call releases it), so at 5 ms a callback waited up to ~1.5 s under a
# 100 Hz path storm (~/replan p50 1 s); at 0.5 ms, p99 50 ms (test/stress/test_replan_storm).
GIL_SWITCH_INTERVAL_S = 0.0005



@dataclass(frozen=True)
class PathRequest:
    """What a request plans: waypoints (K, 3) [m] and optional times (K,) [s]; a detour
    (msg_docs/safety.md) also fixes its handover (ns), the one its safety check assumed."""

    waypoints: np.ndarray
    times: np.ndarray | None
    handover_ns: int | None = None


@dataclass(frozen=True)
class StartChoice:
    """Where a request's plan starts: the scenario, wheel angles (2,), the stamp for a
    handover (ns, also the deadline) or None (stamped at publish), and a label."""

    scenario: Scenario
    wheel_angles: np.ndarray
    handover_ns: int | None
    kind: str


class ProgressProblem(PlanningProblem):
    """The planning problem, remembering the figures of each batch's best individual."""

    best_figures: tuple[float, float] = (math.nan, math.nan)

    def evaluate(self, x: np.ndarray) -> ProblemEvaluation:
        figures = super().evaluate(x)
        cost = np.where(figures.valid, figures.cost, np.inf)
        if np.isfinite(cost).any():
            k = int(np.argmin(cost))
            self.best_figures = (
                float(figures.total_torque[k]),
                float(figures.manipulability_sum[k]),
            )
        return figures


class PlannerNode(Node):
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
        self._odom: tuple[Odometry, int] | None = None
        self._state_error_at = -math.inf
        self._joints: tuple[JointState, int] | None = None
        self._timeline = PlanTimeline()
        self._marker_ids: set[tuple[str, int]] = set()
        self._refused: tuple[str, int] = ("", 0)  # last refused obstacle message, time
        self._robot_fresh = False  # the last look at odom + joint_states found them fresh
        self._closed = False  # set once the worker has stopped: nothing is published after

        group = ReentrantCallbackGroup()
        self._arm_pub = self.create_publisher(JointTrajectory, "arm_trajectory", LATCHED)
        self._wheel_pub = self.create_publisher(JointTrajectory, "wheel_trajectory", LATCHED)
        self._base_pub = self.create_publisher(MultiDOFJointTrajectory, "base_trajectory", LATCHED)
        self._path_pub = self.create_publisher(Path, "planned_path", LATCHED)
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
            self._report(STATUS_INPUTS, "ERROR", f"ee_path refused: {exc}", {})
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
                "ERROR",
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
        self._report(STATUS_INPUTS, "OK", f"{what}; {count} obstacle(s)", {"obstacles": count})
        self._publish_markers(self._timeline.last)

    def _on_odom(self, msg: Odometry) -> None:
        with self._lock:
            self._odom = (msg, self._now_ns())
        self._check_robot_state()
        self._robot_heard()

    def _on_joints(self, msg: JointState) -> None:
        with self._lock:
            self._joints = (msg, self._now_ns())
        self._check_robot_state()
        self._robot_heard()

    def _check_robot_state(self) -> None:
        """ERROR (at most once a second) when the latest odom + joint_states cannot be used:
        wrong frame, wrong or missing joint names, non-finite values."""
        with self._lock:
            odom, joints, frame = self._odom, self._joints, self._settings.frame_id
        if odom is None or joints is None:
            return
        reason = None
        if odom[0].header.frame_id != frame:
            reason = f"odom is in frame '{odom[0].header.frame_id}'; expected '{frame}'"
        else:
            try:
                cv.robot_state(odom[0], joints[0])
            except PlanningInputError as exc:
                reason = str(exc)
        now = time.monotonic()
        if reason is None or now - self._state_error_at < STATE_ERROR_PERIOD_S:
            return
        self._state_error_at = now
        message = f"robot state not used (plans start from the start parameters): {reason}"
        self._report(STATUS_ROBOT_STATE, "ERROR", message, {})
        self.get_logger().error(message)

    def _robot_heard(self) -> None:
        """Report once when plans start from the robot's state (again)."""
        with self._lock:
            if self._robot_fresh or self._odom is None or self._joints is None:
                return
            state = self._fresh_robot_state(self._now_ns(), self._settings.state_timeout)
            self._robot_fresh = state is not None
        if state is not None:
            self._report(
                STATUS_INPUTS,
                "OK",
                "robot state heard: plans from rest start from it",
                {"x": float(state[0][0]), "y": float(state[0][1]), "heading": float(state[0][2])},
            )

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
            self._report(
                STATUS_PLANNING,
                "WARN",
                f"request {dropped.id} superseded by request {request.id} before it started",
                {"request": dropped.id, "by": request.id},
            )
        self.get_logger().info(f"request {request.id} ({source}) queued")
        return request

    # -- planning (worker thread) -------------------------------------------------------------
    def _plan_request(self, request: Request, should_stop) -> None:
        with self._lock:
            settings = self._settings
            obstacles = self._obstacles.polygons()
            path = request.payload or self._last_path
        attempts = settings.handover_retries + 1
        for attempt in range(attempts):
            delay = settings.handover_delay * 2**attempt  # each retry looks further ahead
            try:
                start = self._choose_start(path, settings, obstacles, delay)
                problem = ProgressProblem(start.scenario)
            except PlanningInputError as exc:
                self._fail(request, str(exc))
                return
            # a handover plan must be out start_lead before it starts, as a plan from rest
            deadline = None
            if start.handover_ns is not None:
                deadline = start.handover_ns - int(settings.start_lead * NS)
            progress = self._progress_reporter(request, problem)

            def stop(deadline: int | None = deadline) -> bool:
                return should_stop() or (deadline is not None and self._now_ns() > deadline)

            result = plan_scenario(
                start.scenario, on_generation=progress, should_stop=stop, problem=problem
            )
            if should_stop():
                self._stopped(request)
                return
            late = deadline is not None and self._now_ns() > deadline
            if result.plan is None and not late:
                self._fail(request, result.message)
                return
            if late:
                self._report(
                    STATUS_PLANNING,
                    "WARN",
                    f"request {request.id}: planning took {result.wall_time_s:.2f} s, too long for "
                    f"a handover {delay:g} s ahead (start_lead {settings.start_lead:g} s); "
                    + ("retrying with a later handover" if attempt + 1 < attempts else "giving up"),
                    {"request": request.id, "attempt": attempt + 1},
                )
                continue
            self._publish(request, start, result, settings)
            return
        self._fail(request, f"no plan ready before the handover in {attempts} attempt(s)")

    def _warm_up(self) -> None:
        """Compile or load the core's kernels before the first request needs them."""
        started = time.perf_counter()
        kernels.warm_up()
        self.get_logger().info(f"planning kernels ready in {time.perf_counter() - started:.2f} s")

    def _choose_start(
        self,
        path: PathRequest,
        settings: PlannerSettings,
        obstacles: tuple[np.ndarray, ...],
        handover_delay: float,
    ) -> StartChoice:
        template = settings.template.with_changes(obstacles=obstacles)
        now = self._now_ns()
        with self._lock:
            busy = self._timeline.busy(now)
            if busy:
                handover = now + int(handover_delay * NS)
                if path.handover_ns is not None:  # a detour: the handover it was checked for
                    handover = path.handover_ns
                q, qd, wheels = self._timeline.state(handover)
                qdd = self._timeline.acceleration(handover)
            robot = None if busy else self._fresh_robot_state(now, settings.state_timeout)
        if busy:
            scenario = scenario_from_state(template, q, path.waypoints, path.times, qd=qd, qdd=qdd)
            return StartChoice(scenario, wheels, handover, "handover")
        if robot is not None:
            q, wheels = robot
            if template.goal_heading is not None:  # the turn to the goal is the short one
                q[2] += 2 * math.pi * round((template.goal_heading - q[2]) / (2 * math.pi))
            scenario = scenario_from_state(template, q, path.waypoints, path.times)
            return StartChoice(scenario, wheels, None, "robot state")
        with self._lock:
            stale, self._robot_fresh = self._robot_fresh, False
        if stale:
            self._report(
                STATUS_INPUTS,
                "WARN",
                f"robot state older than state_timeout ({settings.state_timeout} s): planning "
                "from the start parameters",
                {},
            )
        scenario = template.with_changes(waypoints=path.waypoints, times=path.times)
        return StartChoice(scenario, np.zeros(2), None, "start parameters")

    def _fresh_robot_state(self, now: int, timeout: float) -> tuple[np.ndarray, np.ndarray] | None:
        if self._odom is None or self._joints is None:
            return None
        (odom, odom_ns), (joints, joints_ns) = self._odom, self._joints
        if min(odom_ns, joints_ns) < now - timeout * NS:
            return None
        if odom.header.frame_id != self._settings.frame_id:
            self.get_logger().warn(
                f"odom is in frame '{odom.header.frame_id}', not '{self._settings.frame_id}': "
                "not used",
                throttle_duration_sec=10.0,
            )
            return None
        try:
            return cv.robot_state(odom, joints)
        except PlanningInputError as exc:
            self.get_logger().warn(f"robot state not used: {exc}", throttle_duration_sec=10.0)
            return None

    def _progress_reporter(self, request: Request, problem: ProgressProblem):
        last = [-math.inf]

        def report(record: GenerationRecord) -> None:
            now = time.monotonic()
            if now - last[0] < PROGRESS_PERIOD_S:
                return
            last[0] = now
            torque, manipulability = problem.best_figures
            self._report(
                STATUS_PLANNING,
                "OK",
                f"request {request.id}: generation {record.generation}",
                {
                    "request": request.id,
                    "generation": record.generation,
                    "best_cost": record.best_cost,
                    "mean_cost": record.mean_cost,
                    "best_so_far": record.best_so_far,
                    "total_torque": torque,
                    "manipulability_sum": manipulability,
                    "valid": record.valid_count,
                    "evaluations": record.evaluations,
                    "elapsed_s": record.elapsed_s,
                },
            )

        return report

    def _publish(
        self, request: Request, start: StartChoice, result: PlanResult, settings: PlannerSettings
    ) -> None:
        plan = result.plan
        assert plan is not None
        robot, frame = start.scenario.robot, settings.frame_id
        wheel_motion = cv.wheel_motion(plan, robot, start.wheel_angles)
        messages = (  # built first, stamped just before publishing
            (self._base_pub, cv.base_trajectory_msg(plan, 0, frame)),
            (self._path_pub, cv.planned_path_msg(plan, 0, frame)),
            (self._arm_pub, cv.arm_trajectory_msg(plan, 0, frame)),
            (self._wheel_pub, cv.wheel_trajectory_msg(plan, robot, 0, frame, start.wheel_angles)),
        )
        with self._worker.lock:
            if not self._worker.is_current(request.id):
                self._stopped(request)
                return
            stamp = start.handover_ns
            if stamp is None:
                stamp = self._now_ns() + int(settings.start_lead * NS)
            record = PublishedPlan(stamp, plan, *wheel_motion)
            if not self._safety_admits(request, record):
                return
            with self._lock:
                self._timeline.add(record)
            for publisher, msg in messages:
                cv.restamp(msg, stamp)
                publisher.publish(msg)
        self._publish_markers(record)
        metrics = plan.metrics
        name = cv.stamp_text(stamp)
        self._report(
            STATUS_PLANNING,
            "OK",
            f"request {request.id}: plan {name} published ({start.kind})",
            {
                "request": request.id,
                "source": request.source,
                "plan": name,
                "start": start.kind,
                "starts_in_s": (stamp - self._now_ns()) / NS,
                "duration_s": plan.duration,
                "total_torque": float(metrics["total_torque"]),
                "manipulability_sum": float(metrics["manipulability_sum"]),
                "cost": float(metrics["cost"]),
                "generations": len(result.optimizer.history),
                "evaluations": result.optimizer.evaluations,
                "wall_time_s": result.wall_time_s,
                "obstacles": len(start.scenario.obstacles),
                "via_points": start.scenario.via_points,
                **cv.history_values(result.optimizer.history),
            },
        )
        self.get_logger().info(
            f"request {request.id}: plan {name} ({start.kind}), total torque "
            f"{metrics['total_torque']:.1f}, manipulability {metrics['manipulability_sum']:.3f}, "
            f"{result.wall_time_s:.2f} s"
        )

    def _fail(self, request: Request, reason: str) -> None:
        self._report(
            STATUS_PLANNING,
            "ERROR",
            f"request {request.id} failed: {reason}",
            {"request": request.id, "source": request.source},
        )
        self._replan_failed(request, reason)

    def _stopped(self, request: Request) -> None:
        reason = self._worker.stop_reason(request.id)
        self._report(
            STATUS_PLANNING,
            "WARN",
            f"request {request.id} {reason}",
            {"request": request.id, "source": request.source},
        )

    def _on_worker_error(self, request: Request, exc: BaseException) -> None:
        self.get_logger().error(f"request {request.id}: internal error {exc!r}")
        self._fail(request, f"internal error {exc!r}")

    # -- outputs ---------------------------------------------------------------------------
    def _heartbeat(self) -> None:
        """The node's state once a second: request being planned, robot state, obstacles."""
        now = self._now_ns()
        with self._lock:
            heard = self._odom is not None and self._joints is not None
            fresh = heard and self._fresh_robot_state(now, self._settings.state_timeout) is not None
            pose = cv.odometry_pose(self._odom[0]) if heard else None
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
        publish_status(self._diag_pub, now, name, "OK", message, values, self._fqn)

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

    def _report(self, status: sn.StatusName, level: str, message: str, values: dict) -> None:
        if self._closed:  # (no lock: callbacks must not queue behind each other's publish)
            return
        name = status.full_name(self._fqn)
        publish_status(self._diag_pub, self._now_ns(), name, level, message, values, self._fqn)
        if level == "OK" and status == STATUS_PLANNING and ": generation" in message:
            return  # progress goes to /diagnostics only
        log_line(self.get_logger(), level, message)

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _guard(self, callback):
        return guarded(callback, self.get_logger())

    # -- safety (msg_docs/safety.md; decisions in nodes/safety.py) ----------------------------
    def _monitor(self) -> SafetyMonitor:
        settings = self._settings
        values = safety_settings(
            self._safety_values, settings.template.output_dt, settings.start_lead
        )
        return SafetyMonitor(settings.template.robot, values)

    def _watch_obstacles(self, may_replan: bool) -> None:
        """An obstacle change: check the rest of the running plan, detour or stop."""
        now = self._now_ns()
        monitor = self._monitor()
        with self._lock:
            obstacles = ObstacleSet(self._obstacles.polygons())
            handover = now + int(self._settings.handover_delay * NS) if may_replan else None
            verdict = monitor.on_obstacles(self._timeline, obstacles, now, handover)
        planning = self._worker.running is not None
        if verdict.action is Action.DETOUR:
            with self._lock:  # the detour carries the end effector along the rest of its path
                rest = PathRequest(*monitor.rest_of_path(self._timeline, handover), handover)
            with self._worker.lock:  # pending before the detour can be published
                request = self._submit("obstacles", rest)
                with self._lock:
                    self._detour = (request.id, verdict)
        elif verdict.action in (Action.STOP, Action.EMERGENCY_STOP):
            self._publish_verdict_stop(verdict, now)
            return
        elif may_replan and planning:
            self._submit("obstacles", None)  # the plan being made must see the change
        self._report_verdict(verdict, now)

    def _safety_admits(self, request: Request, record: PublishedPlan) -> bool:
        """Called under the worker lock before a plan is published: while a detour is
        pending, a plan is published only if it takes over in time, collision-free."""
        with self._lock:
            pending = self._detour
            if pending is None:
                return True
            obstacles = ObstacleSet(self._obstacles.polygons())
        monitor = self._monitor()
        deadline = pending[1].detour_deadline_ns
        if monitor.on_detour_published(record, obstacles, deadline):
            with self._lock:
                self._detour = None
            verdict = Verdict(
                Action.DETOUR,
                "OK",
                f"detour: plan {cv.stamp_text(record.stamp_ns)} (request {request.id}) takes "
                "over, collision-free (swept)",
            )
            self._report_verdict(verdict, self._now_ns())
            return True
        self._stop_now("the new plan is late or meets an obstacle (swept)")
        return False

    def _safety_tick(self) -> None:
        """Publish the stop plan when a pending detour has not taken over by its deadline."""
        now = self._now_ns()
        with self._lock:
            pending = self._detour
        if pending is None or now < pending[1].detour_deadline_ns:
            return
        self._stop_now("no collision-free detour took over in time")

    def _stop_now(self, why: str) -> None:
        now = self._now_ns()
        with self._lock:
            obstacles = ObstacleSet(self._obstacles.polygons())
            self._detour = None
            if not self._timeline.busy(now):
                return
            contact = self._monitor().contact(self._timeline, obstacles, now)
            verdict = self._monitor().stop_before(self._timeline, obstacles, now, contact, why)
        self._publish_verdict_stop(verdict, now)

    def _replan_failed(self, request: Request, reason: str) -> None:
        now = self._now_ns()
        with self._lock:
            obstacles = ObstacleSet(self._obstacles.polygons())
            self._detour = None
            verdict = self._monitor().on_replan_failed(self._timeline, obstacles, now, reason)
        if verdict.action is Action.IDLE:
            return
        if verdict.action in (Action.STOP, Action.EMERGENCY_STOP):
            self._publish_verdict_stop(verdict, now)
            return
        self._report_verdict(verdict, now)

    def _on_stop(self, _request: Trigger.Request, response: Trigger.Response):
        now = self._now_ns()
        cancelled = self._worker.cancel()
        with self._lock:
            self._detour = None
            busy = self._timeline.busy(now)
            stop = None
            if busy:
                stamp = now + int(self._monitor().settings.stop_lead * NS)
                stop = self._monitor().stop_at(self._timeline, stamp)
        if stop is None:
            response.success = True
            response.message = "nothing to stop: no plan is running (the robot is at rest)"
            if cancelled:
                response.message += f"; cancelled request {', '.join(map(str, cancelled))}"
            return response
        def later(time_ns: int, lead_s: float) -> StopRecord:
            with self._lock:
                return self._monitor().stop_at(self._timeline, time_ns + int(lead_s * NS))

        stop = self._publish_stop(stop, "stop", later)
        x, y, heading = (float(v) for v in stop.rest_pose[:3])
        response.success = True
        response.message = (
            f"stop plan {cv.stamp_text(stop.stamp_ns)} published: at rest in "
            f"{(stop.rest_ns - now) / NS:.3f} s (at {cv.stamp_text(stop.rest_ns)}) at "
            f"x={x:.3f} y={y:.3f} heading={heading:.4f}"
        )
        verdict = Verdict(Action.STOP, "WARN", f"stop: requested by ~/stop; {response.message}")
        self._report_verdict(verdict, now, stop)
        return response

    def _publish_verdict_stop(self, verdict: Verdict, decided_ns: int) -> None:
        """Publish a STOP or EMERGENCY_STOP verdict's stop and report the verdict; one that
        could not be out in time is decided again (it may need to stop at once)."""
        final = [verdict]

        def again(time_ns: int, lead_s: float) -> StopRecord:
            monitor = self._monitor()
            with self._lock:
                obstacles = ObstacleSet(self._obstacles.polygons())
                contact = monitor.contact(self._timeline, obstacles, time_ns)
                final[0] = monitor.stop_before(
                    self._timeline, obstacles, time_ns, contact, verdict.why, lead_s
                )
            return final[0].stop

        stop = self._publish_stop(verdict.stop, verdict.action.value, again)
        self._report_verdict(final[0], decided_ns, stop)

    def _publish_stop(
        self, stop: StopRecord | None, kind: str, again: Callable[[int, float], StopRecord]
    ) -> StopRecord | None:
        """Publish a stop plan (it replaces every plan stamped at or after it) and announce
        its stamp on ``stop_plans``; the worker's requests are cancelled first. A stop that
        cannot be out STOP_DELIVERY_S before its stamp is replaced by ``again(now, lead)``
        with twice the lead. Returns the stop published."""
        if stop is None:
            return None
        frame = self._settings.frame_id
        lead = self._monitor().settings.stop_lead
        for attempt in range(STOP_ATTEMPTS):
            messages, record = self._stop_messages(stop)
            with self._worker.lock:
                now = self._now_ns()
                late = now + int(STOP_DELIVERY_S * NS) > stop.stamp_ns
                if late and attempt + 1 < STOP_ATTEMPTS:
                    lead *= 2.0
                    stop = again(now, lead)
                    continue
                self._worker.cancel()
                with self._lock:
                    self._detour = None
                    self._timeline.add(record)
                self._stop_pub.publish(Header(stamp=cv.time_msg(stop.stamp_ns), frame_id=frame))
                for publisher, msg in messages:
                    publisher.publish(msg)
                break
        self._publish_markers(record)
        self.get_logger().info(f"{kind}: stop plan {cv.stamp_text(stop.stamp_ns)} published")
        return stop

    def _stop_messages(self, stop: StopRecord) -> tuple[tuple, PublishedPlan]:
        """The four messages of a stop plan and its timeline record."""
        robot, frame = self._settings.template.robot, self._settings.frame_id
        wheel_motion = cv.wheel_motion(stop.plan, robot, stop.wheel_angles)
        messages = (
            (self._base_pub, cv.base_trajectory_msg(stop.plan, stop.stamp_ns, frame)),
            (self._path_pub, cv.planned_path_msg(stop.plan, stop.stamp_ns, frame)),
            (self._arm_pub, cv.arm_trajectory_msg(stop.plan, stop.stamp_ns, frame)),
            (
                self._wheel_pub,
                cv.wheel_trajectory_msg(stop.plan, robot, stop.stamp_ns, frame, stop.wheel_angles),
            ),
        )
        return messages, PublishedPlan(stop.stamp_ns, stop.plan, *wheel_motion)

    def _report_verdict(self, verdict: Verdict, now: int, stop: StopRecord | None = None) -> None:
        stop = stop or verdict.stop
        values = {"action": verdict.action.value}
        if verdict.contact_ns is not None:
            values["contact_in_s"] = (verdict.contact_ns - now) / NS
        if stop is not None:
            values.update(stop.values())
            values["stop_plan"] = cv.stamp_text(stop.stamp_ns)
        self._report(STATUS_SAFETY, verdict.level, verdict.reason, values)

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
