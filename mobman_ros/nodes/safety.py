"""Safe execution: what the planner does when obstacles change or a replan fails in motion.

ROS-free (msg_docs/safety.md is the contract; the planner node only wires this in). A
:class:`SafetyMonitor` looks at the planner's :class:`~mobman_ros.nodes.timeline.PlanTimeline`
(what the robot executes when) and an obstacle set, and returns one :class:`Verdict`:

- the rest of the running plans, swept between samples (:mod:`mobman_ros.core.sweep`,
  footprint grown by ``margin``), is clear -> ``KEEP_GOING``;
- it touches an obstacle, and a stop starting at the detour's handover time would still come
  to rest clear of it -> ``DETOUR`` (plan from the handover state; if no collision-free plan
  has taken over ``start_lead`` before the handover, the stop plan is published then:
  ``detour_deadline_ns``);
- otherwise, a stop starting now rests clear of it -> ``STOP`` (the stop plan, WARN);
- otherwise -> ``EMERGENCY_STOP``: the fastest stop (full torque bounds) starting now, ERROR.

Stops are :func:`mobman_ros.core.stopping.stop_plan` of the plan the robot follows at the
stop time; a robot not moving then gets a hold plan at its pose.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from mobman_ros.core.geometry import ObstacleSet
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.stopping import hold_plan, stop_plan
from mobman_ros.core.sweep import swept_collisions
from mobman_ros.core.trajectories import interpolate_quintic
from mobman_ros.nodes.timeline import NS, PlanTimeline, PublishedPlan
from mobman_ros.protocol.levels import Level

# Waypoints of a detour's path (the rest of the running plan's end-effector path).
DETOUR_WAYPOINTS = 20


class Action(enum.Enum):
    """What the planner does about the running plan."""

    KEEP_GOING = "keep going"
    DETOUR = "detour"
    STOP = "stop"
    EMERGENCY_STOP = "emergency stop"
    IDLE = "idle"


@dataclass(frozen=True)
class SafetySettings:
    """margin: footprint growth of the swept checks, m; stop_lead: a stop starts this long
    after it is decided, s (delivery); torque_fraction: share of the torque bounds a stop may
    use (the emergency stop uses all of them); output_dt: stop plan sample spacing, s
    (finer for short stops); start_lead: a detour must be published this long before its
    handover, s."""

    margin: float = 0.05
    stop_lead: float = 0.1
    torque_fraction: float = 0.9
    output_dt: float = 0.05
    start_lead: float = 0.2


@dataclass(frozen=True)
class StopRecord:
    """A stop ready to publish: plan, stamp (ns), wheel angles (2,) at its start, when (ns)
    and where (q (6,)) the robot rests, the torque share it uses (peak on its grid) and the
    share it may use."""

    plan: object  # mobman_ros.core.plan.Plan
    stamp_ns: int
    wheel_angles: np.ndarray
    rest_ns: int
    rest_pose: np.ndarray
    peak_torque_ratio: float
    torque_fraction: float = 1.0

    def values(self) -> dict:
        x, y, heading = (float(v) for v in self.rest_pose[:3])
        return {
            "stop_stamp_ns": self.stamp_ns,
            "rest_in_s": (self.rest_ns - self.stamp_ns) / NS + 0.0,
            "rest_x": x,
            "rest_y": y,
            "rest_heading": heading,
            "peak_torque_ratio": self.peak_torque_ratio,
        }


@dataclass(frozen=True)
class Verdict:
    """One decision: action, diagnostic level and reason; ``contact_ns`` the first swept
    contact of the running plans (None: clear); ``stop`` the stop to publish (STOP,
    EMERGENCY_STOP; for DETOUR the fallback stop, queued at once 1 ns after the handover),
    ``detour_deadline_ns`` by when a detour must be out to replace it (DETOUR)."""

    action: Action
    level: Level
    reason: str
    contact_ns: int | None = None
    stop: StopRecord | None = None
    detour_deadline_ns: int | None = None
    why: str = ""  # for a stop: the cause, to decide again with (SafetyMonitor.stop_before)


class SafetyMonitor:
    """Decisions over a timeline for one robot (see the module docstring)."""

    def __init__(self, robot: RobotParams, settings: SafetySettings) -> None:
        self.robot = robot
        self.settings = settings

    # -- checks --------------------------------------------------------------------------
    def contact(self, timeline: PlanTimeline, obstacles: ObstacleSet, now_ns: int) -> int | None:
        """ROS time (ns) of the first swept contact of what the robot executes from
        ``now_ns`` on, or None when it is clear (or nothing runs)."""
        for record, start, end in timeline.schedule(now_ns):
            hit = self.plan_contact(record, obstacles, start, end)
            if hit is not None:
                return hit
        return None

    def plan_contact(
        self, record: PublishedPlan, obstacles: ObstacleSet, from_ns: int, to_ns: int | None = None
    ) -> int | None:
        """First swept contact (ns) of ``record`` between ``from_ns`` and ``to_ns`` (default
        its end), or None."""
        if len(obstacles) == 0:
            return None
        plan = record.plan
        lo = max(0.0, (from_ns - record.stamp_ns) / NS)
        hi = plan.duration if to_ns is None else min(plan.duration, (to_ns - record.stamp_ns) / NS)
        if hi < lo:
            return None
        r = self.robot
        if hi - lo < 1e-9:  # one pose: its footprint
            q, _, _ = interpolate_quintic(plan.t, plan.q, plan.qd, plan.qdd, np.array([lo]))
            hit_now = obstacles.collides(
                q[0, :2], q[0, 2], r.platform_length, r.platform_width, self.settings.margin
            )
            return record.stamp_ns + int(round(lo * NS)) if bool(hit_now) else None
        inside = (plan.t > lo) & (plan.t < hi)
        t = np.concatenate(([lo], plan.t[inside], [hi]))
        q, qd, qdd = interpolate_quintic(plan.t, plan.q, plan.qd, plan.qdd, t)
        hit = swept_collisions(
            obstacles, t, q, qd, qdd, r.platform_length, r.platform_width, self.settings.margin
        ).first_contact()
        return None if hit is None else record.stamp_ns + int(round(hit * NS))

    def stop_contact(self, stop: StopRecord, obstacles: ObstacleSet) -> int | None:
        """First swept contact (ns) of a stop plan, or None."""
        record = PublishedPlan(stop.stamp_ns, stop.plan, *(np.zeros((2, 2)),) * 3)
        return self.plan_contact(record, obstacles, stop.stamp_ns)

    # -- stops ---------------------------------------------------------------------------
    def stop_at(
        self, timeline: PlanTimeline, time_ns: int, torque_fraction: float | None = None
    ) -> StopRecord:
        """The stop starting at ROS time ``time_ns`` of the plan the robot follows then (a
        hold at its pose when it is not moving). LookupError when nothing was published."""
        record = timeline.active(time_ns)
        if record is None:
            raise LookupError("no plan has been published: nothing to stop")
        fraction = self.settings.torque_fraction if torque_fraction is None else torque_fraction
        elapsed = (time_ns - record.stamp_ns) / NS
        q, _, wheels = record.state(time_ns)
        if elapsed <= 0.0 or elapsed >= record.plan.duration:
            plan = hold_plan(self.robot, q, self.settings.output_dt)
            return StopRecord(plan, time_ns, wheels, time_ns, q, 0.0, fraction)
        stop = stop_plan(record.plan, self.robot, elapsed, self.settings.output_dt, fraction)
        return StopRecord(
            stop.plan,
            time_ns,
            wheels,
            time_ns + int(round(stop.duration * NS)),
            stop.rest_pose,
            stop.peak_torque_ratio,
            fraction,
        )

    def rest_of_path(
        self, timeline: PlanTimeline, handover_ns: int, points: int = DETOUR_WAYPOINTS
    ) -> tuple[np.ndarray, np.ndarray]:
        """What a detour plans: the end-effector path the running plan still has to follow
        from ``handover_ns`` on, as timed waypoints (K, 3) [m] and times (K,) [s from the
        handover] (its ``ee_ref``, at most ``points`` of them, the last at its end)."""
        record = timeline.active(handover_ns)
        if record is None:
            raise LookupError("no plan has been published")
        plan = record.plan
        start = float(np.clip((handover_ns - record.stamp_ns) / NS, 0.0, plan.duration))
        times = np.linspace(start, plan.duration, max(2, points))
        waypoints = np.stack([np.interp(times, plan.t, plan.ee_ref[:, j]) for j in range(3)], -1)
        return waypoints, times - start

    # -- decisions -----------------------------------------------------------------------
    def on_obstacles(
        self,
        timeline: PlanTimeline,
        obstacles: ObstacleSet,
        now_ns: int,
        handover_ns: int | None,
    ) -> Verdict:
        """The decision for an obstacle change at ``now_ns``; ``handover_ns``: when a detour
        planned now would take over (None: no detour is to be planned)."""
        if not timeline.busy(now_ns):
            return self._at_rest(timeline, obstacles, now_ns)
        contact = self.contact(timeline, obstacles, now_ns)
        if contact is None:
            return Verdict(
                Action.KEEP_GOING,
                Level.OK,
                "keep going: the change does not touch the rest of the running plan "
                f"(swept footprint, margin {self.settings.margin:g} m)",
            )
        ahead = (contact - now_ns) / NS
        deadline = (
            None if handover_ns is None else handover_ns - int(round(self.settings.start_lead * NS))
        )
        if deadline is not None and deadline > now_ns and contact > handover_ns:
            # the fallback: a stop 1 ns after the handover, so that a detour stamped at the
            # handover replaces it ("a later plan drops those stamped at or after it")
            fallback = self.stop_at(timeline, handover_ns + 1)
            if self.stop_contact(fallback, obstacles) is None:
                return Verdict(
                    Action.DETOUR,
                    Level.WARN,
                    f"detour: the running plan meets an obstacle in {ahead:.2f} s; planning a "
                    f"detour from the handover in {(handover_ns - now_ns) / NS:.2f} s (until "
                    "one takes over, a stop plan from the handover is queued on the robot)",
                    contact,
                    stop=fallback,
                    detour_deadline_ns=deadline,
                )
        return self.stop_before(timeline, obstacles, now_ns, contact, "no detour can take over")

    def stop_before(
        self,
        timeline: PlanTimeline,
        obstacles: ObstacleSet,
        now_ns: int,
        contact: int | None,
        why: str,
        lead_s: float | None = None,
    ) -> Verdict:
        """STOP with the first of these stops that rests clear of the obstacles: starting
        ``lead_s`` (default ``stop_lead``) from now within ``torque_fraction`` of the torque
        bounds, then with all of them, then the same two starting a quarter of that from now;
        else EMERGENCY_STOP with the last (the fastest, soonest). ``why`` starts the reason."""
        lead = self.settings.stop_lead if lead_s is None else lead_s
        ahead = "" if contact is None else f" (contact in {(contact - now_ns) / NS:.2f} s)"
        tries = [
            (now_ns + int(round(k * lead * NS)), fraction)
            for k in (1.0, 0.25)
            for fraction in (None, 1.0)
        ]
        for stamp, fraction in tries:
            if contact is not None and contact <= stamp:
                continue  # the robot would be at the obstacle before this stop starts
            stop = self.stop_at(timeline, stamp, fraction)
            if self.stop_contact(stop, obstacles) is None:
                bounds = "" if fraction is None else " with all of the torque bounds"
                return Verdict(
                    Action.STOP,
                    Level.WARN,
                    f"stop{bounds}: {why} before the obstacle{ahead}; at rest in "
                    f"{(stop.rest_ns - now_ns) / NS:.2f} s, clear of it",
                    contact,
                    stop,
                    why=why,
                )
        fastest = self.stop_at(timeline, tries[-1][0], torque_fraction=1.0)
        return Verdict(
            Action.EMERGENCY_STOP,
            Level.ERROR,
            f"emergency stop: {why}, and even the fastest stop cannot avoid the "
            f"obstacle{ahead}; stopping at once, at rest in "
            f"{(fastest.rest_ns - now_ns) / NS:.2f} s",
            contact,
            fastest,
            why=why,
        )

    def on_replan_failed(
        self, timeline: PlanTimeline, obstacles: ObstacleSet, now_ns: int, reason: str
    ) -> Verdict:
        """A replan failed while a plan may run: keep it (WARN) when the rest is clear,
        else stop."""
        if not timeline.busy(now_ns):
            return Verdict(Action.IDLE, Level.OK, "no plan running")
        contact = self.contact(timeline, obstacles, now_ns)
        if contact is None:
            return Verdict(
                Action.KEEP_GOING,
                Level.WARN,
                f"keep going: the replan failed ({reason}); the running plan is collision-free",
            )
        return self.stop_before(timeline, obstacles, now_ns, contact, "the replan failed")

    def on_detour_published(
        self, record: PublishedPlan, obstacles: ObstacleSet, deadline_ns: int
    ) -> bool:
        """Whether a newly published plan may take over: on time and collision-free swept."""
        if record.stamp_ns > deadline_ns + int(round(self.settings.start_lead * NS)):
            return False
        return self.plan_contact(record, obstacles, record.stamp_ns) is None

    def _at_rest(self, timeline: PlanTimeline, obstacles: ObstacleSet, now_ns: int) -> Verdict:
        """No plan runs: obstacles apply to the next plan; one on the robot is an ERROR."""
        record = timeline.last
        if record is not None:
            q, _, _ = record.state(now_ns)
            r = self.robot
            on_robot = obstacles.collides(
                q[:2], q[2], r.platform_length, r.platform_width, self.settings.margin
            )
            if bool(on_robot):
                return Verdict(
                    Action.IDLE,
                    Level.ERROR,
                    f"an obstacle touches the robot at rest at ({q[0]:.3f}, {q[1]:.3f}); it "
                    "stays at rest (no plan runs)",
                )
        return Verdict(
            Action.IDLE,
            Level.OK,
            "no plan running: the obstacles apply to the next plan; a finished path is not "
            "planned again",
        )
