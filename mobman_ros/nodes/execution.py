"""The fake robot's motion: a differential-drive base driven by its wheels and a 3-joint arm.

Pure numpy (no ROS). A :class:`PlanFollower` holds the robot state and the plans it was
given; :meth:`PlanFollower.step` advances to a ROS time:

- the base integrates the unicycle from the wheels, ``v = r (w_r + w_l) / 2``,
  ``w = r (w_r - w_l) / track``: over each substep the wheel angle increments (from the quintic
  interpolation of the wheel trajectory's angles, rates and accelerations, eqs 29-39) give
  ``ds = r (d_r + d_l) / 2`` and ``d_heading = r (d_r - d_l) / track``, integrated exactly as
  an arc. A plan that asks for a sideways step therefore shows up as tracking error;
- the arm follows its trajectory by quintic interpolation of position, velocity and
  acceleration.

Timing (msg_docs/trajectories.md, "Late delivery"): a plan runs from its *start*, normally
its stamp. A plan from rest (zero rates at its first point) that arrives after its stamp (at
most ``max_delivery_delay`` after) while the robot is at rest at the plan's first state
starts on arrival instead: it runs *shifted*, ``shift = arrival - stamp`` behind its stamps.
A plan that hands over from a moving plan, or any plan that arrives while the robot still
runs or waits for one, inherits the shift of the plan it replaces, so the switch happens in
the same state the planner planned it from. A plan whose start has passed
joins at ``elapsed = now - start``; it is accepted only when the robot's state then is
within ``tolerance`` of the plan's (m for x, y; rad for the angles), otherwise refused and
the current motion goes on. Tracking figures compare the robot with the plan's reference
(the base trajectory, else the planned path, plus the arm trajectory) at every step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mobman_ros.core.dynamics import actuator_torques
from mobman_ros.core.errors import MessageError
from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.schedule import supersede
from mobman_ros.nodes.conversions import (
    wrap_angle,
)
from mobman_ros.nodes.executable_plan import ExecutablePlan
from mobman_ros.protocol.execution import ExecutionState, ExecutionStatus
from mobman_ros.protocol.levels import Level

NS = 1_000_000_000


@dataclass
class RobotState:
    """pose (3,) ``[x, y, heading]`` [m, m, rad] in the odom frame; arm, arm_rates (3,);
    wheel_angles, wheel_rates (2,) ``[right, left]``; twist (2,) ``[v, w]`` body frame;
    effort (5,) ``[right_wheel, left_wheel, theta4, theta5, theta6]`` N m."""

    pose: np.ndarray
    arm: np.ndarray
    arm_rates: np.ndarray = field(default_factory=lambda: np.zeros(3))
    wheel_angles: np.ndarray = field(default_factory=lambda: np.zeros(2))
    wheel_rates: np.ndarray = field(default_factory=lambda: np.zeros(2))
    twist: np.ndarray = field(default_factory=lambda: np.zeros(2))
    effort: np.ndarray = field(default_factory=lambda: np.zeros(5))

    @property
    def q(self) -> np.ndarray:
        return np.concatenate((self.pose, self.arm))


def drive_arc(pose: np.ndarray, distance: float, turn: float) -> np.ndarray:
    """Pose after driving ``distance`` (m) along an arc that turns by ``turn`` (rad)."""
    x, y, heading = pose
    if abs(turn) > 1e-9:
        radius = distance / turn
        x += radius * (math.sin(heading + turn) - math.sin(heading))
        y -= radius * (math.cos(heading + turn) - math.cos(heading))
    else:
        x += distance * math.cos(heading + turn / 2.0)
        y += distance * math.sin(heading + turn / 2.0)
    return np.array([x, y, heading + turn])


@dataclass
class Tracking:
    """Running tracking figures of the executing plan (m, m/s)."""

    samples: int = 0
    ee_max: float = 0.0
    ee_sq: float = 0.0
    base_max: float = 0.0
    slip_max: float = 0.0

    def add(self, ee_error: float, base_error: float, slip: float) -> None:
        self.samples += 1
        self.ee_max = max(self.ee_max, ee_error)
        self.ee_sq += ee_error * ee_error
        self.base_max = max(self.base_max, base_error)
        self.slip_max = max(self.slip_max, slip)

    def values(self) -> dict[str, float | int]:
        rms = math.sqrt(self.ee_sq / self.samples) if self.samples else 0.0
        return {
            "ee_error_max_m": self.ee_max,
            "ee_error_rms_m": rms,
            "base_error_max_m": self.base_max,
            "slip_max_m_s": self.slip_max,
            "tracking_samples": self.samples,
        }


class PlanFollower:
    """The fake robot: state, queued plans, the executing plan and its tracking."""

    def __init__(
        self,
        robot: RobotParams,
        q0: np.ndarray,
        time_ns: int,
        tolerance: float = 0.05,
        substeps: int = 5,
        max_delivery_delay: float = 5.0,
    ) -> None:
        """``tolerance``: largest start mismatch (m, rad); ``max_delivery_delay``: a plan from
        rest arriving at most this long (s) after its stamp may start on arrival."""
        self.robot = robot
        self.tolerance = tolerance
        self.max_delivery_ns = int(max_delivery_delay * NS)
        self.substeps = substeps
        self.state = RobotState(pose=np.array(q0[:3], float), arm=np.array(q0[3:], float))
        self.state.effort = self._holding_torques()
        self.current: ExecutablePlan | None = None
        self.queue: list[ExecutablePlan] = []
        self.tracking = Tracking()
        self.time_ns = time_ns
        self.events: list[ExecutionStatus] = []
        self.last_plan: str = ""
        self.last_was_stop = False
        self._history: list[ExecutablePlan] = []  # the last plans run (for their shifts)

    # -- plans ---------------------------------------------------------------------------
    def offer(self, plan: ExecutablePlan, now_ns: int | None = None) -> None:
        """Queue a plan that arrived at ``now_ns`` (default: the robot's time); it starts at
        its start (stamp plus shift, see the module docstring). Plans queued to start at or
        after it are dropped (a newer plan replaces them). MessageError when it is over."""
        arrival = self.time_ns if now_ns is None else max(now_ns, self.time_ns)
        late = arrival - plan.stamp_ns
        shifted = ""
        at_rest = self._at_rest(arrival)
        if not plan.from_rest or not at_rest:  # it follows the plan it replaces
            plan.shift_ns = self._shift_before(plan.stamp_ns)
        elif 0 < late <= self.max_delivery_ns:
            mismatch = self.start_mismatch(plan, 0.0)
            if mismatch <= self.tolerance:
                plan.shift_ns = late
                shifted = (
                    f"; it arrived {late / NS:.3f} s after its stamp with the robot at rest at "
                    f"its start (mismatch {mismatch:.4f}): it starts now, {late / NS:.3f} s "
                    "behind its stamps"
                )
        if plan.end_ns <= arrival:
            raise MessageError(
                f"plan {plan.name} ended {(arrival - plan.end_ns) / NS:.3f} s ago"
                + (f" (arrived {late / NS:.3f} s after its stamp)" if late > 0 else "")
            )
        self.queue, replaced = supersede(self.queue, plan, start=lambda p: p.start_ns)
        dropped = [p.name for p in replaced]
        message = f"queued plan {plan.name}, starts in {(plan.start_ns - arrival) / NS:.3f} s"
        if plan.shift_ns and not shifted:
            message += f", {plan.shift_ns / NS:.3f} s behind its stamps as the plan it replaces"
        message += shifted
        if dropped:
            message += f"; replaces queued plan(s) {', '.join(dropped)}"
        values = {"plan": plan.name, "late_s": max(late, 0) / NS, "shift_s": plan.shift_ns / NS}
        self.events.append(
            ExecutionStatus(
                Level.WARN if shifted else Level.OK, ExecutionState.QUEUED, message, values
            )
        )

    def _at_rest(self, time_ns: int) -> bool:
        """Whether the robot is at rest at ``time_ns``: no plan running then or before."""
        running = self.current is not None and self.current.end_ns > time_ns
        return not running and not any(p.start_ns <= time_ns for p in self.queue)

    def _shift_before(self, stamp_ns: int) -> int:
        """The shift of the latest plan stamped before ``stamp_ns`` (the one a handover plan
        replaces): queued, running, or the last one run; 0 without one."""
        earlier = [p for p in self.plans() + self._history if p.stamp_ns < stamp_ns]
        return max(earlier, key=lambda p: p.stamp_ns).shift_ns if earlier else 0

    def plans(self) -> list[ExecutablePlan]:
        return ([self.current] if self.current else []) + self.queue

    # -- time ----------------------------------------------------------------------------
    def step(self, now_ns: int) -> None:
        """Advance the robot to ROS time ``now_ns``, switching to plans as they fall due."""
        t = self.time_ns
        while self.queue and self.queue[0].start_ns <= now_ns:
            plan = self.queue.pop(0)
            switch = max(plan.start_ns, t)
            self._advance(t, switch)
            t = switch
            self._activate(plan, t)
        self._advance(t, max(now_ns, t))
        self.time_ns = max(now_ns, t)

    def _activate(self, plan: ExecutablePlan, time_ns: int) -> None:
        elapsed = (time_ns - plan.start_ns) / NS
        mismatch = self.start_mismatch(plan, elapsed)
        if elapsed >= plan.duration or mismatch > self.tolerance:
            why = (
                "it was over when it fell due"
                if elapsed >= plan.duration
                else f"its state at {elapsed:.3f} s is {mismatch:.4f} from the robot's "
                f"(start_tolerance {self.tolerance})"
            )
            if elapsed > 0 and elapsed < plan.duration:
                why += (
                    f": it became due {elapsed:.3f} s after its start, and a plan cannot be "
                    "joined under way unless the robot is in its state at that time"
                )
            refused = f"refused plan {plan.name}: {why}"
            self.events.append(
                ExecutionStatus(Level.ERROR, ExecutionState.REFUSED, refused, {"plan": plan.name})
            )
            return
        if self.current is not None:
            self.events.append(
                ExecutionStatus(
                    Level.WARN,
                    ExecutionState.PREEMPTED,
                    f"preempted plan {self.current.name} by plan {plan.name}",
                    {"plan": self.current.name, "by": plan.name, **self.tracking.values()},
                )
            )
        self.current = plan
        self.last_plan = plan.name
        self.last_was_stop = plan.stop
        self._history = [*self._history[-3:], plan]
        self.tracking = Tracking()
        values = {
            "plan": plan.name,
            "joined_at_s": elapsed,
            "start_mismatch": mismatch,
            "shift_s": plan.shift_ns / NS,
        }
        if plan.stop:
            self.events.append(self._stopping_event(plan, values))
        else:
            self.events.append(
                ExecutionStatus(
                    Level.OK, ExecutionState.EXECUTING, f"executing plan {plan.name}", values
                )
            )

    def mark_stop(self, stamp_ns: int) -> None:
        """The plan of ``stamp_ns`` is a stop plan (its announcement may come after it)."""
        for plan in self.plans():
            if plan.stamp_ns == stamp_ns and not plan.stop:
                plan.stop = True
                if plan is self.current:
                    self.last_was_stop = True
                    self.events.append(self._stopping_event(plan, {"plan": plan.name}))

    def _stopping_event(self, plan: ExecutablePlan, values: dict) -> ExecutionStatus:
        elapsed = (self.time_ns - plan.start_ns) / NS
        rest = plan.reference_q(plan.duration)
        where = {}
        if rest is not None:
            where = {"rest_x": float(rest[0][0]), "rest_y": float(rest[0][1])}
        return ExecutionStatus(
            Level.WARN,
            ExecutionState.STOPPING,
            f"stopping: plan {plan.name}, at rest in {max(plan.duration - elapsed, 0.0):.3f} s",
            {**values, **where},
        )

    def start_mismatch(self, plan: ExecutablePlan, elapsed: float) -> float:
        """Largest difference between the robot and the plan at ``elapsed``: arm joints and
        heading (rad), platform position (m; only with a base reference)."""
        arm, _, _ = plan.arm_at(elapsed)
        mismatch = float(np.max(np.abs(wrap_angle(arm - self.state.arm))))
        base = plan.platform_at(elapsed)
        if base is not None:
            pose = base[0]
            mismatch = max(
                mismatch,
                float(np.hypot(*(pose[:2] - self.state.pose[:2]))),
                abs(float(wrap_angle(pose[2] - self.state.pose[2]))),
            )
        return mismatch

    def _advance(self, t0_ns: int, t1_ns: int) -> None:
        plan = self.current
        if plan is None or t1_ns <= t0_ns:
            return
        e0, e1 = (t0_ns - plan.start_ns) / NS, (t1_ns - plan.start_ns) / NS
        finished = e1 >= plan.duration
        e1 = min(e1, plan.duration)
        times = np.linspace(e0, e1, self.substeps + 1)
        angles, rates, wheel_effort = plan.wheels_at(times)
        r, track = self.robot.wheel_radius, self.robot.track
        pose = self.state.pose
        for k in range(self.substeps):
            d_right, d_left = angles[k + 1] - angles[k]
            pose = drive_arc(pose, r * (d_right + d_left) / 2.0, r * (d_right - d_left) / track)
        state = self.state
        state.pose = pose
        state.wheel_angles = state.wheel_angles + (angles[-1] - angles[0])
        state.arm, state.arm_rates, arm_effort = plan.arm_at(e1)
        state.wheel_rates = rates[-1]
        state.twist = np.array(
            [r * (rates[-1, 0] + rates[-1, 1]) / 2.0, r * (rates[-1, 0] - rates[-1, 1]) / track]
        )
        state.effort = np.concatenate((wheel_effort, arm_effort))
        self._track(plan, e1)
        if finished:
            self.events.append(self._finished_event(plan))
            self.current = None
            state.arm_rates, state.wheel_rates, state.twist = np.zeros(3), np.zeros(2), np.zeros(2)
            state.effort = self._holding_torques()

    def _finished_event(self, plan: ExecutablePlan) -> ExecutionStatus:
        values = {"plan": plan.name, **self.tracking.values()}
        if not plan.stop:
            return ExecutionStatus(Level.OK, ExecutionState.DONE, f"done plan {plan.name}", values)
        x, y, heading = (float(v) for v in self.state.pose)
        return ExecutionStatus(
            Level.OK,
            ExecutionState.STOPPED,
            f"stopped: plan {plan.name}, at rest at x={x:.3f} y={y:.3f} heading={heading:.4f}",
            {**values, "x": x, "y": y, "heading": heading},
        )

    def _track(self, plan: ExecutablePlan, elapsed: float) -> None:
        reference = plan.reference_q(elapsed)
        if reference is None:
            return
        q_ref, base_rates = reference
        q = self.state.q
        ee_error = float(
            np.linalg.norm(
                forward_kinematics(self.robot, q) - forward_kinematics(self.robot, q_ref)
            )
        )
        base_error = float(np.hypot(*(q[:2] - q_ref[:2])))
        heading = q[2]
        slip = float(abs(-base_rates[0] * math.sin(heading) + base_rates[1] * math.cos(heading)))
        self.tracking.add(ee_error, base_error, slip)

    def _holding_torques(self) -> np.ndarray:
        q = self.state.q
        return actuator_torques(self.robot, q, np.zeros(6), np.zeros(6))

    def status(self) -> ExecutionStatus:
        """The current state as an event (for the periodic diagnostic)."""
        if self.current is not None:
            elapsed = (self.time_ns - self.current.start_ns) / NS
            stopping = self.current.stop
            return ExecutionStatus(
                Level.OK,
                ExecutionState.STOPPING if stopping else ExecutionState.EXECUTING,
                f"{'stopping: plan' if stopping else 'executing plan'} {self.current.name}",
                {"plan": self.current.name, "elapsed_s": elapsed, **self.tracking.values()},
            )
        values = {"last_plan": self.last_plan, "queued": len(self.queue)}
        if self.last_plan:
            values.update(self.tracking.values())
        if self.last_was_stop and not self.queue:
            x, y, heading = (float(v) for v in self.state.pose)
            values.update(x=x, y=y, heading=heading)
            return ExecutionStatus(
                Level.OK, ExecutionState.STOPPED, f"stopped at x={x:.3f} y={y:.3f}", values
            )
        return ExecutionStatus(Level.OK, ExecutionState.IDLE, "idle", values)
