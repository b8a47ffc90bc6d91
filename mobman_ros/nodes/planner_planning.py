"""The planner node's planning half, run by its worker thread: where a request's plan
starts (nodes/start_choice.py), the GA with progress reports, the handover deadline and
its retries, and publishing the plan (msg_docs/planner_node.md, "Where a plan starts").

:class:`PlannerPlanning` is a mixin of :class:`~mobman_ros.nodes.planner_node.PlannerNode`
and uses its state: ``_settings``, ``_lock``, ``_obstacles``, ``_last_path``,
``_timeline``, ``_worker``, ``_robot_fresh``, ``_plans`` (PlanPublisher), and its
``_report``, ``_fresh_robot_state``, ``_safety_admits``, ``_replan_failed``,
``_publish_markers`` and ``_now_ns``.
"""

from __future__ import annotations

import time

import numpy as np

from mobman_ros.core import kernels, threads
from mobman_ros.core.errors import PlanningInputError
from mobman_ros.core.failures import FailureKind
from mobman_ros.core.planner import RETRIES, PlanResult, plan_scenario
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.parameters import PlannerSettings
from mobman_ros.nodes.progress import ProgressProblem, progress_reporter, published_record
from mobman_ros.nodes.start_choice import (
    START_PARAMETERS,
    PathRequest,
    StartChoice,
    choose_start,
    handover_delays,
)
from mobman_ros.nodes.timeline import NS, PublishedPlan
from mobman_ros.nodes.worker import Request
from mobman_ros.protocol import names as sn
from mobman_ros.protocol.levels import Level
from mobman_ros.protocol.records import Record, RequestFailed, RequestStopped

STATUS_PLANNING = sn.PLANNER_PLANNING
STATUS_INPUTS = sn.PLANNER_INPUTS


class PlannerPlanning:
    """Worker-thread callbacks of the planner node (see the module docstring)."""

    def _plan_request(self, request: Request, should_stop) -> None:
        with self._lock:
            settings = self._settings
            obstacles = self._obstacles.polygons()
            path = request.payload or self._last_path
        delays = handover_delays(settings.handover_delay, settings.handover_retries)
        attempts = len(delays)
        last = ""  # what the last attempt's search said, when it said more than "cancelled"
        for attempt, delay in enumerate(delays):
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
            progress = progress_reporter(request.id, problem, self._report_planning)

            def stop(deadline: int | None = deadline) -> bool:
                return should_stop() or (deadline is not None and self._now_ns() > deadline)

            with threads.using(settings.planning_threads):
                used_threads = threads.usable_threads()
                result = plan_scenario(
                    start.scenario,
                    on_generation=progress,
                    should_stop=stop,
                    problem=problem,
                    retries=RETRIES if settings.search_retries else (),
                )
            if should_stop():
                self._stopped(request)
                return
            late = deadline is not None and self._now_ns() > deadline
            # a search the deadline cut short is tried again with a later handover; one that
            # ran its course without a plan is the answer
            cut = result.failure is not None and result.failure.kind is FailureKind.CANCELLED
            last = "" if result.message == "cancelled" else f": {result.message}"
            if result.plan is None and not (late and cut):
                self._fail(request, result.message)
                return
            if late:
                self._report(
                    STATUS_PLANNING,
                    Level.WARN,
                    f"request {request.id}: planning took {result.wall_time_s:.2f} s, too long for "
                    f"a handover {delay:g} s ahead (start_lead {settings.start_lead:g} s); "
                    + ("retrying with a later handover" if attempt + 1 < attempts else "giving up"),
                    {"request": request.id, "attempt": attempt + 1},
                )
                continue
            self._publish(request, start, result, settings, used_threads)
            return
        self._fail(request, f"no plan ready before the handover in {attempts} attempt(s){last}")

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
            robot = None if self._timeline.busy(now) else self._fresh_robot_state(now)
            start = choose_start(template, path, self._timeline, robot, now, handover_delay)
            stale = start.kind == START_PARAMETERS and self._robot_fresh
            if start.kind == START_PARAMETERS:
                self._robot_fresh = False
        if stale:
            self._report(
                STATUS_INPUTS,
                Level.WARN,
                f"robot state older than state_timeout ({settings.state_timeout} s): planning "
                "from the start parameters",
                {},
            )
        return start

    def _publish(
        self,
        request: Request,
        start: StartChoice,
        result: PlanResult,
        settings: PlannerSettings,
        used_threads: int,
    ) -> None:
        """Publish the plan (if its request is still the latest and the safety admits it)
        and report it; ``used_threads``: those its search's evaluations used."""
        plan = result.plan
        assert plan is not None
        robot, frame = start.scenario.robot, settings.frame_id
        messages, wheel_motion = self._plans.build(plan, robot, frame, start.wheel_angles, 0)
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
            self._plans.publish(messages, stamp)
        self._publish_markers(record)
        metrics = plan.metrics
        name = cv.stamp_text(stamp)
        scenario = start.scenario
        starts_in_s = (stamp - self._now_ns()) / NS
        self._report_planning(
            published_record(
                request,
                name,
                start.kind,
                starts_in_s,
                result,
                len(scenario.obstacles),
                scenario.via_points,
                used_threads,
            )
        )
        self.get_logger().info(
            f"request {request.id}: plan {name} ({start.kind}), total torque "
            f"{metrics['total_torque']:.1f}, manipulability {metrics['manipulability_sum']:.3f}, "
            f"{result.wall_time_s:.2f} s on {used_threads} thread(s)"
        )

    def _fail(self, request: Request, reason: str) -> None:
        self._report_planning(RequestFailed(request.id, request.source, reason))
        self._replan_failed(request, reason)

    def _stopped(self, request: Request) -> None:
        reason = self._worker.stop_reason(request.id)
        self._report_planning(RequestStopped(request.id, request.source, reason))

    def _report_planning(self, record: Record) -> None:
        """One ``planning`` status: the record's level, message and values."""
        self._report(STATUS_PLANNING, record.LEVEL, record.message, record.to_values())

    def _on_worker_error(self, request: Request, exc: BaseException) -> None:
        self.get_logger().error(f"request {request.id}: internal error {exc!r}")
        self._fail(request, f"internal error {exc!r}")
