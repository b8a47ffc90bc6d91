"""The recorder node as a process: what is published is what is in the bag.

Each test starts ``python -m mobman_ros.nodes.recorder_node`` in its own ROS domain
(conftest's ``ros_env``), publishes from this process in that domain, stops the recorder
(SIGINT, SIGTERM or SIGKILL) and reads the bag back with rosbags and mcap-ros2-support.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Path as PathMsg
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from mobman_ros.nodes.recorder_node import (
    MIN_SUBSCRIPTION_DEPTH,
    offered_qos_from_profile,
    subscription_qos,
)
from mobman_ros.recording.offered_qos import DURATION_INFINITE_NS, OfferedQos
from mobman_ros.recording.recovery import iter_recovered_messages, recover_bag
from support.bags import mcap_summary, read_ros2_messages
from support.processes import clean_fastdds_shm

TIMEOUT_S = 30.0  # discovery alone can take seconds on a loaded machine
LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)
STREAM = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def publisher_node(ros_env: dict[str, str]) -> Iterator[Node]:
    """A node of this test process in the domain of ``ros_env`` (the recorder's)."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("recorder_test_publisher", context=context)
    yield node
    node.destroy_node()
    context.try_shutdown()


class Recorder:
    """A recorder process writing one bag under ``out_dir``."""

    def __init__(
        self,
        env: dict[str, str],
        out_dir: Path,
        log_dir: Path,
        params: tuple[str, ...] = (),
        ignore_sigint: bool = False,
    ) -> None:
        self.out_dir = out_dir
        self.log_path = log_dir / "recorder.log"
        args = [
            sys.executable,
            "-m",
            "mobman_ros.nodes.recorder_node",
            "--ros-args",
            "-p",
            f"output_dir:={out_dir}",
        ]
        for param in params:
            args += ["-p", param]
        preexec: Callable[[], object] | None = None
        if ignore_sigint:  # as `recorder &` in a non-interactive shell starts it

            def preexec() -> object:
                return signal.signal(signal.SIGINT, signal.SIG_IGN)

        self._log = open(self.log_path, "wb")  # noqa: SIM115 (closed in stop)
        self.process = subprocess.Popen(
            args,
            env=env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            cwd=Path(__file__).resolve().parents[2],
            preexec_fn=preexec,
        )

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def bag_dir(self) -> Path:
        """The bag directory (exists as soon as the recorder has started)."""
        deadline = time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline:
            bags = list(self.out_dir.iterdir()) if self.out_dir.is_dir() else []
            if bags and (bags[0] / "metadata.yaml").is_file():
                assert len(bags) == 1, bags
                return bags[0]
            assert self.process.poll() is None, f"recorder exited early:\n{self.log()}"
            time.sleep(0.05)
        raise AssertionError(f"no bag directory after {TIMEOUT_S} s:\n{self.log()}")

    def wait_for_counts(self, expected: dict[str, int]) -> None:
        """Wait until the recorder's periodically refreshed metadata.yaml shows at least
        ``expected`` messages per topic (the recorder has received and flushed them)."""
        deadline = time.monotonic() + TIMEOUT_S
        counts: dict[str, int] = {}
        while time.monotonic() < deadline:
            counts = _metadata_counts(self.bag_dir())
            if all(counts.get(t, 0) >= n for t, n in expected.items()):
                return
            time.sleep(0.05)
        raise AssertionError(f"recorded {counts}, expected {expected}:\n{self.log()}")

    def stop(self, signum: int) -> int:
        self.process.send_signal(signum)
        try:
            return self.process.wait(TIMEOUT_S)
        finally:
            self.close()

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(TIMEOUT_S)
        self._log.close()


@pytest.fixture
def start_recorder(ros_env: dict[str, str], tmp_path: Path) -> Iterator[Callable[..., Recorder]]:
    started: list[Recorder] = []

    def start(*params: str, ignore_sigint: bool = False) -> Recorder:
        recorder = Recorder(ros_env, tmp_path / "runs", tmp_path, params, ignore_sigint)
        started.append(recorder)
        return recorder

    yield start
    for recorder in started:
        recorder.close()


def _metadata_counts(bag_dir: Path) -> dict[str, int]:
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())
    return {
        t["topic_metadata"]["name"]: t["message_count"]
        for t in info["rosbag2_bagfile_information"]["topics_with_message_count"]
    }


def _wait_for_subscriber(*publishers) -> None:
    deadline = time.monotonic() + TIMEOUT_S
    while any(p.get_subscription_count() == 0 for p in publishers):
        assert time.monotonic() < deadline, "the recorder never subscribed"
        time.sleep(0.02)


def _joint_state(i: int, stamp_ns: int = 0) -> JointState:
    msg = JointState(
        name=["shoulder", "elbow", "wrist"],
        position=[float(i), 0.0, 0.0],
        velocity=[0.0] * 3,
        effort=[0.0] * 3,
    )
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    return msg


def _ee_path() -> PathMsg:
    msg = PathMsg()
    msg.header.frame_id = "map"
    return msg


@pytest.mark.integration
def test_sigint_finishes_a_bag_with_every_message_and_the_latched_path(
    publisher_node, start_recorder
):
    node = publisher_node
    ee_path = node.create_publisher(PathMsg, "/ee_path", LATCHED)
    ee_path.publish(_ee_path())  # before the recorder exists: must arrive as latched
    joint_states = node.create_publisher(JointState, "/joint_states", STREAM)
    diagnostics = node.create_publisher(DiagnosticArray, "/diagnostics", STREAM)
    recorder = start_recorder("bag_name:=sigint_run")
    _wait_for_subscriber(ee_path, joint_states, diagnostics)
    for i in range(30):
        joint_states.publish(_joint_state(i))
    for i in range(10):
        diagnostics.publish(DiagnosticArray(status=[DiagnosticStatus(name="p", message=str(i))]))
    expected = {"/ee_path": 1, "/joint_states": 30, "/diagnostics": 10}
    recorder.wait_for_counts(expected)
    assert recorder.stop(signal.SIGINT) == 0, recorder.log()
    assert "Traceback" not in recorder.log() and "RCLError" not in recorder.log()

    bag = recorder.bag_dir()
    assert bag.name == "sigint_run"
    assert f"recording to {bag.resolve()}" in recorder.log()
    assert _metadata_counts(bag) == expected
    with AnyReader([bag]) as reader:
        assert Counter(c.topic for c, _, _ in reader.messages()) == expected
        types = {c.topic: c.msgtype for c in reader.connections}
        durability = {
            c.topic: c.ext.offered_qos_profiles[0].durability.name for c in reader.connections
        }
    assert types == {
        "/ee_path": "nav_msgs/msg/Path",
        "/joint_states": "sensor_msgs/msg/JointState",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    }
    assert durability == {
        "/ee_path": "TRANSIENT_LOCAL",
        "/joint_states": "VOLATILE",
        "/diagnostics": "VOLATILE",
    }
    (mcap_file,) = bag.glob("*.mcap")
    positions = [
        m.ros_msg.position[0]
        for m in read_ros2_messages(str(mcap_file))
        if m.channel.topic == "/joint_states"
    ]
    assert positions == [float(i) for i in range(30)]
    summary = mcap_summary(mcap_file)  # only a finished file has one
    assert summary is not None and summary.statistics.message_count == 41
    qos = {
        c.topic: yaml.safe_load(c.metadata["offered_qos_profiles"])[0]
        for c in summary.channels.values()
    }
    assert qos["/ee_path"]["durability"] == "transient_local"
    assert qos["/ee_path"]["reliability"] == "reliable"


@pytest.mark.integration
def test_sigterm_finishes_the_bag_when_sigint_is_ignored(publisher_node, start_recorder):
    joint_states = publisher_node.create_publisher(JointState, "/joint_states", STREAM)
    recorder = start_recorder(
        "topics:=[/joint_states, /odom]", "max_loss_s:=0.4", ignore_sigint=True
    )
    _wait_for_subscriber(joint_states)
    for i in range(12):
        joint_states.publish(_joint_state(i))
    recorder.wait_for_counts({"/joint_states": 12})
    assert recorder.stop(signal.SIGTERM) == 0, recorder.log()
    assert "Traceback" not in recorder.log() and "RCLError" not in recorder.log()

    bag = recorder.bag_dir()
    assert re.fullmatch(r"\d{8}_\d{6}(_\d+)?", bag.name), bag.name
    with AnyReader([bag]) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {"/joint_states": 12}
    (mcap_file,) = bag.glob("*.mcap")
    assert mcap_summary(mcap_file) is not None
    assert "bag finished" in recorder.log()


@pytest.mark.integration
def test_sigkill_loses_at_most_max_loss_s_of_messages(publisher_node, start_recorder):
    max_loss_s = 1.0
    node = publisher_node
    ee_path = node.create_publisher(PathMsg, "/ee_path", LATCHED)
    ee_path.publish(_ee_path())
    joint_states = node.create_publisher(JointState, "/joint_states", STREAM)
    recorder = start_recorder(f"max_loss_s:={max_loss_s}")
    _wait_for_subscriber(ee_path, joint_states)
    recorder.wait_for_counts({"/ee_path": 1})

    # wait_for_counts returned just after a flush; streaming 2.6 s (not a multiple of any
    # plausible flush period) then killing leaves the kill off the flush grid.
    sent_ns: list[int] = []
    end = time.monotonic() + 2.6
    while time.monotonic() < end:  # ~50 Hz
        stamp = time.time_ns()
        joint_states.publish(_joint_state(len(sent_ns), stamp))
        sent_ns.append(stamp)
        time.sleep(0.02)
    killed_ns = time.time_ns()
    try:
        assert recorder.stop(signal.SIGKILL) == -signal.SIGKILL
    finally:
        clean_fastdds_shm()

    bag = recorder.bag_dir()
    (mcap_file,) = bag.glob("*.mcap")
    recovered: dict[str, list] = {"/ee_path": [], "/joint_states": []}
    for _, channel, message in iter_recovered_messages(mcap_file):
        recovered[channel.topic].append(message.data)
    stamps = {
        (s.sec * 1_000_000_000 + s.nanosec)
        for s in (
            deserialize_message(d, JointState).header.stamp for d in recovered["/joint_states"]
        )
    }
    old_enough = [t for t in sent_ns if t < killed_ns - max_loss_s * 1e9]
    assert len(old_enough) > 50
    missing = [t for t in old_enough if t not in stamps]
    assert not missing, (
        f"{len(missing)} of {len(old_enough)} messages sent more than "
        f"{max_loss_s} s before SIGKILL are not in the bag\n{recorder.log()}"
    )
    assert len(recovered["/ee_path"]) == 1
    # The directory is still a bag: metadata.yaml (refreshed after each flush, so never
    # ahead of the file) lists the topics, and recover_bag makes a finished bag of it.
    assert 0 < _metadata_counts(bag)["/joint_states"] <= len(recovered["/joint_states"])
    fixed = recover_bag(bag)
    with AnyReader([fixed]) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {
            t: len(v) for t, v in recovered.items()
        }


# -- QoS choice, without a graph ---------------------------------------------------------------

VOLATILE_RELIABLE = QoSProfile(
    depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE
)
BEST_EFFORT = QoSProfile(
    depth=500, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE
)


@pytest.mark.parametrize(
    "offers, reliability, durability, depth",
    [
        (
            [LATCHED],
            ReliabilityPolicy.RELIABLE,
            DurabilityPolicy.TRANSIENT_LOCAL,
            MIN_SUBSCRIPTION_DEPTH,
        ),
        (
            [LATCHED, LATCHED],
            ReliabilityPolicy.RELIABLE,
            DurabilityPolicy.TRANSIENT_LOCAL,
            MIN_SUBSCRIPTION_DEPTH,
        ),
        (
            [LATCHED, VOLATILE_RELIABLE],
            ReliabilityPolicy.RELIABLE,
            DurabilityPolicy.VOLATILE,
            MIN_SUBSCRIPTION_DEPTH,
        ),
        (
            [VOLATILE_RELIABLE, BEST_EFFORT],
            ReliabilityPolicy.BEST_EFFORT,
            DurabilityPolicy.VOLATILE,
            500,
        ),
    ],
)
def test_subscription_qos_matches_every_publisher(offers, reliability, durability, depth):
    qos = subscription_qos(offers)
    assert (qos.reliability, qos.durability, qos.depth) == (reliability, durability, depth)
    assert qos.history == HistoryPolicy.KEEP_LAST


def test_offered_qos_uses_rosbag2_names_and_nanoseconds():
    profile = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        deadline=Duration(seconds=2, nanoseconds=5),
        lifespan=Duration(nanoseconds=DURATION_INFINITE_NS),
        liveliness=LivelinessPolicy.AUTOMATIC,
    )
    assert offered_qos_from_profile(profile) == OfferedQos(
        history="keep_last",
        depth=1,
        reliability="reliable",
        durability="transient_local",
        deadline_ns=2_000_000_005,
        lifespan_ns=DURATION_INFINITE_NS,
        liveliness="automatic",
        liveliness_lease_duration_ns=0,
        avoid_ros_namespace_conventions=False,
    )


@pytest.mark.integration
def test_a_later_volatile_publisher_makes_the_recorder_resubscribe(publisher_node, start_recorder):
    node = publisher_node
    latched = node.create_publisher(MarkerArray, "/markers", LATCHED)
    latched.publish(MarkerArray(markers=[Marker(ns="planner")]))
    recorder = start_recorder("topics:=[/markers]")
    recorder.wait_for_counts({"/markers": 1})  # subscribed TRANSIENT_LOCAL: latched sample
    volatile = node.create_publisher(MarkerArray, "/markers", VOLATILE_RELIABLE)
    # A TRANSIENT_LOCAL subscription cannot match a VOLATILE publisher: only a new, volatile
    # subscription makes this count non-zero.
    _wait_for_subscriber(volatile)
    volatile.publish(MarkerArray(markers=[Marker(ns="robot")]))
    recorder.wait_for_counts({"/markers": 2})
    assert recorder.stop(signal.SIGINT) == 0, recorder.log()
    (mcap_file,) = recorder.bag_dir().glob("*.mcap")
    namespaces = [m.ros_msg.markers[0].ns for m in read_ros2_messages(str(mcap_file))]
    assert namespaces == ["planner", "robot"]
    assert "re-subscribing" in recorder.log()
