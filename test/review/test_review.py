"""mobman-review on bags built here with the project's BagWriter and rclpy-serialized messages.

The run: two real core plans (the paper's mixed scenario, a small GA), the second handed
over from the first at 2 s and preempting it; a robot that follows the plans' reference
exactly, with a known end-effector error and a known sideways speed injected into what it
publishes; planner and robot diagnostics with the nodes' status names and keys. The review's
printed figures must equal the values computed here from the plans and the injections.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import re
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.image import imread
from rclpy.serialization import serialize_message
from visualization_msgs.msg import MarkerArray

from mobman_ros.core.handover import scenario_from_state, state_at
from mobman_ros.core.kinematics import forward_kinematics, manipulability
from mobman_ros.core.plan import Plan
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES, RobotParams
from mobman_ros.core.scenario import load_scenario
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.executable_plan import ExecutablePlan
from mobman_ros.nodes.execution import PlanFollower
from mobman_ros.protocol import names as sn
from mobman_ros.protocol.levels import Level
from mobman_ros.protocol.records import (
    GenerationProgress,
    PlanPublished,
    Record,
    RequestFailed,
    RequestStopped,
    text_values,
)
from mobman_ros.recording.bag_writer import BagWriter
from mobman_ros.review import figures
from mobman_ros.review.bag_reader import BagContents, BagMessage
from mobman_ros.review.cli import main
from mobman_ros.review.diagnostics import Status
from mobman_ros.review.diagnostics import statuses as statuses_of
from mobman_ros.review.planner_requests import plan_requests
from mobman_ros.review.topics import EXPECTED_TOPICS

# The names the nodes publish in a namespace (the review matches them by suffix).
PLANNER_NODE = sn.fully_qualified_name("/robot1", sn.PLANNER_NODE)
PLANNER_STATUS = sn.PLANNER_PLANNING.full_name(PLANNER_NODE)  # /robot1/mobman_planner: planning
ROBOT_NODE = sn.fully_qualified_name("/robot1", sn.FAKE_ROBOT_NODE)
ROBOT_STATUS = sn.ROBOT_EXECUTION.full_name(ROBOT_NODE)
NS = 1_000_000_000
T0 = 1_700_000_000_000_000_000  # the run's first message [ns since epoch]
STAMP_A = T0 + 1 * NS  # plan A runs from here
HANDOVER_S = 2.0  # plan B takes over this long after A's stamp
STAMP_B = STAMP_A + int(HANDOVER_S * NS)
RATE_NS = NS // 50  # robot state at 50 Hz
PHASE_NS = 7_000_000  # state times never coincide with a stamp
END_NS = T0 + 7 * NS
SLIP_WINDOW = (STAMP_A + NS // 2, STAMP_A + NS)  # odom says 5 cm/s sideways in here
INJECTED_SLIP = 0.05  # m/s
OBSTACLE = np.array([[0.0, -2.0], [1.0, -2.0], [1.0, -1.2], [0.0, -1.2]])
ROBOT = RobotParams()
# What the robot "reports" in the synthetic run (arbitrary, distinct from the recorded ones).
DIAG_A = {"ee_error_max_m": 0.0125, "ee_error_rms_m": 0.0081, "slip_max_m_s": 0.0003}
DIAG_B = {"ee_error_max_m": 0.0021, "ee_error_rms_m": 0.0020, "slip_max_m_s": 0.0002}


# -- the two plans ------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Run:
    plan_a: Plan
    plan_b: Plan
    wall_a: float
    wall_b: float
    history_a: list[dict[str, float]]
    history_b: list[dict[str, float]]
    path_b: np.ndarray


@pytest.fixture(scope="module")
def run(config_dir: Path) -> Run:
    scenario = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")
    scenario = scenario.with_changes(
        ga=dataclasses.replace(scenario.ga, generations=4, population_size=12, seed=1)
    )
    a = plan_scenario(scenario)
    q, qd, _ = state_at(a.plan, HANDOVER_S)
    path_b = np.array([forward_kinematics(ROBOT, q), [-1.8, 2.2, 1.8]])
    b = plan_scenario(scenario_from_state(scenario, q, path_b, qd=qd, duration=3.0))
    assert a.plan is not None and b.plan is not None, (a.message, b.message)
    return Run(a.plan, b.plan, a.wall_time_s, b.wall_time_s, a.plan.history, b.plan.history, path_b)


# -- writing a bag ------------------------------------------------------------------------------


class BagBuilder:
    """Messages in log-time order into a BagWriter; topics registered on first use."""

    def __init__(self, bag_dir: Path, skip: tuple[str, ...] = (), chunk_size: int = 1 << 20):
        self.writer = BagWriter(bag_dir, chunk_size=chunk_size)
        self.skip = skip
        self.items: list[tuple[int, str, Any]] = []

    def add(self, log_ns: int, topic: str, msg: Any) -> None:
        if topic not in self.skip:
            self.items.append((log_ns, topic, msg))

    def finish(self) -> Path:
        for log_ns, topic, msg in sorted(self.items, key=lambda item: item[0]):
            module = type(msg).__module__.split(".")[0]
            self.writer.add_topic(topic, f"{module}/msg/{type(msg).__name__}")
            self.writer.write(topic, serialize_message(msg), log_ns)
        self.writer.finish()
        return self.writer.path


def status_array(
    stamp: int, name: str, node: str, level: Level | str, message: str, values: dict[str, Any]
) -> Any:
    level = Level[level] if isinstance(level, str) else level  # "OK" as the review reads it
    status = cv.diagnostic_status(name, level, message, values, node)
    return cv.diagnostic_array(stamp, [status])


def add_plan(bag: BagBuilder, plan: Plan, stamp: int, log_ns: int) -> None:
    bag.add(log_ns, "/base_trajectory", cv.base_trajectory_msg(plan, stamp, "map"))
    bag.add(log_ns, "/planned_path", cv.planned_path_msg(plan, stamp, "map"))
    bag.add(log_ns + 1, "/arm_trajectory", cv.arm_trajectory_msg(plan, stamp, "map"))
    bag.add(log_ns + 2, "/wheel_trajectory", cv.wheel_trajectory_msg(plan, ROBOT, stamp, "map"))
    markers = cv.obstacle_markers({"1": OBSTACLE}, "map", log_ns)
    markers += cv.plan_markers(plan, ROBOT, "map", stamp)
    bag.add(log_ns + 3, "/markers", MarkerArray(markers=markers))


def add_planner_statuses(
    bag: BagBuilder,
    request: int,
    source: str,
    history: list[dict],
    start_ns: int,
    every: int,
    outcome: dict[str, Any],
) -> None:
    """Progress statuses (every ``every``-th generation, as the 10 Hz throttle would) as
    the planner writes them (protocol records), then the outcome."""
    for k, record in enumerate(history):
        if k % every:
            continue
        t = start_ns + (k + 1) * 10_000_000
        progress = GenerationProgress(
            request=request,
            generation=record["generation"],
            best_cost=record["best_cost"],
            mean_cost=record["mean_cost"],
            best_so_far=record["best_so_far"],
            total_torque=1.0,
            manipulability_sum=1.0,
            valid=12,
            evaluations=record["evaluations"],
            elapsed_s=(k + 1) * 0.01,
        )
        bag.add(t, "/diagnostics", planning_status(t, progress))
    t = start_ns + (len(history) + 1) * 10_000_000
    if "reason" in outcome:
        final: Record = RequestFailed(request, source, outcome["reason"])
    else:
        final = PlanPublished(request=request, source=source, **outcome)
    bag.add(t, "/diagnostics", planning_status(t, final))


def planning_status(stamp: int, record: Record) -> Any:
    """The planner's ``planning`` status of ``record``."""
    values = record.to_values()
    return status_array(stamp, PLANNER_STATUS, PLANNER_NODE, record.LEVEL, record.message, values)


def outcome_values(plan: Plan, stamp: int, wall: float, **extra: Any) -> dict[str, Any]:
    return {
        "plan": cv.stamp_text(stamp),
        "start": "robot state",
        "starts_in_s": 0.4,
        "duration_s": plan.duration,
        "total_torque": float(plan.metrics["total_torque"]),
        "manipulability_sum": float(plan.metrics["manipulability_sum"]),
        "cost": float(plan.metrics["cost"]),
        "generations": len(plan.history),
        "evaluations": plan.history[-1]["evaluations"],
        "wall_time_s": wall,
        "obstacles": 1,
        **extra,
    }


def active_state(run: Run, t_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """q, qd (6,), tau (5,) and the actuator order of the plan the robot follows at t."""
    plan, stamp = (run.plan_b, STAMP_B) if t_ns >= STAMP_B else (run.plan_a, STAMP_A)
    elapsed = float(np.clip((t_ns - stamp) / NS, 0.0, plan.duration))
    q, qd, _ = state_at(plan, elapsed)
    tau = np.array([np.interp(elapsed, plan.t, plan.tau[:, j]) for j in range(5)])
    return q, qd, tau, plan.t


def ee_offset(t_ns: int, tick: int) -> float:
    """The injected end-effector error (m, along z) at a state sample."""
    if STAMP_A < t_ns < STAMP_B:
        return 0.004 if tick % 2 == 0 else 0.012
    if t_ns > STAMP_B:
        return 0.002
    return 0.0


def state_times() -> np.ndarray:
    return np.arange(T0 + PHASE_NS, END_NS, RATE_NS, dtype=np.int64)


def build_run_bag(
    run: Run, bag_dir: Path, skip: tuple[str, ...] = (), chunk_size: int = 1 << 20
) -> Path:
    bag = BagBuilder(bag_dir, skip, chunk_size)
    bag.add(T0, "/obstacles", cv.polygon_msg(OBSTACLE, 1, "map", T0))
    path_a = np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]])
    bag.add(T0 + 1, "/ee_path", cv.path_msg(path_a, "map", T0))
    add_planner_statuses(
        bag,
        1,
        "ee_path",
        run.history_a,
        T0 + 10_000_000,
        1,
        outcome_values(run.plan_a, STAMP_A, run.wall_a, via_points=20),
    )
    add_plan(bag, run.plan_a, STAMP_A, T0 + NS // 2)
    bag.add(STAMP_A + NS, "/ee_path", cv.path_msg(run.path_b, "map", STAMP_A + NS))
    history_b = {
        "history_best_cost": tuple(r["best_cost"] for r in run.history_b),
        "history_mean_cost": tuple(r["mean_cost"] for r in run.history_b),
    }
    add_planner_statuses(
        bag,
        2,
        "ee_path",
        run.history_b,
        STAMP_A + NS + 1,
        2,
        outcome_values(run.plan_b, STAMP_B, run.wall_b, **history_b),
    )
    add_plan(bag, run.plan_b, STAMP_B, STAMP_B - NS // 5)
    add_planner_statuses(bag, 3, "replan", [], STAMP_B + 2 * NS, 1, {"reason": "no feasible plan"})
    for tick, t in enumerate(state_times()):
        t = int(t)
        q, qd, tau, _ = active_state(run, t)
        c, s = math.cos(q[2]), math.sin(q[2])
        lateral = INJECTED_SLIP if SLIP_WINDOW[0] < t < SLIP_WINDOW[1] else 0.0
        odom = cv.odometry_msg(t, "map", "base_link", q[:3], [qd[0] * c + qd[1] * s, qd[2]])
        odom.twist.twist.linear.y = lateral
        bag.add(t, "/odom", odom)
        bag.add(
            t,
            "/joint_states",
            cv.joint_state_msg(
                t,
                ARM_JOINT_NAMES + WHEEL_JOINT_NAMES,
                np.concatenate((q[3:], [0.0, 0.0])),
                np.concatenate((qd[3:], [0.0, 0.0])),
                np.concatenate((tau[2:5], tau[0:2])),
            ),
        )
        ee = cv.ee_pose_msg(ROBOT, q, t, "map")
        ee.pose.position.z += ee_offset(t, tick)
        bag.add(t, "/ee_pose", ee)
        if tick % 25 == 0:  # the robot's own markers share /markers
            bag.add(t, "/markers", MarkerArray(markers=cv.robot_markers(ROBOT, q, "map", t)))
    a, b = cv.stamp_text(STAMP_A), cv.stamp_text(STAMP_B)
    for t, level, state, message, values in (
        (STAMP_A + 5_000_000, "OK", "executing", f"executing plan {a}", {"plan": a}),
        (
            STAMP_B + 5_000_000,
            "WARN",
            "preempted",
            f"preempted plan {a} by plan {b}",
            {"plan": a, "by": b, **DIAG_A},
        ),
        (STAMP_B + 5_000_001, "OK", "executing", f"executing plan {b}", {"plan": b}),
        (STAMP_B + 3 * NS + 15_000_000, "OK", "done", f"done plan {b}", {"plan": b, **DIAG_B}),
    ):
        bag.add(
            t,
            "/diagnostics",
            status_array(t, ROBOT_STATUS, ROBOT_NODE, level, message, {"state": state, **values}),
        )
    return bag.finish()


@pytest.fixture(scope="module")
def run_bag(run: Run, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_run_bag(run, tmp_path_factory.mktemp("bags") / "run", chunk_size=16 * 1024)


# -- reading what mobman-review prints ---------------------------------------------------------


def review(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    status = main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.fixture(scope="module")
def full(run_bag: Path) -> tuple[int, str, str]:
    """mobman-review of the whole run, figures to the default <bag>/review/ (run once)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main([str(run_bag)])
    return status, out.getvalue(), err.getvalue()


def table(out: str, title: str) -> list[dict[str, str]]:
    """The rows of the printed table under the line ``title`` (cells split on 2+ spaces)."""
    lines = out.splitlines()
    start = lines.index(title) + 1
    block = []
    for line in lines[start:]:
        if not line.strip():
            break
        block.append(re.split(r"\s{2,}", line.strip()))
    header, rows = block[0], block[1:]
    assert all(len(r) == len(header) for r in rows), block
    return [dict(zip(header, r, strict=True)) for r in rows]


def by(rows: list[dict[str, str]], key: str, value: str) -> dict[str, str]:
    matches = [r for r in rows if r[key] == value]
    assert len(matches) == 1, (key, value, rows)
    return matches[0]


def close(text: str, expected: float, rel: float = 5e-6) -> bool:
    """A printed number (6 significant digits) equals ``expected``."""
    return float(text) == pytest.approx(expected, rel=rel, abs=1e-12)


def window_offsets(start: int, end: int, done: bool) -> np.ndarray:
    """The injected errors of the state samples in an execution's turn: (start, end), and
    for a plan that ran to its end also the first sample after it."""
    times = state_times()
    offsets = np.array([ee_offset(int(t), k) for k, t in enumerate(times)])
    inside = (times > start) & (times < end)
    picks = np.flatnonzero(inside)
    if done:
        picks = np.append(picks, np.flatnonzero(times >= end)[0])
    return offsets[picks]


# -- tests ----------------------------------------------------------------------------------------


def test_printed_plan_figures_equal_the_values_computed_from_the_plans(
    run: Run, full: tuple[int, str, str]
) -> None:
    status, out, err = full
    assert status == 0 and err == ""
    assert "missing topic" not in out
    plans = table(out, "plans")
    assert [r["request"] for r in plans] == ["1", "2", "3"]
    for request, plan, stamp, wall in (
        ("1", run.plan_a, STAMP_A, run.wall_a),
        ("2", run.plan_b, STAMP_B, run.wall_b),
    ):
        row = by(plans, "request", request)
        assert row["plan"] == cv.stamp_text(stamp) and row["outcome"] == "published"
        assert row["source"] == "ee_path"
        assert close(row["stamp_s"], (stamp - T0) / NS, rel=1e-9)
        assert float(row["start_s"]) < float(row["stamp_s"])
        assert float(row["planning_s"]) == pytest.approx(wall, abs=5e-4)
        assert int(row["generations"]) == len(plan.history)
        assert int(row["evaluations"]) == plan.history[-1]["evaluations"]
        for column, key in (
            ("torque", "total_torque"),
            ("manip", "manipulability_sum"),
            ("cost", "cost"),
        ):
            assert close(row[column], plan.metrics[key])  # as the planner reported it
        # From the recorded samples: eq 21's torque integral and eq 20's w over time.
        torque = np.trapezoid(np.einsum("sk,sk->s", plan.tau, plan.tau), plan.t)
        assert close(row["torque_samples"], torque)
        w_mean = np.trapezoid(plan.manipulability, plan.t) / plan.duration
        assert close(row["w_mean"], w_mean)
        # The samples' figures are the via-point figures up to sampling.
        assert float(row["torque_samples"]) == pytest.approx(plan.metrics["total_torque"], rel=0.02)
    via = [
        manipulability(ROBOT, state_at(run.plan_a, t)[0])
        for t in np.linspace(0.0, run.plan_a.duration, 20)
    ]
    row_a = by(plans, "request", "1")
    assert close(row_a["manip_samples"], float(np.sum(via)))
    assert close(row_a["manip_samples"], run.plan_a.metrics["manipulability_sum"], rel=1e-3)
    assert by(plans, "request", "2")["manip_samples"] == "-"  # no via_points reported
    failed = by(plans, "request", "3")
    assert failed["outcome"] == "failed: no feasible plan" and failed["plan"] == "-"
    assert failed["torque"] == "-" and failed["source"] == "replan"


def test_printed_tracking_error_and_slip_equal_what_was_injected(
    run: Run, full: tuple[int, str, str]
) -> None:
    status, out, _ = full
    assert status == 0
    runs = table(out, "executions")
    a, b = cv.stamp_text(STAMP_A), cv.stamp_text(STAMP_B)
    assert [r["plan"] for r in runs] == [a, b]
    row_a, row_b = by(runs, "plan", a), by(runs, "plan", b)
    assert row_a["preempted"] == "yes" and row_a["end"] == f"preempted by {b}"
    assert row_b["preempted"] == "no" and row_b["end"] == "done"
    assert close(row_a["duration_s"], HANDOVER_S, rel=1e-9)
    assert close(row_b["duration_s"], run.plan_b.duration, rel=1e-9)
    for row, start, end, done in (
        (row_a, STAMP_A, STAMP_B, False),
        (row_b, STAMP_B, STAMP_B + int(run.plan_b.duration * NS), True),
    ):
        offsets = window_offsets(start, end, done)
        assert int(row["samples"]) == offsets.size
        assert close(row["ee_max_mm"], 1000 * offsets.max(), rel=1e-6)
        assert close(row["ee_rms_mm"], 1000 * math.sqrt(np.mean(offsets**2)), rel=1e-6)
    assert float(row_a["ee_max_mm"]) == pytest.approx(12.0)
    # What the robot said is printed beside what the recording shows.
    for row, diag in ((row_a, DIAG_A), (row_b, DIAG_B)):
        assert close(row["diag_ee_max_mm"], 1000 * diag["ee_error_max_m"])
        assert close(row["diag_ee_rms_mm"], 1000 * diag["ee_error_rms_m"])
        assert close(row["diag_slip_m_s"], diag["slip_max_m_s"])
    assert close(row_a["slip_m_s"], INJECTED_SLIP)  # odom's sideways speed, injected
    assert float(row_b["slip_m_s"]) < 0.01  # consecutive odom poses: the plan's own slip
    for row in (row_a, row_b):  # valid plans ask for (almost) no sideways speed
        assert float(row["slip_asked_m_s"]) < 0.01


def test_each_png_exists_with_its_pixel_size_and_is_not_blank(
    run_bag: Path, full: tuple[int, str, str]
) -> None:
    status, out, _ = full
    assert status == 0
    out_dir = run_bag / "review"  # the default
    expected = {
        figures.SCENE_FILE: "scene",
        figures.JOINTS_FILE: "joints",
        figures.TORQUES_FILE: "torques",
        figures.MANIPULABILITY_FILE: "manipulability",
        "convergence_request_1.png": "convergence",
        "convergence_request_2.png": "convergence",
    }
    assert sorted(p.name for p in out_dir.glob("*.png")) == sorted(expected)
    for name, kind in expected.items():
        image = imread(out_dir / name)
        width, height = figures.pixel_size(kind)
        assert image.shape[:2] == (height, width), name
        ink = np.mean(np.any(image[..., :3] < 0.9, axis=-1))  # share of non-white pixels
        assert 0.01 < ink < 0.9, (name, ink)
        assert f"  {name}" in out
    assert "skipped" not in out
    summary = json.loads((out_dir / "summary.json").read_text())
    assert [p["request"] for p in summary["plans"]] == [1, 2, 3]
    assert summary["executions"][0]["ee_max_m"] == pytest.approx(0.012)


def test_a_bag_missing_topics_still_reviews_and_names_each_missing_topic(
    run: Run, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = build_run_bag(run, tmp_path / "partial", skip=("/odom", "/diagnostics"))
    status, out, err = review([str(bag)], capsys)
    assert status == 0 and err == ""
    missing = [line for line in out.splitlines() if line.startswith("missing topic")]
    assert [line.split()[2].rstrip(":") for line in missing] == ["/odom", "/diagnostics"]
    # Still computed from the recording: the plans' samples and the tracking error.
    plans = table(out, "plans")
    assert [r["plan"] for r in plans] == [cv.stamp_text(STAMP_A), cv.stamp_text(STAMP_B)]
    assert all(r["torque"] == "-" and r["torque_samples"] != "-" for r in plans)
    runs = table(out, "executions")
    assert float(runs[0]["ee_max_mm"]) == pytest.approx(12.0)
    assert runs[0]["slip_m_s"] == "-" and runs[0]["diag_ee_max_mm"] == "-"
    drawn = sorted(p.name for p in (bag / "review").glob("*.png"))
    assert drawn == sorted(
        [figures.SCENE_FILE, figures.JOINTS_FILE, figures.TORQUES_FILE, figures.MANIPULABILITY_FILE]
    )
    skipped = [line for line in out.splitlines() if line.startswith("skipped:")]
    assert any("convergence" in line and "/diagnostics is missing" in line for line in skipped)
    assert any("joints.png" in line and "/odom" in line for line in skipped)


def test_without_trajectories_the_diagnostics_and_odometry_still_fill_the_tables(
    run: Run, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    skip = ("/arm_trajectory", "/wheel_trajectory", "/base_trajectory", "/planned_path", "/ee_pose")
    bag = build_run_bag(run, tmp_path / "no_plans", skip=skip)
    status, out, _ = review([str(bag)], capsys)
    assert status == 0
    missing = [
        line.split()[2].rstrip(":") for line in out.splitlines() if line.startswith("missing topic")
    ]
    assert missing == [
        "/ee_pose",
        "/arm_trajectory",
        "/wheel_trajectory",
        "/base_trajectory",
        "/planned_path",
    ]
    row = by(table(out, "plans"), "request", "1")
    assert close(row["torque"], run.plan_a.metrics["total_torque"])
    assert row["torque_samples"] == "-" and row["w_mean"] == "-"
    # The executions are known from the robot's statuses and timed by the plans' stamps.
    runs = table(out, "executions")
    row_a, row_b = (
        by(runs, "plan", cv.stamp_text(STAMP_A)),
        by(runs, "plan", cv.stamp_text(STAMP_B)),
    )
    assert row_a["preempted"] == "yes" and close(row_a["duration_s"], HANDOVER_S, rel=1e-9)
    assert close(row_b["duration_s"], run.plan_b.duration, rel=1e-9)  # planner's duration_s
    assert row_a["ee_max_mm"] == "-"  # no plan to compare with
    assert close(row_a["diag_ee_max_mm"], 1000 * DIAG_A["ee_error_max_m"])
    assert close(row_a["slip_m_s"], INJECTED_SLIP)  # from odom alone
    drawn = {p.name for p in (bag / "review").glob("*.png")}
    assert {
        figures.SCENE_FILE,
        figures.JOINTS_FILE,
        figures.TORQUES_FILE,
        figures.MANIPULABILITY_FILE,
        "convergence_request_1.png",
    } <= drawn
    skipped = [line for line in out.splitlines() if line.startswith("skipped:")]
    assert any(
        line.startswith(f"skipped: {figures.SCENE_FILE}: no planned paths") for line in skipped
    )


def test_an_empty_bag_reads_and_names_every_topic_missing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = BagBuilder(tmp_path / "empty").finish()
    status, out, _ = review([str(bag)], capsys)
    assert status == 0
    missing = [
        line.split()[2].rstrip(":") for line in out.splitlines() if line.startswith("missing topic")
    ]
    assert missing == list(EXPECTED_TOPICS)
    assert not list((bag / "review").glob("*.png"))


def test_a_bare_mcap_gives_the_same_review_as_its_bag(
    run_bag: Path,
    full: tuple[int, str, str],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    from_dir = full[1]
    bare = tmp_path / "copy.mcap"
    shutil.copy(next(run_bag.glob("*.mcap")), bare)
    status, from_file, _ = review([str(bare)], capsys)
    assert status == 0
    for title in ("plans", "executions"):
        assert table(from_file, title) == table(from_dir, title)
    assert (tmp_path / "copy_review" / figures.SCENE_FILE).is_file()


def test_a_truncated_mcap_still_reviews_what_was_written(
    run: Run,
    run_bag: Path,
    full: tuple[int, str, str],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    data = next(run_bag.glob("*.mcap")).read_bytes()
    cut = tmp_path / "killed.mcap"
    cut.write_bytes(data[: int(len(data) * 0.55)])
    status, out, err = review([str(cut)], capsys)
    assert status == 0 and err == ""
    assert "read linearly" in out
    count = int(re.search(r"(\d+) messages", out)[1])
    assert 0 < count < int(re.search(r"(\d+) messages", full[1])[1])
    # Plan A was published early, so its chunk survived: its figures are intact.
    row = by(table(out, "plans"), "request", "1")
    torque = np.trapezoid(np.einsum("sk,sk->s", run.plan_a.tau, run.plan_a.tau), run.plan_a.t)
    assert close(row["torque_samples"], torque)
    assert (tmp_path / "killed_review" / figures.SCENE_FILE).is_file()


@pytest.mark.parametrize(
    "make",
    [
        lambda d: d / "nothing_here",
        lambda d: (d / "no_mcap").mkdir() or d / "no_mcap",
        lambda d: (d / "text.mcap").write_text("not mcap") and d / "text.mcap",
    ],
)
def test_an_unreadable_path_exits_2_with_one_line(
    make: Callable[[Path], Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, out, err = review([str(make(tmp_path))], capsys)
    assert status == 2 and out == ""
    assert len(err.splitlines()) == 1 and err.startswith("mobman-review: error: ")


def test_recorded_tracking_agrees_with_what_the_fake_robot_reports(
    run: Run, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The fake robot's own follower (nodes.execution) drives the wheels: the review's
    figures from its published state match the figures it reports in its statuses."""
    bag = BagBuilder(tmp_path / "follower")
    plans = []
    for plan, stamp in ((run.plan_a, STAMP_A), (run.plan_b, STAMP_B)):
        add_plan(bag, plan, stamp, stamp - NS // 5)
        arm = cv.joint_trajectory_arrays(cv.arm_trajectory_msg(plan, stamp, "map"), ARM_JOINT_NAMES)
        wheels = cv.joint_trajectory_arrays(
            cv.wheel_trajectory_msg(plan, ROBOT, stamp, "map"), WHEEL_JOINT_NAMES
        )
        base = cv.base_trajectory_arrays(cv.base_trajectory_msg(plan, stamp, "map"))
        plans.append(ExecutablePlan(stamp, arm, wheels, base))
    follower = PlanFollower(ROBOT, run.plan_a.q[0], T0)
    for plan in plans:
        follower.offer(plan)
    for t in state_times():
        t = int(t)
        follower.step(t)
        state = follower.state
        bag.add(t, "/odom", cv.odometry_msg(t, "map", "base_link", state.pose, state.twist))
        bag.add(t, "/ee_pose", cv.ee_pose_msg(ROBOT, state.q, t, "map"))
        for event in follower.events:
            bag.add(
                t,
                "/diagnostics",
                status_array(
                    t,
                    ROBOT_STATUS,
                    ROBOT_NODE,
                    event.level,
                    event.message,
                    {"state": event.state, **event.values},
                ),
            )
        follower.events = []
    status, out, _ = review([str(bag.finish()), "--no-figures"], capsys)
    assert status == 0
    runs = table(out, "executions")
    assert [r["end"] for r in runs] == [f"preempted by {cv.stamp_text(STAMP_B)}", "done"]
    # The robot also tracks at the preemption instant, which it does not publish: the
    # preempted plan's figures differ by that one sample (measured: 0.5 % max, 2 % RMS).
    for row in runs:
        assert float(row["diag_ee_max_mm"]) > 0
        assert float(row["ee_max_mm"]) == pytest.approx(float(row["diag_ee_max_mm"]), rel=0.05)
        assert float(row["ee_rms_mm"]) == pytest.approx(float(row["diag_ee_rms_mm"]), rel=0.05)
        assert float(row["slip_asked_m_s"]) == pytest.approx(
            float(row["diag_slip_m_s"]), rel=0.05, abs=1e-6
        )


def test_odd_statuses_are_tolerated() -> None:
    """rclpy's bytes level as well as mcap-ros2's int level; planner statuses whose values
    make no record (missing figures, unknown outcome, no request id) are skipped."""
    array = status_array(T0, PLANNER_STATUS, PLANNER_NODE, "WARN", "request 7 x", {})
    assert isinstance(array.status[0].level, bytes)  # rclpy: byte fields are bytes
    contents = BagContents(
        Path("x"),
        (),
        messages={
            "/diagnostics": [
                BagMessage("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", T0, array)
            ]
        },
    )
    assert [s.level for s in statuses_of(contents)] == ["WARN"]
    cancelled = RequestStopped(7, "ee_path", "cancelled by ~/cancel")
    statuses = [
        Status(  # a progress status without its figures: not a record, skipped
            T0,
            "OK",
            PLANNER_STATUS,
            PLANNER_NODE,
            "request 7: generation 0",
            {"outcome": "progress", "request": "7", "generation": "0"},
        ),
        Status(
            T0 + 1,
            "WARN",
            PLANNER_STATUS,
            PLANNER_NODE,
            cancelled.message,
            text_values(cancelled.to_values()),
        ),
        Status(T0 + 2, "OK", PLANNER_STATUS, PLANNER_NODE, "no request id", {}),
        Status(T0 + 3, "OK", PLANNER_STATUS, PLANNER_NODE, "x", {"outcome": "maybe"}),
    ]
    (request,) = plan_requests(statuses)
    assert request.outcome == "stopped: cancelled by ~/cancel" and request.source == "ee_path"
    assert request.generations is None and request.planning_time is None
    assert request.history()["generation"].size == 0 and not request.history_complete
