"""SIGINT and SIGTERM end the planner and the fake robot cleanly at any moment.

The two nodes run in one process group of their own, as under a terminal (which sends its
Ctrl-C to the whole group), and the signal goes to the group with ``os.killpg``. Moments:
idle, while the planner runs a long GA (publishing progress from its worker thread), and
while the robot executes a plan. Each node must exit 0 within its deadline with none of
the shutdown failures of issue 11 in its output. (The recorder: test/recording; the demo:
test/demo.)
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg

from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol import names as sn
from support.probe import GraphProbe

pytestmark = pytest.mark.integration

PAPER_PATH = np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]])
STOP_S = 20.0  # generous: a GA generation of the big population takes about a second
# A GA that runs for minutes: its worker thread publishes progress when the signal comes.
LONG_GA = ["-p", "ga.population_size:=20000", "-p", "ga.generations:=1000"]


def assert_clean_exit(process: subprocess.Popen, log: Path, name: str, failures) -> None:
    """Exit status 0 within STOP_S and no shutdown failure (``failures`` fixture) in the log."""
    try:
        code = process.wait(STOP_S)
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGUSR1)  # lifecycle.run_node: every thread's stack
        time.sleep(1.0)
        process.kill()
        process.wait(5)
        pytest.fail(f"{name} still ran {STOP_S} s after the signal:\n{log.read_text()[-3000:]}")
    text = log.read_text(errors="replace")
    assert code == 0, f"{name} exited {code}:\n{text[-3000:]}"
    found = failures(text, "KeyboardInterrupt")
    assert not found, f"{name} printed {found}:\n{text[-3000:]}"


class Group:
    """Planner and fake robot in one new process group (as a terminal runs them)."""

    def __init__(self, env: dict[str, str], repo: Path, planner_args: list[str]) -> None:
        config = repo / "config"
        self.logs: dict[str, Path] = {}
        self.processes: dict[str, subprocess.Popen] = {}
        for name, module, args in (
            (
                "planner",
                "planner_node",
                ["--params-file", str(config / "planner.yaml")] + planner_args,
            ),
            ("fake_robot", "fake_robot_node", ["--params-file", str(config / "fake_robot.yaml")]),
        ):
            fd, log = tempfile.mkstemp(prefix=f"{name}_", suffix=".log")
            self.logs[name] = Path(log)
            first = not self.processes
            self.processes[name] = subprocess.Popen(
                [sys.executable, "-m", f"mobman_ros.nodes.{module}", "--ros-args", *args],
                env=env,
                cwd=repo,
                stdout=fd,
                stderr=subprocess.STDOUT,
                process_group=0 if first else self.processes["planner"].pid,
            )
            os.close(fd)
        self.pgid = self.processes["planner"].pid
        self.probe = GraphProbe(int(env["ROS_DOMAIN_ID"]))
        self.probe.subscribe("/diagnostics", DiagnosticArray)

    def status(self, predicate, timeout: float = 60.0):
        def find():
            for msg in self.probe.messages("/diagnostics"):
                for status in msg.status:
                    if predicate(status.name, status.message):
                        return status
            return None

        found = self.probe.wait_for(find, timeout, period=0.05)
        if found is None:
            logs = {n: p.read_text()[-2000:] for n, p in self.logs.items()}
            pytest.fail(f"no matching diagnostic in {timeout} s; logs: {logs}")
        return found

    def publish_path(self) -> None:
        publisher = self.probe.publisher("ee_path", PathMsg)
        publisher.publish(cv.path_msg(PAPER_PATH, "map", time.time_ns()))

    def close(self) -> None:
        self.probe.close()
        for process in self.processes.values():
            if process.poll() is None:
                process.kill()
                process.wait(5)
        for log in self.logs.values():
            log.unlink(missing_ok=True)


@pytest.mark.parametrize(
    ("moment", "signum"),
    [
        ("idle", signal.SIGINT),
        ("planning", signal.SIGINT),
        ("planning", signal.SIGTERM),
        ("executing", signal.SIGTERM),
    ],
)
def test_a_signal_to_the_group_stops_planner_and_robot_cleanly(
    ros_env, repo_root, shutdown_failures, moment, signum
):
    group = Group(ros_env, repo_root, LONG_GA if moment == "planning" else [])
    try:
        group.status(lambda name, _m: sn.ROBOT_EXECUTION.matches(name))
        group.status(lambda name, _m: sn.PLANNER_STATE.matches(name))
        if moment == "planning":
            group.publish_path()
            group.status(lambda name, m: sn.PLANNER_PLANNING.matches(name) and "generation" in m)
        elif moment == "executing":
            group.publish_path()
            group.status(
                lambda name, m: sn.ROBOT_EXECUTION.matches(name) and m.startswith("executing")
            )
        os.killpg(group.pgid, signum)
        for name, process in group.processes.items():
            assert_clean_exit(process, group.logs[name], name, shutdown_failures)
    finally:
        group.close()
