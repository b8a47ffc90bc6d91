"""Fixtures for the hardening tests: node processes with memory readings, probes, figures.

- ``start_node(module, ros_args)`` starts ``python -m module --ros-args ...`` in a fresh ROS
  domain (conftest's ``make_ros_env``), stdout and stderr in a log file; the process is
  stopped (SIGINT, then SIGKILL) at the end of the test. :class:`support.processes.NodeProcess`
  reads its resident memory (``VmRSS`` of ``/proc/<pid>/status``) and counts lines in its log.
- ``probe_for(node)`` is a :class:`support.probe.GraphProbe` in that node's domain.
- ``figures(name)`` is a dict the test fills; it is written to ``runs/stress/<name>.json``
  (``MOBMAN_STRESS_DIR`` overrides the folder) when the test ends, passed or failed, and
  ``test/stress/report.py`` prints every such file as the ``make stress`` table.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from support.probe import GraphProbe
from support.processes import NodeProcess, clean_fastdds_shm, node_environment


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
            env = node_environment(make_ros_env(), repo_root)
        node = NodeProcess(module, ros_args, env, repo_root, log_prefix="stress_")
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
