"""Fixtures for the hardening tests: node processes with memory readings, probes, figures.

- ``start_node(module, ros_args)`` starts ``python -m module --ros-args ...`` in a fresh ROS
  domain (conftest's ``make_ros_env``), stdout and stderr in a log file; the process is
  stopped (SIGINT, then SIGKILL) at the end of the test. :class:`NodeProcess` reads its
  resident memory (``VmRSS`` of ``/proc/<pid>/status``) and counts lines in its log.
- ``probe_for(node)`` is a :class:`support.probe.GraphProbe` in that node's domain.
- ``figures(name)`` is a dict the test fills; it is written to ``runs/stress/<name>.json``
  (``MOBMAN_STRESS_DIR`` overrides the folder) when the test ends, passed or failed, and
  ``test/stress/report.py`` prints every such file as the ``make stress`` table.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from support.probe import GraphProbe

STOP_TIMEOUT_S = 10.0


class LogCounter:
    """Counts lines matching each of ``patterns`` in a growing log file, reading only what
    was appended since the last :meth:`update` (so polling it often stays cheap)."""

    def __init__(self, path: Path, patterns: dict[str, str]) -> None:
        self._path = path
        self._regexes = {k: re.compile(v) for k, v in patterns.items()}
        self._offset = 0
        self._partial = b""
        self.counts = dict.fromkeys(patterns, 0)

    def update(self) -> dict[str, int]:
        with open(self._path, "rb") as stream:
            stream.seek(self._offset)
            data = stream.read()
        self._offset += len(data)
        *lines, self._partial = (self._partial + data).split(b"\n")
        for raw in lines:
            line = raw.decode(errors="replace")
            for key, regex in self._regexes.items():
                if regex.search(line):
                    self.counts[key] += 1
        return self.counts


class NodeProcess:
    """One node process; ``domain_id`` is its ROS domain."""

    def __init__(self, module: str, ros_args: list[str], env: dict[str, str], cwd: Path) -> None:
        self.name = module.rsplit(".", 1)[-1]
        self.domain_id = int(env["ROS_DOMAIN_ID"])
        self.env = env
        self.log_path = Path(tempfile.mkstemp(prefix=f"stress_{self.name}_", suffix=".log")[1])
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.process = subprocess.Popen(
            [sys.executable, "-m", module, "--ros-args", *ros_args],
            env=env,
            cwd=cwd,
            stdout=self._log,
            stderr=subprocess.STDOUT,
        )

    @property
    def pid(self) -> int:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.poll() is None

    def rss_mb(self) -> float:
        """Resident set size (MB) from /proc/<pid>/status."""
        text = Path(f"/proc/{self.pid}/status").read_text()
        return int(re.search(r"^VmRSS:\s+(\d+) kB", text, re.M).group(1)) / 1024.0

    def output(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def count(self, pattern: str) -> int:
        """Lines of the log matching the regular expression ``pattern``."""
        regex = re.compile(pattern)
        return sum(1 for line in self.output().splitlines() if regex.search(line))

    def counter(self, patterns: dict[str, str]) -> LogCounter:
        """A :class:`LogCounter` of this node's log from its current end on."""
        self._log.flush()
        counter = LogCounter(self.log_path, patterns)
        counter._offset = self.log_path.stat().st_size
        return counter

    def wait_for_line(self, pattern: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.count(pattern):
                return True
            if not self.alive():
                return False
            time.sleep(0.05)
        return False

    def stop(self, signum: int = signal.SIGINT) -> int | None:
        if self.alive():
            self.process.send_signal(signum)
            try:
                self.process.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(STOP_TIMEOUT_S)
        self._log.close()
        return self.process.returncode


def clean_fastdds_shm() -> None:
    """SIGKILL leaves Fast DDS shared-memory segments behind; remove the orphaned ones."""
    fastdds = shutil.which("fastdds", path=str(Path(sys.executable).parent))
    if fastdds is not None:
        subprocess.run([fastdds, "shm", "clean"], capture_output=True, timeout=30, check=False)


@pytest.fixture
def clean_shm() -> Callable[[], None]:
    """:func:`clean_fastdds_shm`, for tests that SIGKILL a node."""
    return clean_fastdds_shm


@pytest.fixture
def start_node(make_ros_env, repo_root) -> Iterator[Callable[..., NodeProcess]]:
    """Factory ``start_node(module, ros_args, env=None) -> NodeProcess``; a fresh domain per
    call unless ``env`` (another node's ``.env``) is given."""
    started: list[NodeProcess] = []

    def start(module: str, ros_args: list[str], env: dict[str, str] | None = None):
        if env is None:
            env = make_ros_env()
            env["OPENBLAS_NUM_THREADS"] = "1"
            env["PYTHONPATH"] = os.pathsep.join(
                filter(None, [str(repo_root), env.get("PYTHONPATH")])
            )
        node = NodeProcess(module, ros_args, env, repo_root)
        started.append(node)
        return node

    yield start
    for node in started:
        node.stop()


@pytest.fixture
def probe_for() -> Iterator[Callable[[NodeProcess], GraphProbe]]:
    """Factory: a GraphProbe in a node's domain, closed at the end of the test."""
    probes: list[GraphProbe] = []

    def make(node: NodeProcess) -> GraphProbe:
        probe = GraphProbe(node.domain_id, name=f"stress_probe_{len(probes)}")
        probes.append(probe)
        return probe

    yield make
    for probe in probes:
        probe.close()


def stress_dir(repo_root: Path) -> Path:
    return Path(os.environ.get("MOBMAN_STRESS_DIR", repo_root / "runs" / "stress"))


@pytest.fixture
def figures(repo_root, request) -> Iterator[Callable[[str], dict]]:
    """Factory ``figures(name) -> dict``: written as JSON to runs/stress/<name>.json at the
    end of the test, with the test's id, marker set and outcome."""
    made: dict[str, dict] = {}

    def make(name: str) -> dict:
        made[name] = {}
        return made[name]

    yield make
    folder = stress_dir(repo_root)
    folder.mkdir(parents=True, exist_ok=True)
    report = getattr(request.node, "rep_call", None)
    outcome = "passed" if report is not None and report.passed else "failed"
    for name, values in made.items():
        record = {
            "test": request.node.nodeid,
            "stress": request.node.get_closest_marker("stress") is not None,
            "outcome": outcome,
            "written": time.strftime("%Y-%m-%d %H:%M:%S"),
            **values,
        }
        (folder / f"{name}.json").write_text(json.dumps(record, indent=1, default=float))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Keep the call phase's report on the item, so ``figures`` knows the outcome."""
    outcome = yield
    report = outcome.get_result()
    if report.when == "call":
        item.rep_call = report
