"""The planner node's safety half (msg_docs/safety.md): obstacle changes against the running
plan, pending detours, stop plans and ``~/stop``. The decisions are
:class:`~mobman_ros.nodes.safety.SafetyMonitor`'s (ROS-free); this mixin wires them to the
node's timeline, worker, publishers and diagnostics.

:class:`PlannerSafety` is a mixin of :class:`~mobman_ros.nodes.planner_node.PlannerNode`
and uses its state: ``_settings``, ``_safety_values``, ``_lock``, ``_obstacles``,
``_timeline``, ``_worker``, ``_detour``, ``_plans`` (PlanPublisher), ``_stop_pub``, and its
``_submit``, ``_report``, ``_publish_markers`` and ``_now_ns``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from std_msgs.msg import Header
from std_srvs.srv import Trigger

from mobman_ros.core.geometry import ObstacleSet
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.safety import Action, SafetyMonitor, StopRecord, Verdict
from mobman_ros.nodes.safety_parameters import safety_settings
from mobman_ros.nodes.start_choice import PathRequest
from mobman_ros.nodes.timeline import NS, PublishedPlan
from mobman_ros.nodes.worker import Request
from mobman_ros.protocol import names as sn
from mobman_ros.protocol.levels import Level

SAFETY_PERIOD_S = 0.02  # how often a pending detour's deadline is checked
# A stop plan must be out this long before its stamp, else it is made again with twice the
# lead (the machine is slow now), at most STOP_ATTEMPTS times; the last one goes out anyway.
STOP_DELIVERY_S = 0.005
STOP_ATTEMPTS = 4


class PlannerSafety:
    """Safety callbacks of the planner node (see the module docstring)."""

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
            # the fallback stop goes to the robot now: if no detour replaces it in time, the
            # robot stops by itself, whatever the planner's threads are doing by then
            fallback = self._publish_stop(
                verdict.stop, "detour fallback", self._stop_later, cancel=False
            )
            verdict = replace(verdict, stop=fallback)  # the one on the robot, if made again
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
                Level.OK,
                f"detour: plan {cv.stamp_text(record.stamp_ns)} (request {request.id}) takes "
                "over, collision-free (swept)",
            )
            self._report_verdict(verdict, self._now_ns())
            return True
        self._fallback_runs("the new plan is late or meets an obstacle (swept)")
        return False

    def _safety_tick(self) -> None:
        """When a pending detour has not taken over by its deadline: its fallback stop (on
        the robot since the decision) runs; the detour request is cancelled."""
        now = self._now_ns()
        with self._lock:
            pending = self._detour
        if pending is None or now < pending[1].detour_deadline_ns:
            return
        self._fallback_runs("no collision-free detour took over in time")

    def _fallback_runs(self, why: str) -> None:
        """A pending detour failed: cancel its request and report the fallback stop."""
        with self._lock:
            pending, self._detour = self._detour, None
        if pending is None:
            return
        self._worker.cancel()
        stop = pending[1].stop
        verdict = Verdict(
            Action.STOP,
            Level.WARN,
            f"stop: {why}; the stop plan {cv.stamp_text(stop.stamp_ns)} queued with the "
            f"detour decision runs: at rest at {cv.stamp_text(stop.rest_ns)}",
            pending[1].contact_ns,
            stop,
            why=why,
        )
        self._report_verdict(verdict, self._now_ns())

    def _stop_later(self, time_ns: int, lead_s: float) -> StopRecord:
        with self._lock:
            return self._monitor().stop_at(self._timeline, time_ns + int(lead_s * NS))

    def _replan_failed(self, request: Request, reason: str) -> None:
        with self._lock:
            pending = self._detour
        if pending is not None and pending[0] == request.id:  # the fallback stop is queued
            self._fallback_runs(f"the detour could not be planned ({reason})")
            return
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

        stop = self._publish_stop(stop, "stop", self._stop_later)
        x, y, heading = (float(v) for v in stop.rest_pose[:3])
        response.success = True
        response.message = (
            f"stop plan {cv.stamp_text(stop.stamp_ns)} published: at rest in "
            f"{(stop.rest_ns - now) / NS:.3f} s (at {cv.stamp_text(stop.rest_ns)}) at "
            f"x={x:.3f} y={y:.3f} heading={heading:.4f}"
        )
        verdict = Verdict(Action.STOP, Level.WARN, f"stop: requested by ~/stop; {response.message}")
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
        self,
        stop: StopRecord | None,
        kind: str,
        again: Callable[[int, float], StopRecord],
        cancel: bool = True,
    ) -> StopRecord | None:
        """Publish a stop plan (it replaces every plan stamped at or after it) and announce
        its stamp on ``stop_plans``; the worker's requests are cancelled first (unless
        ``cancel`` is False: a detour's fallback). A stop that cannot be out STOP_DELIVERY_S
        before its stamp is replaced by ``again(now, lead)`` with twice the lead. Returns the
        stop published."""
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
                if cancel:
                    self._worker.cancel()
                with self._lock:
                    self._detour = None
                    self._timeline.add(record)
                self._stop_pub.publish(Header(stamp=cv.time_msg(stop.stamp_ns), frame_id=frame))
                self._plans.publish(messages, stop.stamp_ns)
                break
        self._publish_markers(record)
        self.get_logger().info(f"{kind}: stop plan {cv.stamp_text(stop.stamp_ns)} published")
        return stop

    def _stop_messages(self, stop: StopRecord) -> tuple[tuple, PublishedPlan]:
        """The four messages of a stop plan and its timeline record."""
        robot, frame = self._settings.template.robot, self._settings.frame_id
        messages, wheel_motion = self._plans.build(
            stop.plan, robot, frame, stop.wheel_angles, stop.stamp_ns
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
        self._report(sn.PLANNER_SAFETY, verdict.level, verdict.reason, values)
