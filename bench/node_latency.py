"""Planner node latency and fake robot tracking, measured across processes.

``python -m bench.node_latency [--count 20]`` (from the repository root) starts
``planner_node`` with ``config/planner.yaml`` (the paper's mixed scenario) in its own ROS
domain and, from this process:

1. publishes the paper path ``count`` times, each once the previous plan has ended (so each
   plan starts from rest, from the start parameters, as the paper's), and times publishing
   the path to receiving all three trajectories (arm, wheel, base) of its plan;
2. times ``~/replan`` answers while a slow (2000-generation) plan runs;
3. starts ``fake_robot_node`` (config/fake_robot.yaml), sends the paper path once more and
   reports the executed end-effector tracking error and slip.

Prints a readable summary, then the figures as one JSON line (the last line).
About 2 minutes for 20 runs: each paper plan executes for 5 s before the next is sent.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol import names as sn
from mobman_ros.protocol.records import Outcome

ROOT = Path(__file__).resolve().parents[1]
# test/support/ holds the probe the tests use too (under pytest: pyproject.toml's pythonpath).
sys.path.insert(0, str(ROOT / "test"))
from support.probe import LATCHED_IN, GraphProbe  # noqa: E402

PAPER_LINE = np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]])
TRAJECTORIES = {
    "arm_trajectory": JointTrajectory,
    "wheel_trajectory": JointTrajectory,
    "base_trajectory": MultiDOFJointTrajectory,
}
NS = 1_000_000_000


def start_node(module: str, params: str, env: dict[str, str], log_dir: Path) -> subprocess.Popen:
    log = open(log_dir / f"{module.rsplit('.', 1)[-1]}.log", "w")  # noqa: SIM115
    return subprocess.Popen(
        [sys.executable, "-m", module, "--ros-args", "--params-file", str(ROOT / params)],
        env=env,
        cwd=ROOT,
        stdout=log,
        stderr=subprocess.STDOUT,
    )


def statuses(probe: GraphProbe) -> list:
    return [s for d in probe.messages("/diagnostics") for s in d.status]


def wait_status(probe: GraphProbe, predicate, since: int, timeout: float = 30.0):
    found = probe.wait_for(
        lambda: next((s for s in statuses(probe)[since:] if predicate(s)), None),
        timeout,
        period=0.001,
    )
    if found is None:
        raise RuntimeError(
            "no matching diagnostic: " + str([s.message for s in statuses(probe)[-5:]])
        )
    return found


def arrival(probe: GraphProbe, known: set[int], timeout: float = 30.0) -> tuple[int, int]:
    """(stamp, time the last of the three trajectories of a new stamp arrived, ns)."""

    def complete():
        times: dict[int, list[int]] = {}
        for topic in TRAJECTORIES:
            for received, msg in probe.received(topic):
                stamp = cv.time_ns(msg.header.stamp)
                if stamp not in known:
                    times.setdefault(stamp, []).append(received)
        done = [(s, max(t)) for s, t in times.items() if len(t) == len(TRAJECTORIES)]
        return done[0] if done else None

    result = probe.wait_for(complete, timeout, period=0.0005)
    if result is None:
        raise RuntimeError("the trajectories did not arrive")
    return result


def measure(count: int) -> dict[str, object]:
    env = dict(os.environ)
    domain = int(env.get("MOBMAN_BENCH_DOMAIN", 100 + os.getpid() % 100))
    env.update(
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        OPENBLAS_NUM_THREADS="1",
    )
    env.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="mobman_bench_log_"))
    env.pop("ROS_LOCALHOST_ONLY", None)
    log_dir = Path(tempfile.mkdtemp(prefix="mobman_bench_"))
    nodes = [start_node("mobman_ros.nodes.planner_node", "config/planner.yaml", env, log_dir)]
    probe = GraphProbe(domain, "mobman_bench")
    try:
        for topic, msg_type in TRAJECTORIES.items():
            probe.subscribe(topic, msg_type, LATCHED_IN)
        probe.subscribe("/diagnostics", DiagnosticArray)
        publisher = probe.publisher("ee_path", PathMsg, wait_s=20.0)
        if probe.call(Trigger, f"/{sn.PLANNER_NODE}/replan", Trigger.Request(), 20.0) is None:
            raise RuntimeError("the planner did not come up")
        path = cv.path_msg(PAPER_LINE, "map")
        latencies, wall_times, known, idle_at = [], [], set(), 0
        for _ in range(count):
            time.sleep(max(0.0, (idle_at - time.time_ns()) / NS + 0.05))
            mark = len(statuses(probe))
            sent = time.time_ns()
            publisher.publish(path)
            stamp, received = arrival(probe, known)
            known.add(stamp)
            latencies.append((received - sent) / 1e6)
            status = wait_status(probe, lambda s: cv.status_outcome(s) == Outcome.PUBLISHED, mark)
            values = cv.status_values(status)
            assert values["start"] == "start parameters", values
            wall_times.append(float(values["wall_time_s"]) * 1e3)
            idle_at = stamp + int(float(values["duration_s"]) * NS)

        # ~/replan while a slow plan runs (each call supersedes the running request)
        set_generations(probe, 2000)
        time.sleep(max(0.0, (idle_at - time.time_ns()) / NS + 0.05))
        mark = len(statuses(probe))
        publisher.publish(path)
        wait_status(probe, lambda s: cv.status_outcome(s) == Outcome.PROGRESS, mark)
        answers = []
        for _ in range(10):
            started = time.perf_counter()
            response = probe.call(Trigger, f"/{sn.PLANNER_NODE}/replan", Trigger.Request(), 10.0)
            answers.append((time.perf_counter() - started) * 1e3)
            assert response is not None and response.success
            time.sleep(0.1)
        probe.call(Trigger, f"/{sn.PLANNER_NODE}/cancel", Trigger.Request(), 10.0)
        set_generations(probe, 40)

        # tracking: the fake robot executes the paper plan
        nodes.append(
            start_node("mobman_ros.nodes.fake_robot_node", "config/fake_robot.yaml", env, log_dir)
        )
        wait_status(probe, lambda s: cv.status_values(s).get("robot_state") == "fresh", 0, 30.0)
        time.sleep(max(0.0, (idle_at - time.time_ns()) / NS + 0.05))
        mark = len(statuses(probe))
        publisher.publish(path)
        status = wait_status(probe, lambda s: cv.status_outcome(s) == Outcome.PUBLISHED, mark)
        plan = cv.status_values(status)["plan"]
        done = cv.status_values(
            wait_status(
                probe,
                lambda s: sn.ROBOT_EXECUTION.matches(s.name) and "done plan " + plan in s.message,
                mark,
            )
        )
    finally:
        probe.close()
        for node in nodes:
            node.send_signal(signal.SIGINT)
        for node in nodes:
            try:
                node.wait(10)
            except subprocess.TimeoutExpired:
                node.kill()
    return {
        "runs": count,
        "latency_ms_median": statistics.median(latencies),
        "latency_ms_min": min(latencies),
        "latency_ms_max": max(latencies),
        "planner_wall_time_ms_median": statistics.median(wall_times),
        "replan_answer_ms_median": statistics.median(answers),
        "replan_answer_ms_max": max(answers),
        "ee_error_max_mm": float(done["ee_error_max_m"]) * 1e3,
        "ee_error_rms_mm": float(done["ee_error_rms_m"]) * 1e3,
        "slip_max_mm_s": float(done["slip_max_m_s"]) * 1e3,
    }


def set_generations(probe: GraphProbe, generations: int) -> None:
    parameter = Parameter("ga.generations", value=generations).to_parameter_msg()
    request = SetParameters.Request(parameters=[parameter])
    response = probe.call(SetParameters, f"/{sn.PLANNER_NODE}/set_parameters", request, 10.0)
    assert response is not None and response.results[0].successful


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.node_latency", description=__doc__)
    parser.add_argument("--count", type=int, default=20, help="paper plans to time (20)")
    figures = measure(parser.parse_args(argv).count)
    print(
        f"ee_path -> arm, wheel and base trajectories in another process, paper_mixed, "
        f"{figures['runs']} runs: median {figures['latency_ms_median']:.0f} ms "
        f"(min {figures['latency_ms_min']:.0f}, max {figures['latency_ms_max']:.0f}); "
        f"planning itself {figures['planner_wall_time_ms_median']:.0f} ms (median)"
    )
    print(
        f"~/replan answer while a plan runs: median {figures['replan_answer_ms_median']:.1f} ms, "
        f"max {figures['replan_answer_ms_max']:.1f} ms (10 calls, client included)"
    )
    print(
        f"fake robot executing the paper plan: end-effector error max "
        f"{figures['ee_error_max_mm']:.2f} mm, RMS {figures['ee_error_rms_mm']:.2f} mm; "
        f"slip max {figures['slip_max_mm_s']:.3f} mm/s"
    )
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
