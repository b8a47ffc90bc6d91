"""Safe execution across processes: obstacles dropped on the route, ``~/stop``, an obstacle on
the robot (issue 10, "How we will know").

A planner (config/planner.yaml) and a fake robot (config/fake_robot.yaml) in one domain. Each
obstacle trial restarts the fake robot at the paper start, publishes the paper path, and at a
random time during the plan drops an axis-aligned square (side 0.6 to 1.2 m) centred on the
platform's route, 1 to 2.5 s ahead: the running plan's footprint would first touch it that
long after the drop (``draw_trial``). Checks per trial:

- the platform footprint from ``odom`` (every message from the drop on), swept between
  consecutive samples with the exact polygon test (:func:`swept_step_collisions`, no
  margin), never touches the obstacle;
- the trial ends with the robot either executing a detour to its end (``done``) or at rest
  after a stop plan (``stopped``), and the planner's safety diagnostic says which; the closest
  approach (footprint to obstacle distance over the odom samples) is recorded;
- removing the obstacle with no plan running replans nothing (the robot stays put).

``~/stop`` trials call the service at a random time during a plan: the robot is at rest by
the time the answer stated (odom and joint_states rates zero, pose constant after it), the
stop plan's samples keep the joint and torque bounds, and joint_states shows no position
jump; before the first, a path that cannot be planned is published while the plan runs: the
plan keeps running with a WARN. The last trial publishes an obstacle on the robot while it
moves: an ERROR emergency stop, the robot at rest, the planner alive. Figures go to
runs/stress/safe_execution*.json.
"""

from __future__ import annotations

import re
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PolygonInstanceStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from mobman_ros.core.geometry import ObstacleSet, footprint_corners
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.robot import ARM_JOINT_NAMES, RobotParams
from mobman_ros.core.scenario import load_scenario
from mobman_ros.core.sweep import swept_collisions, swept_step_collisions
from mobman_ros.core.trajectories import interpolate_quintic
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.qos import LATCHED
from mobman_ros.protocol import names as sn
from support.probe import LATCHED_IN

PLANNER, ROBOT = sn.PLANNER_NODE, sn.FAKE_ROBOT_NODE
PAPER_LINE = np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]])
START = np.array([3.163, -0.581])
NS = 1_000_000_000
ROBOT_PARAMS = RobotParams()
L, W = ROBOT_PARAMS.platform_length, ROBOT_PARAMS.platform_width


class Rig:
    """The two nodes, a probe on their outputs, and helpers."""

    def __init__(self, start_node, probe_for, config_dir) -> None:
        self.config_dir = config_dir
        self.start_node = start_node
        for _ in range(5):  # a domain of our own: other test runs may pick the same one
            self.planner = start_node(
                "mobman_ros.nodes.planner_node",
                ["--params-file", str(config_dir / "planner.yaml")],
            )
            self.robot = self._start_robot()
            self.probe = probe_for(self.planner)
            time.sleep(2.0)
            if not self.strangers():
                break
            self.planner.stop()
            self.robot.stop()
        else:
            pytest.fail(f"every domain tried was shared with other nodes: {self.strangers()}")
        p = self.probe
        p.subscribe("/diagnostics", DiagnosticArray)
        p.subscribe("odom", Odometry)
        p.subscribe("joint_states", JointState)
        p.subscribe("base_trajectory", MultiDOFJointTrajectory, LATCHED_IN)
        p.subscribe("arm_trajectory", JointTrajectory, LATCHED_IN)
        p.subscribe("wheel_trajectory", JointTrajectory, LATCHED_IN)
        p.subscribe("stop_plans", Header, LATCHED_IN)
        self.path_pub = p.publisher("ee_path", PathMsg)
        self.obstacle_pub = p.publisher("obstacles", PolygonInstanceStamped, LATCHED)
        # the first sample on a new publisher can take a second to be delivered: warm it up
        mark = self.mark()
        self.publish_obstacle(999, square(np.array([50.0, 50.0]), 1.0))
        self.wait_status(lambda s: "obstacle id 999 set" in s.message, mark, 20.0)
        mark = self.mark()
        self.publish_obstacle(999, None)
        self.wait_status(lambda s: "obstacle id 999 removed" in s.message, mark, 20.0)

    def strangers(self) -> list[str]:
        """Nodes in our domain that are not ours (another test run in the same domain)."""
        ours = {PLANNER, ROBOT, self.probe.node.get_name()}
        return sorted(set(self.probe.node.get_node_names()) - ours)

    def check_alone(self) -> None:
        """Fail (with the reason) when another process publishes odom in our domain."""
        count = self.probe.node.count_publishers("odom")
        if count != 1 or self.strangers():
            self.fail(f"domain shared: {count} odom publishers, other nodes {self.strangers()}")

    def _start_robot(self):
        return self.start_node(
            "mobman_ros.nodes.fake_robot_node",
            ["--params-file", str(self.config_dir / "fake_robot.yaml")],
            env=self.planner.env,
        )

    def restart_robot(self) -> None:
        """A fresh fake robot at the paper start; returns once the planner hears it there and
        no plan it published is still under way (a detour of the trial before may run on in
        the planner's schedule: a path then would be a handover from it). "There": the
        planner's heartbeat states the pose of the last odom it heard; until it discovers the
        new robot, the old one's last state is still fresh (state_timeout), and a plan from it
        starts 0.4 m from the new robot, which refuses it (make test-repeat, 2026-12-15)."""
        self.robot.stop()
        self.robot = self._start_robot()
        self.probe.clear("odom")
        self.wait(lambda: self.at_start(), 30.0, "the restarted robot's odom at the start")
        mark = self.mark()
        self.wait_status(
            lambda s: (
                sn.PLANNER_STATE.matches(s.name)
                and s.message == "idle"
                and cv.status_values(s).get("robot_state") == "fresh"
                and cv.status_values(s).get("plan_executing") == "False"
                and planner_sees_start(cv.status_values(s))
            ),
            mark,
            60.0,
        )

    def at_start(self) -> bool:
        odom = self.probe.messages("odom")
        return bool(odom) and np.hypot(*(cv.odometry_pose(odom[-1])[:2] - START)) < 1e-6

    # diagnostics -------------------------------------------------------------------------
    def statuses(self, since: int = 0) -> list:
        return [s for d in self.probe.messages("/diagnostics") for s in d.status][since:]

    def mark(self) -> int:
        return len(self.statuses())

    def wait(self, predicate, timeout: float, what: str):
        found = self.probe.wait_for(predicate, timeout)
        if not found:
            self.fail(f"timed out after {timeout} s waiting for {what}")
        return found

    def wait_status(self, predicate, since: int = 0, timeout: float = 20.0):
        return self.wait(
            lambda: next((s for s in self.statuses(since) if predicate(s)), None),
            timeout,
            "a diagnostic",
        )

    def fail(self, message: str) -> None:
        recent = [f"{s.level!r} {s.name}: {s.message}" for s in self.statuses()[-25:]]
        logs = "\n".join(f"--- {n.name}\n{n.output()[-4000:]}" for n in (self.planner, self.robot))
        pytest.fail(f"{message}\nlast diagnostics:\n" + "\n".join(recent) + f"\n{logs}")

    def safety(self, since: int) -> list:
        return [s for s in self.statuses(since) if sn.PLANNER_SAFETY.matches(s.name)]

    def robot_events(self, since: int, state: str) -> list:
        return [
            s
            for s in self.statuses(since)
            if sn.is_robot(s.name) and cv.status_values(s).get("state") == state
        ]

    # actions -----------------------------------------------------------------------------
    def plan_paper_path(self) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Publish the paper path; the plan's stamp and its t, q, qd, qdd."""
        mark = self.mark()
        self.path_pub.publish(cv.path_msg(PAPER_LINE, "map"))
        status = self.wait_status(
            lambda s: (
                sn.PLANNER_PLANNING.matches(s.name)
                and ("published" in s.message or s.level == DiagnosticStatus.ERROR)
            ),
            mark,
            30.0,
        )
        assert status.level == DiagnosticStatus.OK, status.message
        name = cv.status_values(status)["plan"]
        return (*self.plan_parts(name),)

    def plan_parts(self, name: str):
        def parts():
            found = {}
            for topic in ("base_trajectory", "arm_trajectory", "wheel_trajectory"):
                for msg in self.probe.messages(topic):
                    if cv.stamp_text(cv.time_ns(msg.header.stamp)) == name:
                        found[topic] = msg
            return found if len(found) == 3 else None

        found = self.wait(parts, 10.0, f"the parts of plan {name}")
        arm = cv.joint_trajectory_arrays(found["arm_trajectory"], ARM_JOINT_NAMES)
        base = cv.base_trajectory_arrays(found["base_trajectory"])
        q, qd, qdd = cv.whole_body_motion(base, arm)
        stamp = cv.time_ns(found["arm_trajectory"].header.stamp)
        return stamp, arm.t, q, qd, qdd, arm, found

    def publish_obstacle(self, obstacle_id: int, polygon: np.ndarray | None) -> None:
        points = np.zeros((0, 2)) if polygon is None else polygon
        self.obstacle_pub.publish(cv.polygon_msg(points, obstacle_id, "map"))

    def wait_at_rest(self, since_ns: int, timeout: float = 20.0) -> int:
        """Wait until odom shows the robot not moving for 0.5 s after ``since_ns``; returns the
        stamp from which it rests."""

        def resting():
            odom = [m for m in self.probe.messages("odom") if cv.time_ns(m.header.stamp) > since_ns]
            if len(odom) < 2:
                return None
            still = [
                abs(m.twist.twist.linear.x) + abs(m.twist.twist.angular.z) == 0.0 for m in odom
            ]
            k = len(still)
            while k > 0 and still[k - 1]:
                k -= 1
            if k == len(still):
                return None
            first = cv.time_ns(odom[k].header.stamp) if k < len(odom) else None
            if first is None or cv.time_ns(odom[-1].header.stamp) - first < NS // 2:
                return None
            return first

        return self.wait(resting, timeout, "the robot at rest")


def planner_sees_start(values: dict[str, str]) -> bool:
    """The planner's state heartbeat puts the robot at START (to the printed precision)."""
    if "robot_x" not in values:
        return False
    offset = np.array([float(values["robot_x"]), float(values["robot_y"])]) - START
    return float(np.hypot(*offset)) < 1e-3


def odom_poses(messages, from_ns: int) -> tuple[np.ndarray, np.ndarray]:
    chosen = [m for m in messages if cv.time_ns(m.header.stamp) >= from_ns]
    t = np.array([cv.time_ns(m.header.stamp) for m in chosen])
    poses = np.array([cv.odometry_pose(m) for m in chosen]).reshape(-1, 3)
    poses[:, 2] = np.unwrap(poses[:, 2])
    return t, poses


def distance_to(polygon: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Distance (S,) from the footprint at each pose to a convex polygon (0 when they touch)."""
    corners = footprint_corners(poses[:, :2], poses[:, 2], L, W)  # (S, 4, 2)

    def point_edges(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        # points (S, P, 2), edges a, b (S, E, 2) -> min distance (S,)
        d = b - a
        rel = points[:, :, None, :] - a[:, None, :, :]
        u = np.clip(np.sum(rel * d[:, None], -1) / np.sum(d * d, -1)[:, None], 0.0, 1.0)
        gap = rel - u[..., None] * d[:, None]
        return np.min(np.hypot(gap[..., 0], gap[..., 1]), axis=(1, 2))

    obstacle = np.broadcast_to(polygon, (poses.shape[0],) + polygon.shape)
    gap = np.minimum(
        point_edges(corners, obstacle, np.roll(obstacle, -1, axis=1)),
        point_edges(obstacle, corners, np.roll(corners, -1, axis=1)),
    )
    touching = ObstacleSet([polygon]).collides(poses[:, :2], poses[:, 2], L, W)
    return np.where(touching, 0.0, gap)


def square(center: np.ndarray, side: float) -> np.ndarray:
    h = side / 2.0
    x, y = center
    return np.array([[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y + h]])


def draw_trial(rng, t, q, qd, qdd, earliest: float) -> tuple[float, float, float, np.ndarray, int]:
    """Drop time (s from the plan's stamp), lead (s), side (m), the square and the draws.

    "Ahead by the lead": the square is centred on P's route, at the first point of the route
    where the running plan's footprint (swept, no margin) would first touch it ``lead`` s
    after the drop or later; drawn again when the route ends first or it touches the
    footprint swept so far. ``earliest``: the drop is after this (s from the stamp).
    """
    for draws in range(1, 200):
        lead = rng.uniform(1.0, 2.5)
        low, high = max(0.3, earliest), t[-1] - lead - 0.2
        if low >= high:
            continue
        drop = rng.uniform(low, high)
        side = rng.uniform(0.6, 1.2)
        rest = t > drop
        seg = [np.r_[drop, t[rest]]]
        seg += [a for a in interpolate_quintic(t, q, qd, qdd, seg[0])]
        for center_time in np.arange(drop + lead, t[-1], 0.05):
            center = interpolate_quintic(t, q, qd, qdd, np.array([center_time]))[0][0, :2]
            polygon = square(center, side)
            obstacles = ObstacleSet([polygon])
            hit = swept_collisions(obstacles, *seg, L, W).first_contact()
            if hit is None or hit <= drop + 0.05:
                break  # touching already, or past the route's end: draw again
            if hit - drop >= lead:
                return drop, hit - drop, side, polygon, draws
    raise AssertionError("no obstacle ahead of the robot could be drawn")


def sleep_until(stamp_ns: int) -> None:
    time.sleep(max(0.0, (stamp_ns - time.time_ns()) / NS))


def obstacle_trial(rig: Rig, rng, index: int, trial: dict) -> None:
    if index > 0:
        rig.restart_robot()
    # drawn on the paper plan beforehand (drawing takes time); the robot executes that plan
    expected = rig.paper_plan
    drop, lead, side, polygon, draws = draw_trial(
        rng, expected.t, expected.q, expected.qd, expected.qdd, 0.3
    )
    stamp, t, q, qd, qdd, _, _ = rig.plan_paper_path()
    np.testing.assert_allclose(q, expected.q, atol=1e-4)
    if time.time_ns() > stamp + int(drop * NS) - NS // 20:
        rig.fail(f"trial {index}: the test was too slow to drop the obstacle {drop:.2f} s in")
    trial.update(drop_s=drop, lead_s=lead, side_m=side, draws=draws)
    obstacle_id = 100 + index
    sleep_until(stamp + int(drop * NS))
    mark = rig.mark()
    dropped_ns = time.time_ns()
    rig.publish_obstacle(obstacle_id, polygon)
    first = rig.wait_status(lambda s: sn.PLANNER_SAFETY.matches(s.name), mark, 10.0)
    decided = next(
        cv.time_ns(d.header.stamp)
        for d in rig.probe.messages("/diagnostics")
        if any(x is first for x in d.status)
    )
    trial["decision_after_drop_s"] = (decided - dropped_ns) / NS
    trial["first_decision"] = cv.status_values(first).get("action")
    trial["first_reason"] = first.message
    # the trial ends when the robot rests (a stop, or the end of a detour)
    rest_from = rig.wait_at_rest(dropped_ns, 30.0)
    time.sleep(0.2)
    decisions = [cv.status_values(s).get("action") for s in rig.safety(mark)]
    stopped = rig.robot_events(mark, "stopped")
    done = rig.robot_events(mark, "done")
    detoured = any(
        cv.status_values(s).get("action") == "detour" and s.level == DiagnosticStatus.OK
        for s in rig.safety(mark)
    )
    if stopped:
        trial["outcome"] = "at rest (stop plan)"
        last_stop = [s for s in rig.safety(mark) if "stop_stamp_ns" in cv.status_values(s)][-1]
        trial["stated_rest_after_drop_s"] = (stop_rest_ns(last_stop) - dropped_ns) / NS
        assert_at_rest_from(rig, stop_rest_ns(last_stop))
    elif detoured and done:
        trial["outcome"] = "detour executed"
    else:
        rig.fail(f"trial {index}: neither a stop nor an executed detour: {decisions}")
    trial["decisions"] = decisions
    # the footprint from odom, swept between samples (exact polygon test), never touches it
    rig.check_alone()
    times, poses = odom_poses(rig.probe.messages("odom"), dropped_ns - NS // 10)
    assert poses.shape[0] > 20, poses.shape
    hits = swept_step_collisions(ObstacleSet([polygon]), poses, L, W, 0.0)
    trial["odom_samples"] = int(poses.shape[0])
    trial["overlapping_steps"] = int(hits.sum())
    trial["closest_approach_m"] = float(distance_to(polygon, poses).min())
    trial["rest_from_s_after_drop"] = (rest_from - dropped_ns) / NS
    if hits.any():
        rig.fail(f"trial {index}: the footprint touched the obstacle: {trial}")
    # with no plan running, removing the obstacle replans nothing
    mark = rig.mark()
    before = cv.odometry_pose(rig.probe.messages("odom")[-1])
    rig.publish_obstacle(obstacle_id, None)
    idle = rig.wait_status(lambda s: sn.PLANNER_SAFETY.matches(s.name), mark, 10.0)
    assert cv.status_values(idle).get("action") == "idle", idle.message
    time.sleep(0.5)
    assert not [s for s in rig.statuses(mark) if "published" in s.message]
    after = cv.odometry_pose(rig.probe.messages("odom")[-1])
    np.testing.assert_allclose(after, before, atol=1e-12)


STOP_ANSWER = re.compile(
    r"stop plan (\d+\.\d+) published: at rest in ([\d.]+) s \(at (\d+)\.(\d+)\) at x=([-\d.]+) "
    r"y=([-\d.]+)"
)


def stop_trial(rig: Rig, rng, index: int, trial: dict) -> None:
    rig.restart_robot()
    stamp, t, q, qd, qdd, _, _ = rig.plan_paper_path()
    at = rng.uniform(0.2, t[-1] - 0.3)
    trial["stop_at_s"] = at
    # an obstacle far from the route first: the running plan is left alone
    mark = rig.mark()
    rig.publish_obstacle(50, square(np.array([20.0, 20.0]), 1.0))
    keep = rig.wait_status(lambda s: sn.PLANNER_SAFETY.matches(s.name), mark, 10.0)
    assert cv.status_values(keep).get("action") == "keep going", keep.message
    mark = rig.mark()
    rig.publish_obstacle(50, None)
    rig.wait_status(lambda s: sn.PLANNER_SAFETY.matches(s.name), mark, 10.0)
    assert not rig.probe.messages("stop_plans") or all(
        cv.time_ns(h.stamp) < stamp for h in rig.probe.messages("stop_plans")
    )
    if index == 0:  # a replan that fails while the plan runs: it keeps running, a WARN
        mark = rig.mark()
        rig.path_pub.publish(cv.path_msg(np.array([[10.0, 10.0, 1.0], [11.0, 10.0, 1.0]]), "map"))
        keep = rig.wait_status(lambda s: sn.PLANNER_SAFETY.matches(s.name), mark, 20.0)
        assert keep.level == DiagnosticStatus.WARN, keep.message
        assert keep.message.startswith("keep going: the replan failed"), keep.message
        trial["failed_replan"] = keep.message
    sleep_until(stamp + int(at * NS))
    assert time.time_ns() < stamp + int((t[-1] - 0.2) * NS), "the plan was nearly over"
    mark = rig.mark()
    response = rig.probe.call(Trigger, f"/{PLANNER}/stop", Trigger.Request(), 10.0)
    answered_ns = time.time_ns()
    assert response is not None and response.success, response
    match = STOP_ANSWER.search(response.message)
    assert match, response.message
    trial["answer"] = response.message
    rest_ns = int(match.group(3)) * NS + int(match.group(4))
    trial["stated_rest_in_s"] = float(match.group(2))
    stop_name = match.group(1)
    _, st, sq, sqd, sqdd, arm, parts = rig.plan_parts(stop_name)
    # bounds at every sample of the stop plan: joints and torques (the published efforts)
    limits = ROBOT_PARAMS.arm_joint_limits
    assert np.all((sq[:, 3:] >= limits[:, 0]) & (sq[:, 3:] <= limits[:, 1]))
    wheels = cv.joint_trajectory_arrays(parts["wheel_trajectory"], ("right_wheel", "left_wheel"))
    effort = np.hstack((wheels.effort, arm.effort))
    ratio = np.max(np.abs(effort) / np.asarray(ROBOT_PARAMS.torque_limits))
    trial["peak_torque_ratio"] = float(ratio)
    assert ratio <= 1.0, ratio
    assert np.all(sqd[-1] == 0.0)
    # the robot rests from the stated time on: zero rates, constant pose
    poses = assert_at_rest_from(rig, rest_ns)
    trial["rest_pose_error_m"] = float(
        np.hypot(poses[0, 0] - float(match.group(5)), poses[0, 1] - float(match.group(6)))
    )
    assert trial["rest_pose_error_m"] < 0.01
    assert rig.robot_events(mark, "stopped"), "the fake robot did not report stopped"
    trial["answer_latency_s"] = (answered_ns - (stamp + int(at * NS))) / NS
    # no position jump on joint_states: each report follows from the previous one
    window = [
        m
        for m in rig.probe.messages("joint_states")
        if stamp <= cv.time_ns(m.header.stamp) <= rest_ns + NS // 2
    ]
    peak = np.max(np.abs(np.vstack((qdd[:, 3:], sqdd[:, 3:]))), axis=0)
    wheel_peak = 2.0 * np.max(np.abs(wheels.accelerations), axis=0) + 50.0
    trial["joint_state_max_jump"] = check_continuity(window, np.r_[peak, wheel_peak])


def assert_at_rest_from(rig: Rig, rest_ns: int) -> np.ndarray:
    """odom and joint_states stamped from ``rest_ns`` on (0.5 s of them) show zero rates and a
    constant pose; returns those odom poses."""
    rig.wait(
        lambda: any(
            cv.time_ns(m.header.stamp) > rest_ns + NS // 2 for m in rig.probe.messages("odom")
        ),
        20.0,
        "odom after the stated rest time",
    )
    late = [m for m in rig.probe.messages("odom") if cv.time_ns(m.header.stamp) >= rest_ns]
    joints = [
        m for m in rig.probe.messages("joint_states") if cv.time_ns(m.header.stamp) >= rest_ns
    ]
    assert late and joints
    moving = [m for m in late if m.twist.twist.linear.x != 0.0 or m.twist.twist.angular.z != 0.0]
    assert not moving, f"{len(moving)} odom messages after the stated rest time still move"
    assert all(not np.any(np.array(m.velocity)) for m in joints)
    poses = np.array([cv.odometry_pose(m) for m in late])
    assert np.ptp(poses, axis=0).max() == 0.0
    return poses


def stop_rest_ns(status) -> int:
    """When a safety diagnostic's stop plan comes to rest (ns), from its values."""
    values = cv.status_values(status)
    return int(values["stop_stamp_ns"]) + int(float(values["rest_in_s"]) * NS)


def check_continuity(messages, peak_acceleration) -> float:
    """|p_k - (p_k-1 + v_k-1 dt)| <= peak dt^2 + 0.2 mm for every pair of joint_states; the
    largest excess ratio seen (<= 1)."""
    worst = 0.0
    for a, b in zip(messages, messages[1:], strict=False):
        dt = (cv.time_ns(b.header.stamp) - cv.time_ns(a.header.stamp)) / NS
        error = np.abs(np.array(b.position) - (np.array(a.position) + np.array(a.velocity) * dt))
        bound = peak_acceleration * dt * dt + 2e-4
        worst = max(worst, float(np.max(error / bound)))
        assert np.all(error <= bound), (error, bound)
    return worst


def on_robot_trial(rig: Rig, trial: dict) -> None:
    rig.restart_robot()
    stamp, t, q, qd, qdd, _, _ = rig.plan_paper_path()
    sleep_until(stamp + int(1.5 * NS))
    pose = cv.odometry_pose(rig.probe.messages("odom")[-1])
    mark = rig.mark()
    sent = time.time_ns()
    # 2 m a side round the last odom pose: still under the footprint (1.4 x 1.0 m) after the
    # robot has gone on 1.3 m, at about 1 m/s here, while odom, the obstacle and the
    # planner's decision travel on a loaded machine (0.6 m once missed it by the decision)
    rig.publish_obstacle(99, square(pose[:2], 2.0))
    status = rig.wait_status(lambda s: sn.PLANNER_SAFETY.matches(s.name), mark, 10.0)
    trial["decision"] = cv.status_values(status).get("action")
    trial["reason"] = status.message
    assert status.level == DiagnosticStatus.ERROR and "emergency stop" in status.message, (
        status.message
    )
    rest_ns = stop_rest_ns(status)
    trial["stated_rest_after_s"] = (rest_ns - sent) / NS
    assert_at_rest_from(rig, rest_ns)
    assert rig.robot_events(mark, "stopped"), "the fake robot did not report stopped"
    assert rig.planner.alive() and rig.robot.alive()
    assert rig.probe.call(Trigger, f"/{PLANNER}/cancel", Trigger.Request(), 10.0) is not None
    mark = rig.mark()
    rig.publish_obstacle(99, None)
    rig.wait_status(lambda s: sn.PLANNER_SAFETY.matches(s.name), mark, 10.0)


def run(start_node, probe_for, figures, config_dir, name, obstacles, stops, seed) -> None:
    out = figures(name)
    rng = np.random.default_rng(seed)
    paper = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")  # config/planner.yaml
    paper_plan = plan_scenario(paper.with_changes(method="general")).plan  # the node's method
    out.update(seed=seed, obstacle_trials=[], stop_trials=[])
    rig = Rig(start_node, probe_for, config_dir)
    rig.paper_plan = paper_plan
    rig.wait_status(lambda s: cv.status_values(s).get("robot_state") == "fresh", 0, 30.0)
    for i in range(obstacles):
        trial: dict = {"index": i}
        out["obstacle_trials"].append(trial)
        obstacle_trial(rig, rng, i, trial)
    for i in range(stops):
        trial = {"index": i}
        out["stop_trials"].append(trial)
        stop_trial(rig, rng, i, trial)
    trial = {}
    out["on_robot"] = trial
    on_robot_trial(rig, trial)
    outcomes = [t["outcome"] for t in out["obstacle_trials"]]
    out["detours"] = outcomes.count("detour executed")
    out["stops"] = outcomes.count("at rest (stop plan)")
    out["overlapping_steps"] = sum(t["overlapping_steps"] for t in out["obstacle_trials"])
    out["closest_approach_m"] = min(t["closest_approach_m"] for t in out["obstacle_trials"])
    out["crashes"] = int(not rig.planner.alive()) + int(not rig.robot.alive())
    assert out["crashes"] == 0
    assert out["detours"] + out["stops"] == obstacles


@pytest.mark.integration
def test_three_obstacles_a_stop_and_an_obstacle_on_the_robot(
    start_node, probe_for, figures, config_dir
):
    run(start_node, probe_for, figures, config_dir, "safe_execution_fast", 3, 1, seed=10)


@pytest.mark.stress
def test_twenty_obstacles_five_stops_and_an_obstacle_on_the_robot(
    start_node, probe_for, figures, config_dir
):
    run(start_node, probe_for, figures, config_dir, "safe_execution", 20, 5, seed=11)
