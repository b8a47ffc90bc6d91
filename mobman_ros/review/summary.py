"""What happened in a recorded run: the plans, their requests and their executions.

Everything is computed from the recorded messages where they allow it, and set beside what
the nodes said in ``/diagnostics``:

- a plan is the ``arm_trajectory``, ``wheel_trajectory``, ``base_trajectory`` and
  ``planned_path`` of one ``header.stamp`` (its start time and identity, named
  ``sec.nanosec``). From its samples: ``torque_samples = integral(tau^T tau dt)`` (eq 21's
  torque term, trapezoid over the published samples; tau from the trajectories' effort), the
  manipulability ``w = |l5 l6 sin(theta6) rho|`` (eq 20) per sample, its time mean, and its
  sum over the N via-points ``t_j = j T / (N - 1)`` when the planner reported N. The planner's
  own figures are over the via-points (MODEL.md), so the two agree to sampling accuracy;
- which plan runs when follows the stamps (msg_docs/trajectories.md): a plan runs from its
  stamp until its end or the stamp of the next plan; a plan published later drops the plans
  stamped at or after it; a plan the robot refused never runs. A plan the diagnostics name
  whose trajectories are not in the bag is kept as a stub (its length from the planner's
  ``duration_s`` or the robot's done/preempted status), so its execution still has a row;
- an execution's end-effector tracking error compares the executed end-effector
  (``ee_pose``; else forward kinematics of ``odom`` + ``joint_states``) with forward
  kinematics of the plan's reference at the same time (the base trajectory, else the planned
  path, plus the arm trajectory): exactly what the fake robot reports. Slip: the executed
  platform's sideways speed (``odom`` twist linear.y and the lateral component of
  consecutive odom poses), and the sideways speed the plan asks for at the executed heading
  (what the fake robot reports as ``slip_max_m_s``).

Times are ns since the epoch inside, seconds from the bag's first message in the rows.
Robot geometry (link lengths for w and forward kinematics) is ``RobotParams()``: the bag does
not carry it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mobman_ros.core.errors import PlanningInputError
from mobman_ros.core.kinematics import forward_kinematics, manipulability_of
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES, RobotParams
from mobman_ros.core.trajectories import interpolate_quintic
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes import status_names as sn
from mobman_ros.review.bag_reader import BagContents, BagMessage

NS = 1_000_000_000

# -- the recorded topics (names without namespace) ---------------------------------------------
TOPIC_EE_PATH = "/ee_path"
TOPIC_OBSTACLES = "/obstacles"
TOPIC_ODOM = "/odom"
TOPIC_JOINT_STATES = "/joint_states"
TOPIC_EE_POSE = "/ee_pose"
TOPIC_ARM = "/arm_trajectory"
TOPIC_WHEEL = "/wheel_trajectory"
TOPIC_BASE = "/base_trajectory"
TOPIC_PLANNED_PATH = "/planned_path"
TOPIC_MARKERS = "/markers"
TOPIC_DIAGNOSTICS = "/diagnostics"

# What each topic missing from the bag costs (printed by mobman-review, one line each).
MISSING_EFFECTS: dict[str, str] = {
    TOPIC_EE_PATH: "scene.png without the requested end-effector paths",
    TOPIC_OBSTACLES: "obstacles only from /markers (none if that is missing too)",
    TOPIC_ODOM: "no executed platform path (scene.png, joints.png x/y/heading), no slip "
    "from odometry; tracking error only with /ee_pose",
    TOPIC_JOINT_STATES: "no executed joint angles (joints.png), torques (torques.png) or "
    "manipulability (manipulability.png); tracking error only with /ee_pose",
    TOPIC_EE_POSE: "tracking error from forward kinematics of /odom + /joint_states instead",
    TOPIC_ARM: "no planned arm: no plan figures from samples, no tracking error, no planned "
    "curves in joints.png, torques.png, manipulability.png",
    TOPIC_WHEEL: "no planned wheel torques: no torque from samples, torques.png arm only",
    TOPIC_BASE: "planned platform from /planned_path (linear), no slip asked by the plan "
    "unless it is there",
    TOPIC_PLANNED_PATH: "platform reference from /base_trajectory only",
    TOPIC_MARKERS: "obstacles only from /obstacles",
    TOPIC_DIAGNOSTICS: "no planner figures (request, planning time, generations, plan cost, "
    "outcome), no cost-vs-generation figures, no robot-reported tracking figures",
}
EXPECTED_TOPICS = tuple(MISSING_EFFECTS)

# -- the diagnostics parsed (mobman_ros.nodes.planner_node and fake_robot_node) ---------------
# Status names come from mobman_ros.nodes.status_names and match by suffix: any namespace.
# planner progress (one per generation, throttled to 10 Hz) and outcome values
KEY_SHIFT = "shift_s"  # fake robot: how far behind its stamps a plan runs, s
KEY_REQUEST = "request"
KEY_SOURCE = "source"
KEY_GENERATION = "generation"
KEY_BEST_COST = "best_cost"
KEY_MEAN_COST = "mean_cost"
KEY_BEST_SO_FAR = "best_so_far"
KEY_TOTAL_TORQUE = "total_torque"
KEY_MANIPULABILITY = "manipulability_sum"
KEY_EVALUATIONS = "evaluations"
KEY_ELAPSED = "elapsed_s"
KEY_PLAN = "plan"  # outcome: the published plan's stamp text
KEY_COST = "cost"
KEY_GENERATIONS = "generations"
KEY_WALL_TIME = "wall_time_s"
KEY_DURATION = "duration_s"
KEY_BY = "by"  # superseded by request / preempted by plan
KEY_ATTEMPT = "attempt"  # handover missed, retried
# optional outcome keys the review uses when the planner provides them
KEY_VIA_POINTS = "via_points"  # N, for the via-point manipulability from samples
KEY_HISTORY_BEST = "history_best_cost"  # every generation's best cost, "[c0, c1, ...]"
KEY_HISTORY_MEAN = "history_mean_cost"
KEY_HISTORY_BEST_SO_FAR = "history_best_so_far"
# fake robot execution values
KEY_STATE = "state"
KEY_EE_MAX = "ee_error_max_m"
KEY_EE_RMS = "ee_error_rms_m"
KEY_SLIP = "slip_max_m_s"
ROBOT_STATES = (
    "queued", "executing", "done", "preempted", "refused", "idle", "reference",
    "stopping", "stopped",  # a stop plan (msg_docs/safety.md): executing, done
)
FINAL_STATES = ("done", "preempted", "stopped")

LEVEL_NAMES = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
_STAMP_TEXT = re.compile(r"^(\d+)\.(\d{9})$")


# -- small parsing helpers ---------------------------------------------------------------------


def stamp_ns(stamp: Any) -> int:
    """Integer ns of a decoded ``builtin_interfaces/Time``."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def message_time_ns(message: BagMessage) -> int:
    """The message's ``header.stamp`` (ns), or its receive time when it has none (zero)."""
    header = getattr(message.msg, "header", None)
    ns = stamp_ns(header.stamp) if header is not None else 0
    return ns if ns > 0 else message.log_time_ns


def plan_stamp(name: str) -> int | None:
    """The stamp (ns) of a plan name ``sec.nanosec`` (as ``stamp_text``), or None."""
    match = _STAMP_TEXT.match(name.strip())
    return int(match[1]) * NS + int(match[2]) if match else None


def number(values: Mapping[str, str], key: str) -> float | None:
    """A diagnostic value as float ('nan' included), or None when absent or not a number."""
    text = values.get(key)
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def integer(values: Mapping[str, str], key: str) -> int | None:
    value = number(values, key)
    return int(value) if value is not None and math.isfinite(value) else None


def number_list(text: str | None) -> np.ndarray | None:
    """``"[1.5, 2, nan]"`` (or comma/space separated) as floats; None/'null' are nan."""
    if text is None:
        return None
    items = [s for s in re.split(r"[\s,]+", text.strip().strip("[]()")) if s]
    try:
        return np.array([math.nan if s in {"None", "null"} else float(s) for s in items])
    except ValueError:
        return None


# -- recorded plans ----------------------------------------------------------------------------


@dataclass
class RecordedPlan:
    """The trajectory messages of one stamp (ns), each part None when not recorded.

    arm, wheels: joint trajectories (t (S,) s from the stamp; positions, velocities,
    accelerations, effort (S, 3) / (S, 2)); base: the platform trajectory; path_t (P,) s and
    path_pose (P, 3) ``[x, y, heading]`` from planned_path. published_ns: when the first part
    was received.
    """

    stamp_ns: int
    published_ns: int
    arm: cv.JointTrajectoryArrays | None = None
    wheels: cv.JointTrajectoryArrays | None = None
    base: cv.BaseTrajectoryArrays | None = None
    path_t: np.ndarray | None = None
    path_pose: np.ndarray | None = None
    reported_duration: float | None = None  # s, the planner's duration_s (for stubs)

    @property
    def name(self) -> str:
        return cv.stamp_text(self.stamp_ns)

    @property
    def recorded(self) -> bool:
        """Whether any trajectory part was recorded (else a stub known from diagnostics)."""
        return any(p is not None for p in (self.arm, self.wheels, self.base, self.path_t))

    @property
    def duration(self) -> float:
        """Longest part, s; for a stub the planner's duration_s, else 0."""
        ends = [p.duration for p in (self.arm, self.wheels, self.base) if p is not None]
        if self.path_t is not None:
            ends.append(float(self.path_t[-1]))
        return max(ends) if ends else (self.reported_duration or 0.0)

    @property
    def end_ns(self) -> int:
        return self.stamp_ns + int(round(self.duration * NS))

    def platform(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Planned platform samples: t (S,) s and ``[x, y, heading]`` (S, 3), from the base
        trajectory, else the planned path; None without either."""
        if self.base is not None:
            return self.base.t, self.base.pose
        if self.path_t is not None:
            return self.path_t, self.path_pose
        return None

    def platform_at(self, elapsed: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Reference pose (M, 3) and world rates (M, 3) at ``elapsed`` (M,) s, clamped to
        the plan: quintic of the base trajectory, else linear in the planned path."""
        elapsed = np.asarray(elapsed, float)
        if self.base is not None:
            pose, rates, accelerations = self.base.world_motion()
            p, v, _ = interpolate_quintic(self.base.t, pose, rates, accelerations, elapsed)
            return p, v
        if self.path_t is not None and self.path_t.size >= 2:
            t, pose = self.path_t, self.path_pose
            e = np.clip(elapsed, t[0], t[-1])
            p = np.stack([np.interp(e, t, pose[:, j]) for j in range(3)], axis=-1)
            k = np.clip(np.searchsorted(t, e) - 1, 0, t.size - 2)
            return p, (pose[k + 1] - pose[k]) / (t[k + 1] - t[k])[:, None]
        return None

    def arm_at(self, elapsed: np.ndarray) -> np.ndarray | None:
        """Planned arm angles (M, 3) at ``elapsed`` (M,) s (quintic), or None."""
        a = self.arm
        if a is None:
            return None
        pos, _, _ = interpolate_quintic(a.t, a.positions, a.velocities, a.accelerations,
                                        np.asarray(elapsed, float))
        return pos

    def reference_q(self, elapsed: np.ndarray) -> np.ndarray | None:
        """Reference ``q`` (M, 6) at ``elapsed`` (M,) s, or None without arm or platform."""
        platform, arm = self.platform_at(elapsed), self.arm_at(elapsed)
        if platform is None or arm is None:
            return None
        return np.hstack((platform[0], arm))

    def torques(self) -> tuple[np.ndarray, np.ndarray] | None:
        """t (S,) and actuator torques (S, 5) ``[right, left, theta4, theta5, theta6]`` (N m),
        or None unless arm and wheel trajectories share their time grid."""
        a, w = self.arm, self.wheels
        if a is None or w is None or a.t.shape != w.t.shape or np.max(np.abs(a.t - w.t)) > 1e-6:
            return None
        return a.t, np.hstack((w.effort, a.effort))

    def total_torque(self) -> float | None:
        """``integral(tau^T tau dt)`` over the samples (trapezoid) [N^2 m^2 s], or None."""
        torques = self.torques()
        if torques is None:
            return None
        t, tau = torques
        return float(np.trapezoid(np.einsum("sk,sk->s", tau, tau), t))

    def manipulability(self, robot: RobotParams) -> tuple[np.ndarray, np.ndarray] | None:
        """t (S,) and w (S,) of the arm samples (eq 20), or None without the arm."""
        if self.arm is None:
            return None
        pos = self.arm.positions
        return self.arm.t, manipulability_of(robot, pos[:, 1], pos[:, 2])

    def mean_manipulability(self, robot: RobotParams) -> float | None:
        """Time mean of w over the plan, ``integral(w dt) / T``."""
        samples = self.manipulability(robot)
        if samples is None or samples[0][-1] <= 0:
            return None
        t, w = samples
        return float(np.trapezoid(w, t) / (t[-1] - t[0]))

    def via_point_manipulability(self, robot: RobotParams, via_points: int) -> float | None:
        """Sum of w at the N via-points ``t_j = j T / (N - 1)`` (arm interpolated)."""
        if self.arm is None or via_points < 2:
            return None
        times = np.linspace(0.0, self.arm.duration, via_points)
        pos = self.arm_at(times)
        return float(np.sum(manipulability_of(robot, pos[:, 1], pos[:, 2])))


def recorded_plans(contents: BagContents, notes: list[str]) -> list[RecordedPlan]:
    """Every stamp's trajectory parts, in the order the plans were published. A part heard
    twice (latched replays) keeps its first copy; a malformed part is skipped with a note."""
    plans: dict[int, RecordedPlan] = {}

    def plan_of(message: BagMessage) -> RecordedPlan:
        stamp = stamp_ns(message.msg.header.stamp)
        if stamp not in plans:
            plans[stamp] = RecordedPlan(stamp, message.log_time_ns)
        plan = plans[stamp]
        plan.published_ns = min(plan.published_ns, message.log_time_ns)
        return plan

    parts = (
        (TOPIC_ARM, "arm", lambda m: cv.joint_trajectory_arrays(m, ARM_JOINT_NAMES,
                                                                "arm_trajectory")),
        (TOPIC_WHEEL, "wheels", lambda m: cv.joint_trajectory_arrays(m, WHEEL_JOINT_NAMES,
                                                                     "wheel_trajectory")),
        (TOPIC_BASE, "base", cv.base_trajectory_arrays),
    )
    for topic, attribute, convert in parts:
        for message in contents.find(topic):
            plan = plan_of(message)
            if getattr(plan, attribute) is not None:
                continue
            try:
                setattr(plan, attribute, convert(message.msg))
            except PlanningInputError as exc:
                notes.append(f"{topic} of plan {plan.name} skipped: {exc}")
    for message in contents.find(TOPIC_PLANNED_PATH):
        plan = plan_of(message)
        if plan.path_t is not None:
            continue
        try:
            plan.path_t, plan.path_pose = planned_path_arrays(message.msg)
        except PlanningInputError as exc:
            notes.append(f"{TOPIC_PLANNED_PATH} of plan {plan.name} skipped: {exc}")
    return sorted(plans.values(), key=lambda p: (p.published_ns, p.stamp_ns))


def planned_path_arrays(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """t (P,) s from the header stamp and ``[x, y, heading]`` (P, 3) (heading unwrapped) of a
    planned_path; PlanningInputError unless the stamps increase and the poses are finite."""
    stamp = stamp_ns(msg.header.stamp)
    t = np.array([(stamp_ns(p.header.stamp) - stamp) / NS for p in msg.poses])
    pose = np.array([[p.pose.position.x, p.pose.position.y,
                      cv.quaternion_yaw(p.pose.orientation)] for p in msg.poses]).reshape(-1, 3)
    if t.size < 2 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(pose)):
        raise PlanningInputError("planned_path needs 2+ poses with increasing stamps and "
                                 "finite positions")
    pose[:, 2] = np.unwrap(pose[:, 2])
    return t, pose


# -- diagnostics -------------------------------------------------------------------------------


@dataclass
class Status:
    """One DiagnosticStatus: time (header stamp, ns), level name, name, message, values."""

    time_ns: int
    level: str
    name: str
    hardware_id: str
    message: str
    values: dict[str, str]


def statuses(contents: BagContents) -> list[Status]:
    out = []
    for message in contents.find(TOPIC_DIAGNOSTICS):
        t = message_time_ns(message)
        for s in message.msg.status:
            level = s.level if isinstance(s.level, int) else int.from_bytes(s.level, "little")
            out.append(Status(t, LEVEL_NAMES.get(level, str(level)), s.name, s.hardware_id,
                              s.message, {kv.key: kv.value for kv in s.values}))
    return out


def _is_planner(status: Status) -> bool:
    return sn.PLANNER_PLANNING.matches(status.name) or (
        sn.is_node(status.hardware_id, sn.PLANNER_NODE)
        and status.name.endswith(sn.SEPARATOR + sn.PLANNER_PLANNING.topic))


def _is_robot(status: Status) -> bool:
    return sn.ROBOT_EXECUTION.matches(status.name) or sn.is_node(
        status.hardware_id, sn.FAKE_ROBOT_NODE)


@dataclass
class PlanRequest:
    """One planning request as the planner reported it.

    history: per-generation figures (G,) arrays ``generation, best_cost, mean_cost,
    best_so_far`` (from the outcome's history keys when present: complete; else from the
    throttled progress statuses); outcome: 'published', 'failed: ...', 'stopped: ...',
    'superseded by request N', or 'no outcome in the bag'; values: the outcome's values.
    """

    request: int
    first_ns: int
    started_ns: int
    source: str = "-"
    progress: list[dict[str, float]] = field(default_factory=list)
    outcome: str = "no outcome in the bag"
    outcome_ns: int | None = None
    values: dict[str, str] = field(default_factory=dict)
    history_complete: bool = False

    @property
    def plan_name(self) -> str | None:
        return self.values.get(KEY_PLAN) if self.outcome == "published" else None

    @property
    def generations(self) -> int | None:
        reported = integer(self.values, KEY_GENERATIONS)
        if reported is not None:
            return reported
        if not self.progress:
            return None
        return int(max(p["generation"] for p in self.progress)) + 1

    @property
    def planning_time(self) -> float | None:
        """Wall time s: the outcome's wall_time_s, else the last progress's elapsed_s."""
        wall = number(self.values, KEY_WALL_TIME)
        if wall is not None:
            return wall
        elapsed = [p["elapsed_s"] for p in self.progress if math.isfinite(p["elapsed_s"])]
        return max(elapsed) if elapsed else None

    def history(self) -> dict[str, np.ndarray]:
        """generation (G,) int and best_cost, mean_cost, best_so_far (G,) float (nan gaps)."""
        best = number_list(self.values.get(KEY_HISTORY_BEST))
        mean = number_list(self.values.get(KEY_HISTORY_MEAN))
        if best is not None and mean is not None and best.size == mean.size and best.size:
            so_far = number_list(self.values.get(KEY_HISTORY_BEST_SO_FAR))
            if so_far is None or so_far.size != best.size:
                so_far = np.fmin.accumulate(np.where(np.isnan(best), np.inf, best))
                so_far[np.isinf(so_far)] = np.nan
            return {"generation": np.arange(best.size), "best_cost": best,
                    "mean_cost": mean, "best_so_far": so_far}
        rows = sorted({int(p["generation"]): p for p in self.progress}.values(),
                      key=lambda p: p["generation"])
        return {key: np.array([p[key] for p in rows], dtype=int if key == "generation" else float)
                for key in ("generation", "best_cost", "mean_cost", "best_so_far")}


def plan_requests(all_statuses: Sequence[Status]) -> list[PlanRequest]:
    """The planner's requests, by id, from its planning statuses."""
    requests: dict[int, PlanRequest] = {}
    for status in all_statuses:
        if not _is_planner(status):
            continue
        request_id = integer(status.values, KEY_REQUEST)
        if request_id is None:
            continue
        elapsed = number(status.values, KEY_ELAPSED)
        request = requests.get(request_id)
        if request is None:  # planning began elapsed_s before its first status
            started = status.time_ns
            if elapsed is not None and math.isfinite(elapsed):
                started -= int(elapsed * NS)
            request = requests[request_id] = PlanRequest(request_id, status.time_ns, started)
        if KEY_SOURCE in status.values:
            request.source = status.values[KEY_SOURCE]
        generation = integer(status.values, KEY_GENERATION)
        if generation is not None and status.level == "OK" and KEY_PLAN not in status.values:
            request.progress.append({
                "generation": generation,
                **{k: _or_nan(number(status.values, k)) for k in (
                    KEY_BEST_COST, KEY_MEAN_COST, KEY_BEST_SO_FAR, KEY_TOTAL_TORQUE,
                    KEY_MANIPULABILITY, KEY_EVALUATIONS, KEY_ELAPSED)},
            })
            continue
        outcome = _outcome(status, request_id)
        if outcome is not None:
            request.outcome, request.outcome_ns = outcome, status.time_ns
            request.values = dict(status.values)
        elif KEY_BY in status.values and status.level == "WARN":
            request.outcome = f"superseded by request {status.values[KEY_BY]}"
            request.outcome_ns = status.time_ns
    for request in requests.values():
        history = request.history()
        count = integer(request.values, KEY_GENERATIONS)
        request.history_complete = bool(history["generation"].size) and (
            count is None or history["generation"].size >= count)
    return sorted(requests.values(), key=lambda r: r.request)


def _or_nan(value: float | None) -> float:
    return math.nan if value is None else value


def _outcome(status: Status, request_id: int) -> str | None:
    """The final word on a request, or None for a progress or retry status."""
    if status.level == "OK" and KEY_PLAN in status.values:
        return "published"
    if status.level == "ERROR":
        reason = status.message.split("failed:", 1)[-1].strip()
        return f"failed: {reason}"
    if status.level == "WARN" and KEY_BY not in status.values \
            and KEY_ATTEMPT not in status.values:
        reason = status.message.removeprefix(f"request {request_id}").strip()
        return f"stopped: {reason}" if reason else "stopped"
    return None


@dataclass
class RobotEvent:
    """A fake-robot execution status: time (ns), level, state, plan name and values."""

    time_ns: int
    level: str
    state: str
    plan: str
    message: str
    values: dict[str, str]


def robot_events(all_statuses: Sequence[Status]) -> list[RobotEvent]:
    """The fake robot's execution statuses; the state from the ``state`` value, else from
    the message's first word."""
    out = []
    for status in all_statuses:
        if not _is_robot(status):
            continue
        state = status.values.get(KEY_STATE) or status.message.split(" ", 1)[0]
        if state not in ROBOT_STATES:
            continue
        out.append(RobotEvent(status.time_ns, status.level, state,
                              status.values.get(KEY_PLAN, ""), status.message, status.values))
    return out


# -- what was executed -------------------------------------------------------------------------


@dataclass
class Executed:
    """The robot as recorded; each series None when its topic is missing.

    odom_t (E,) ns, odom_pose (E, 3) ``[x, y, heading]`` (heading unwrapped), odom_twist
    (E, 3) ``[v, lateral, yaw rate]`` (body frame); joints_t (J,) ns, arm (J, 3) theta4..6,
    wheels (J, 2) or None, effort (J, 5) ``[right, left, theta4, theta5, theta6]`` or None;
    ee_t (K,) ns, ee (K, 3) in map and ee_source ('/ee_pose' or 'forward kinematics').
    """

    odom_t: np.ndarray | None = None
    odom_pose: np.ndarray | None = None
    odom_twist: np.ndarray | None = None
    joints_t: np.ndarray | None = None
    arm: np.ndarray | None = None
    wheels: np.ndarray | None = None
    effort: np.ndarray | None = None
    ee_t: np.ndarray | None = None
    ee: np.ndarray | None = None
    ee_source: str = ""

    def last_ns(self) -> int | None:
        ends = [int(t[-1]) for t in (self.odom_t, self.joints_t, self.ee_t)
                if t is not None and t.size]
        return max(ends) if ends else None


def executed_motion(contents: BagContents, robot: RobotParams, notes: list[str]) -> Executed:
    """The recorded motion, each series in header-stamp order."""
    out = Executed()
    odom = _by_stamp(contents.find(TOPIC_ODOM))
    if odom:
        out.odom_t = np.array([message_time_ns(m) for m in odom], dtype=np.int64)
        out.odom_pose = np.array([[m.msg.pose.pose.position.x, m.msg.pose.pose.position.y,
                                   cv.quaternion_yaw(m.msg.pose.pose.orientation)] for m in odom])
        out.odom_pose[:, 2] = np.unwrap(out.odom_pose[:, 2])
        out.odom_twist = np.array([[m.msg.twist.twist.linear.x, m.msg.twist.twist.linear.y,
                                    m.msg.twist.twist.angular.z] for m in odom])
    joints = [m for m in _by_stamp(contents.find(TOPIC_JOINT_STATES))
              if all(n in m.msg.name for n in ARM_JOINT_NAMES)]
    if joints:
        out.joints_t = np.array([message_time_ns(m) for m in joints], dtype=np.int64)
        out.arm = np.array([_named(m.msg, m.msg.position, ARM_JOINT_NAMES) for m in joints])
        if all(all(n in m.msg.name for n in WHEEL_JOINT_NAMES) for m in joints):
            out.wheels = np.array([_named(m.msg, m.msg.position, WHEEL_JOINT_NAMES)
                                   for m in joints])
        names = WHEEL_JOINT_NAMES + ARM_JOINT_NAMES
        if all(len(m.msg.effort) == len(m.msg.name) and all(n in m.msg.name for n in names)
               for m in joints):
            out.effort = np.array([_named(m.msg, m.msg.effort, names) for m in joints])
    elif contents.find(TOPIC_JOINT_STATES):
        notes.append(f"{TOPIC_JOINT_STATES} has no {list(ARM_JOINT_NAMES)}: not used")
    ee = _by_stamp(contents.find(TOPIC_EE_POSE))
    if ee:
        out.ee_t = np.array([message_time_ns(m) for m in ee], dtype=np.int64)
        out.ee = np.array([[m.msg.pose.position.x, m.msg.pose.position.y,
                            m.msg.pose.position.z] for m in ee])
        out.ee_source = TOPIC_EE_POSE
    elif out.odom_t is not None and out.joints_t is not None:
        pose = np.stack([np.interp(out.joints_t, out.odom_t, out.odom_pose[:, j])
                         for j in range(3)], axis=-1)
        out.ee_t = out.joints_t
        out.ee = forward_kinematics(robot, np.hstack((pose, out.arm)))
        out.ee_source = "forward kinematics of /odom + /joint_states"
    return out


def _by_stamp(messages: list[BagMessage]) -> list[BagMessage]:
    return sorted(messages, key=message_time_ns)


def _named(msg: Any, values: Sequence[float], names: Sequence[str]) -> list[float]:
    index = {n: i for i, n in enumerate(msg.name)}
    return [float(values[index[n]]) if index[n] < len(values) else math.nan for n in names]


# -- executions --------------------------------------------------------------------------------


@dataclass
class Execution:
    """One plan's turn on the robot: [start_ns, end_ns) and how it ended.

    end: 'done', 'preempted by <plan>', 'running at the end of the bag', 'refused',
    'replaced before its start' or 'not started (bag ended)'. Tracking figures are None
    when they cannot be computed (see the module docstring).
    """

    plan: RecordedPlan
    start_ns: int
    end_ns: int
    end: str
    preempted: bool = False
    shift_ns: int = 0  # how far behind its stamps the robot ran it (late delivery), ns
    samples: int = 0
    ee_max: float | None = None
    ee_rms: float | None = None
    slip_odom: float | None = None
    slip_asked: float | None = None
    diag: dict[str, str] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return max(0.0, (self.end_ns - self.start_ns) / NS)

    @property
    def ran(self) -> bool:
        return self.end_ns > self.start_ns


def executions(plans: Sequence[RecordedPlan], events: Sequence[RobotEvent],
               bag_end_ns: int | None) -> list[Execution]:
    """Each recorded plan's turn: the stamp timeline (module docstring), each plan shifted
    by the ``shift_s`` the robot reported for it (late delivery, msg_docs/trajectories.md),
    without the plans the robot refused; figures are filled by :func:`track`."""
    refused = {e.plan for e in events if e.state == "refused"}
    shifts = {e.plan: int(round(float(e.values[KEY_SHIFT]) * NS)) for e in events
              if e.state in ("queued", "executing") and KEY_SHIFT in e.values}
    kept: list[RecordedPlan] = []
    dropped: list[RecordedPlan] = []
    for plan in plans:  # publication order
        if plan.name in refused:
            continue
        dropped += [k for k in kept if k.stamp_ns >= plan.stamp_ns]
        kept = [k for k in kept if k.stamp_ns < plan.stamp_ns] + [plan]
    kept.sort(key=lambda p: p.stamp_ns)
    out = []
    for k, plan in enumerate(kept):
        shift = shifts.get(plan.name, 0)
        start = plan.stamp_ns + shift
        end, how, preempted = plan.end_ns + shift, "done", False
        if not plan.duration:  # a stub of unknown length: until the robot said so
            ends = [e.time_ns for e in events if e.plan == plan.name
                    and e.state in FINAL_STATES]
            end = ends[-1] if ends else bag_end_ns if bag_end_ns is not None else start
        if k + 1 < len(kept):
            following = kept[k + 1]
            next_start = following.stamp_ns + shifts.get(following.name, 0)
            if next_start < end:
                end, how, preempted = next_start, f"preempted by {following.name}", True
        if bag_end_ns is not None and end > bag_end_ns:
            end = max(start, bag_end_ns)
            how = "running at the end of the bag" if end > start else "not started (bag ended)"
            preempted = False
        out.append(Execution(plan, start, end, how, preempted, shift))
    out += [Execution(p, p.stamp_ns, p.stamp_ns, "replaced before its start") for p in dropped]
    out += [Execution(p, p.stamp_ns, p.stamp_ns, "refused") for p in plans if p.name in refused]
    for execution in out:
        execution.diag = _final_robot_values(execution.plan.name, events)
    return sorted(out, key=lambda e: e.start_ns)


def _final_robot_values(name: str, events: Sequence[RobotEvent]) -> dict[str, str]:
    """The last tracking figures the robot reported for plan ``name``: its done or
    preempted event, else its last executing status."""
    final = [e for e in events if e.plan == name and e.state in FINAL_STATES]
    running = [e for e in events if e.plan == name and e.state in ("executing", "stopping")
               and KEY_EE_MAX in e.values]
    chosen = final[-1] if final else running[-1] if running else None
    return dict(chosen.values) if chosen else {}


def window(times: np.ndarray, execution: Execution) -> np.ndarray:
    """Indices of the samples at ``times`` (ns) that belong to the execution: those strictly
    between start and end, and for a plan that ran to its end also the first sample at or
    after it (the robot's last tracked step, which it clamps to the plan's end). A sample at
    the start itself precedes the robot's first step of the plan."""
    inside = np.flatnonzero((times > execution.start_ns) & (times < execution.end_ns))
    if execution.preempted or execution.end != "done":
        return inside
    after = np.flatnonzero(times >= execution.end_ns)
    return np.concatenate((inside, after[:1]))


def track(execution: Execution, executed: Executed, robot: RobotParams) -> None:
    """Fill the tracking error and slip of an execution from the recorded motion."""
    plan = execution.plan
    if not execution.ran:
        return
    if executed.ee_t is not None:
        picks = window(executed.ee_t, execution)
        q_ref = plan.reference_q((executed.ee_t[picks] - execution.start_ns) / NS)
        if picks.size and q_ref is not None:
            error = np.linalg.norm(executed.ee[picks] - forward_kinematics(robot, q_ref), axis=-1)
            execution.samples = int(picks.size)
            execution.ee_max = float(np.max(error))
            execution.ee_rms = float(np.sqrt(np.mean(error**2)))
    if executed.odom_t is not None:
        picks = window(executed.odom_t, execution)
        if picks.size:
            pose = executed.odom_pose
            slip = np.abs(executed.odom_twist[picks, 1])
            pairs = picks[picks > 0]
            if pairs.size:
                dt = (executed.odom_t[pairs] - executed.odom_t[pairs - 1]) / NS
                step = pose[pairs] - pose[pairs - 1]
                middle = (pose[pairs, 2] + pose[pairs - 1, 2]) / 2.0
                lateral = -step[:, 0] * np.sin(middle) + step[:, 1] * np.cos(middle)
                ok = dt > 0
                slip = np.concatenate((slip, np.abs(lateral[ok] / dt[ok])))
            execution.slip_odom = float(np.max(slip))
            reference = plan.platform_at((executed.odom_t[picks] - execution.start_ns) / NS)
            if reference is not None:
                rates, heading = reference[1], pose[picks, 2]
                execution.slip_asked = float(np.max(np.abs(
                    -rates[:, 0] * np.sin(heading) + rates[:, 1] * np.cos(heading))))


# -- scene inputs ------------------------------------------------------------------------------


def obstacle_polygons(contents: BagContents, notes: list[str]) -> list[np.ndarray]:
    """Obstacles (K, 2) [m]: the planner's last obstacle markers (ns 'obstacles', static
    ones included), else the final state of /obstacles (ids upserted, < 3 points removes)."""
    planner_arrays = [m for m in contents.find(TOPIC_MARKERS)
                      if any(k.ns == "obstacles" or k.ns.startswith("plan_")
                             for k in m.msg.markers)]
    if planner_arrays:
        return [np.array([[p.x, p.y] for p in k.points[:-1]])
                for k in planner_arrays[-1].msg.markers
                if k.ns == "obstacles" and k.action == 0 and len(k.points) >= 4]
    polygons: dict[int, np.ndarray] = {}
    for message in contents.find(TOPIC_OBSTACLES):
        points = np.array([[p.x, p.y] for p in message.msg.polygon.polygon.points]).reshape(-1, 2)
        if len(points) < 3:
            polygons.pop(int(message.msg.polygon.id), None)
        else:
            polygons[int(message.msg.polygon.id)] = points
    return [polygons[k] for k in sorted(polygons)]


def requested_paths(contents: BagContents) -> list[tuple[int, np.ndarray]]:
    """Each /ee_path message: (receive time ns, waypoints (K, 3) [m])."""
    return [(m.log_time_ns, np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                                      for p in m.msg.poses]).reshape(-1, 3))
            for m in contents.find(TOPIC_EE_PATH)]


# -- the review --------------------------------------------------------------------------------


@dataclass
class Review:
    """Everything the tables and figures show; t0_ns is the bag's first message."""

    contents: BagContents
    robot: RobotParams
    t0_ns: int
    plans: list[RecordedPlan]
    requests: list[PlanRequest]
    events: list[RobotEvent]
    executed: Executed
    executions: list[Execution]
    obstacles: list[np.ndarray]
    ee_paths: list[tuple[int, np.ndarray]]
    missing: list[str]
    notes: list[str]

    def seconds(self, time_ns: int | None) -> float | None:
        return None if time_ns is None else (time_ns - self.t0_ns) / NS

    def plan_by_name(self, name: str | None) -> RecordedPlan | None:
        return next((p for p in self.plans if p.name == name), None)


def with_stubs(plans: list[RecordedPlan], requests: Sequence[PlanRequest],
               events: Sequence[RobotEvent]) -> list[RecordedPlan]:
    """The recorded plans plus a stub (no parts) for each plan the diagnostics name but the
    bag lacks the trajectories of, in publication order: executions still get a row."""
    known = {p.name for p in plans}
    stubs: dict[str, RecordedPlan] = {}
    mentions = [(r.outcome_ns, r.plan_name, number(r.values, KEY_DURATION)) for r in requests
                if r.plan_name and r.outcome_ns is not None]
    mentions += [(e.time_ns, e.plan, None) for e in events
                 if e.state in ("queued", "executing", "done", "preempted", "refused")]
    for time_ns, name, duration in mentions:
        stamp = plan_stamp(name or "")
        if stamp is None or name in known:
            continue
        stub = stubs.setdefault(name, RecordedPlan(stamp, time_ns))
        stub.published_ns = min(stub.published_ns, time_ns)
        stub.reported_duration = stub.reported_duration or duration
    return sorted(plans + list(stubs.values()), key=lambda p: (p.published_ns, p.stamp_ns))


def review(contents: BagContents, robot: RobotParams | None = None) -> Review:
    """Assemble the review of a read bag."""
    robot = robot or RobotParams()
    notes = list(contents.notes)
    missing = [t for t in EXPECTED_TOPICS if not contents.find(t)]
    plans = recorded_plans(contents, notes)
    all_statuses = statuses(contents)
    events = robot_events(all_statuses)
    requests = plan_requests(all_statuses)
    plans = with_stubs(plans, requests, events)
    executed = executed_motion(contents, robot, notes)
    bag_end = executed.last_ns()
    if bag_end is None and contents.message_count:
        bag_end = max(m[-1].log_time_ns for m in contents.messages.values() if m)
    runs = executions(plans, events, bag_end)
    for execution in runs:
        track(execution, executed, robot)
    return Review(contents, robot, contents.start_ns or 0, plans, requests, events, executed,
                  runs, obstacle_polygons(contents, notes), requested_paths(contents), missing,
                  notes)


# -- rows --------------------------------------------------------------------------------------


def plan_rows(r: Review) -> list[dict[str, Any]]:
    """One row per request (and per recorded plan no request names): request, source,
    plan, stamp_s, start_s, planning_s, generations, evaluations, torque (planner, via
    points), torque_samples, manipulability (planner), manipulability_samples (at the
    via-points, needs N), w_mean, cost, outcome. None where unknown."""
    rows = []
    named = set()
    for request in r.requests:
        plan = r.plan_by_name(request.plan_name)
        stamp = plan.stamp_ns if plan else plan_stamp(request.plan_name or "")
        named.add(request.plan_name)
        rows.append(_plan_row(r, plan, request, stamp))
    for plan in r.plans:
        if plan.name not in named:
            rows.append(_plan_row(r, plan, None, plan.stamp_ns))
    return rows


def _plan_row(r: Review, plan: RecordedPlan | None, request: PlanRequest | None,
              stamp: int | None) -> dict[str, Any]:
    values = request.values if request else {}
    via = integer(values, KEY_VIA_POINTS)
    return {
        "request": request.request if request else None,
        "source": request.source if request else None,
        "plan": plan.name if plan else (request.plan_name if request else None),
        "stamp_s": r.seconds(stamp),
        "start_s": r.seconds(request.started_ns) if request else None,
        "planning_s": request.planning_time if request else None,
        "generations": request.generations if request else None,
        "evaluations": integer(values, KEY_EVALUATIONS),
        "torque": number(values, KEY_TOTAL_TORQUE),
        "torque_samples": plan.total_torque() if plan else None,
        "manipulability": number(values, KEY_MANIPULABILITY),
        "manipulability_samples": plan.via_point_manipulability(r.robot, via)
        if plan and via else None,
        "w_mean": plan.mean_manipulability(r.robot) if plan else None,
        "cost": number(values, KEY_COST),
        "outcome": request.outcome if request else "recorded (no planner status)"
        if plan and plan.recorded else "named by the robot only",
    }


def execution_rows(r: Review) -> list[dict[str, Any]]:
    """One row per execution: plan, start_s, duration_s, preempted, end, samples, ee_max_m,
    ee_rms_m (recorded), their robot-reported values, slip_odom, slip_asked, slip_diag."""
    return [{
        "plan": e.plan.name,
        "start_s": r.seconds(e.start_ns),
        "duration_s": e.duration,
        "preempted": "yes" if e.preempted else "no",
        "end": e.end,
        "samples": e.samples if e.ee_max is not None else None,
        "ee_max_m": e.ee_max,
        "ee_rms_m": e.ee_rms,
        "diag_ee_max_m": number(e.diag, KEY_EE_MAX),
        "diag_ee_rms_m": number(e.diag, KEY_EE_RMS),
        "slip_odom_m_s": e.slip_odom,
        "slip_asked_m_s": e.slip_asked,
        "diag_slip_m_s": number(e.diag, KEY_SLIP),
    } for e in r.executions]
