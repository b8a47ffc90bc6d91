"""The demo's entry point (what `make demo` runs), across processes, and its bag read back."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from mobman_ros.nodes.recorder_node import DEFAULT_TOPICS

pytestmark = pytest.mark.integration

EXPECTED_TOPICS = set(DEFAULT_TOPICS)  # the recorder records every mobman topic


def _bag(output_dir: Path) -> Path:
    bags = [p for p in output_dir.iterdir() if p.is_dir() and (p / "metadata.yaml").exists()]
    assert len(bags) == 1, f"expected one bag in {output_dir}, found {bags}"
    return bags[0]


def _counts_rosbags(bag: Path) -> dict[str, int]:
    from rosbags.highlevel import AnyReader

    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        for connection, _, _ in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    return counts


def _counts_mcap(bag: Path) -> dict[str, int]:
    from mcap_ros2.reader import read_ros2_messages

    counts: dict[str, int] = {}
    for mcap in sorted(bag.glob("*.mcap")):
        for message in read_ros2_messages(str(mcap)):
            counts[message.channel.topic] = counts.get(message.channel.topic, 0) + 1
    return counts


def test_demo_records_the_whole_run_and_reviews_it(ros_env, tmp_path):
    """Exit 0 within its minute; the bag holds every topic, metadata counts equal what both
    readers decode, two plans were published and executed, and the figures exist."""
    run = subprocess.run(
        [sys.executable, "-m", "mobman_ros.demo", "--output-dir", str(tmp_path)],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    bag = _bag(tmp_path)
    metadata = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = {
        t["topic_metadata"]["name"]: t["message_count"]
        for t in metadata["topics_with_message_count"]
    }
    assert EXPECTED_TOPICS <= set(listed), EXPECTED_TOPICS - set(listed)
    assert _counts_rosbags(bag) == listed
    assert _counts_mcap(bag) == listed
    assert listed["/arm_trajectory"] == listed["/wheel_trajectory"] == 2  # two plans
    assert listed["/ee_path"] == 2
    for name in ("scene", "joints", "torques", "manipulability"):
        assert (bag / "review" / f"{name}.png").stat().st_size > 10_000
    assert "done" in run.stdout and "preempted" in run.stdout.lower()
    assert f"bag:     {bag}" in run.stdout


@pytest.mark.parametrize(
    ("wait_for", "signum", "code"),
    [
        ("executing plan", signal.SIGINT, 130),  # recording, planning done, robot moving
        ("mobman demo: domain", signal.SIGTERM, 143),  # the nodes are still starting
    ],
    ids=["sigint-executing", "sigterm-starting"],
)
def test_ctrl_c_stops_every_node_and_leaves_a_valid_bag(
    ros_env, tmp_path, wait_for, shutdown_failures, signum, code
):
    """A signal to the demo's process group (a terminal's Ctrl-C) while the robot executes,
    or SIGTERM while the nodes start: the demo exits 130 (143), every node stops cleanly,
    the bag is finished (both readers open it, counts match metadata.yaml), nothing prints a
    traceback and nothing is left running."""
    demo = subprocess.Popen(
        [sys.executable, "-m", "mobman_ros.demo", "--output-dir", str(tmp_path)],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        process_group=0,
    )
    deadline = time.monotonic() + 90
    seen = ""
    while time.monotonic() < deadline:
        line = demo.stdout.readline()
        seen += line
        if wait_for in line or not line:
            break
    if wait_for not in seen:
        demo.kill()
        pytest.fail(f"the demo never printed {wait_for!r}:\n{seen[-2000:]}")
    os.killpg(demo.pid, signum)
    out, _ = demo.communicate(timeout=90)
    assert demo.returncode == code, seen[-1000:] + out[-2000:]
    bag = _bag(tmp_path)
    metadata = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = {
        t["topic_metadata"]["name"]: t["message_count"]
        for t in metadata["topics_with_message_count"]
    }
    # a topic the recorder subscribed to but never heard (no plan yet when the signal came)
    # is listed with 0 messages; a reader that counts messages cannot see it
    assert _counts_mcap(bag) == {k: v for k, v in listed.items() if v}
    assert {k: v for k, v in _counts_rosbags(bag).items() if v} == {
        k: v for k, v in listed.items() if v
    }
    if signum == signal.SIGINT:
        assert listed.get("/arm_trajectory", 0) >= 1
    logs = {p.name: p.read_text(errors="replace") for p in tmp_path.glob("*_logs/*.log")}
    for name, text in {"demo output": seen + out, **logs}.items():
        found = shutdown_failures(text, "exited with")  # the demo's line for a node not exiting 0
        assert not found, f"{name} printed {found}:\n{text[-3000:]}"
    assert _nodes_in_domain(ros_env["ROS_DOMAIN_ID"]) == []


def _nodes_in_domain(domain: str) -> list[int]:
    """PIDs of mobman node processes still running with this ROS_DOMAIN_ID."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes()
            environ = (proc / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"mobman_ros.nodes" in cmdline and f"ROS_DOMAIN_ID={domain}".encode() in environ:
            found.append(int(proc.name))
    return found
