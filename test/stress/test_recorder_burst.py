"""The recorder under a burst, and killed at random moments.

Messages are ``std_msgs/Header``: ``frame_id`` is the message's index, ``stamp`` the time
it was published (ns), so the bag says which messages arrived and how old the missing ones
were. The publisher is RELIABLE with a history as deep as the burst (the recorder matches
the deepest publisher's depth), so DDS itself drops nothing.

- Burst: ``count`` messages as fast as the test process publishes (10,000 in about half a
  second here), then SIGINT: the finished bag holds every index exactly once.
- Kills: per trial a new recorder, a stream of 1 kHz, SIGKILL at a random moment between 1
  and 4 s into it; every message published more than ``max_loss_s`` before the kill must be
  recoverable from the chunks written (``iter_recovered_messages``). The figures give the
  messages lost and the age of the oldest lost one.
"""

from __future__ import annotations

import random
import signal
import time
from pathlib import Path

import rclpy
import yaml
from mcap.reader import make_reader
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import Header

from mobman_ros.nodes import conversions as cv
from mobman_ros.recording.recovery import iter_recovered_messages
from support.hardening import short_and_full

TOPIC = "/burst"
MAX_LOSS_S = 1.0
STREAM_HZ = 1000.0
TIMEOUT_S = 60.0


class Publisher:
    """A node of this test process in the recorder's domain, publishing Headers."""

    def __init__(self, domain_id: int, depth: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("burst_publisher", context=self.context)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE
        )
        self.pub = self.node.create_publisher(Header, TOPIC, qos)
        self.sent_ns: list[int] = []

    def wait_for_recorder(self) -> None:
        deadline = time.monotonic() + TIMEOUT_S
        while self.pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, "the recorder never subscribed"
            time.sleep(0.02)

    def send(self) -> None:
        now = time.time_ns()
        self.pub.publish(Header(stamp=cv.time_msg(now), frame_id=str(len(self.sent_ns))))
        self.sent_ns.append(now)

    def close(self) -> None:
        self.node.destroy_node()
        self.context.try_shutdown()


def start_recorder(start_node, tmp_path: Path, env=None):
    out = tmp_path / f"runs_{time.monotonic_ns()}"
    recorder = start_node(
        "mobman_ros.nodes.recorder_node",
        ["-p", f"topics:=[{TOPIC}]", "-p", f"output_dir:={out}", "-p", f"max_loss_s:={MAX_LOSS_S}"],
        env,
    )
    return recorder, out


def bag_dir(out: Path, recorder) -> Path:
    deadline = time.monotonic() + TIMEOUT_S
    while time.monotonic() < deadline:
        bags = list(out.iterdir()) if out.is_dir() else []
        if bags and (bags[0] / "metadata.yaml").is_file():
            return bags[0]
        assert recorder.alive(), recorder.output()
        time.sleep(0.05)
    raise AssertionError(f"no bag directory:\n{recorder.output()}")


def metadata_count(bag: Path) -> int:
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return sum(t["message_count"] for t in info["topics_with_message_count"])


def indices(datas) -> list[int]:
    return [int(deserialize_message(d, Header).frame_id) for d in datas]


def run_burst(count, start_node, figures, tmp_path, name) -> None:
    figure = figures(name)
    recorder, out = start_recorder(start_node, tmp_path)
    publisher = Publisher(recorder.domain_id, depth=count)
    try:
        publisher.wait_for_recorder()
        bag = bag_dir(out, recorder)
        time.sleep(0.5)  # the subscription is matched both ways
        started = time.perf_counter()
        for _ in range(count):
            publisher.send()
        burst_s = time.perf_counter() - started
        deadline = time.monotonic() + TIMEOUT_S
        while metadata_count(bag) < count and time.monotonic() < deadline:
            time.sleep(0.1)
        code = recorder.stop(signal.SIGINT)
    finally:
        publisher.close()
    (mcap_file,) = bag.glob("*.mcap")
    with open(mcap_file, "rb") as stream:
        reader = make_reader(stream)
        recorded = indices(m.data for _, channel, m in reader.iter_messages() if channel.topic)
        summary = reader.get_summary()
    figure.update(
        messages_published=count,
        burst_s=burst_s,
        burst_rate_hz=count / burst_s,
        messages_recorded=len(recorded),
        messages_lost=count - len(set(recorded)),
        duplicates=len(recorded) - len(set(recorded)),
        recorder_exit=code,
    )
    assert code == 0, recorder.output()[-3000:]
    assert summary is not None and summary.statistics.message_count == count
    assert sorted(recorded) == list(range(count))


def run_kills(trials, start_node, clean_shm, figures, tmp_path, name) -> None:
    figure = figures(name)
    seed = time.time_ns() % 2**32
    rng = random.Random(seed)
    results = []
    for _ in range(trials):
        recorder, out = start_recorder(start_node, tmp_path)
        publisher = Publisher(recorder.domain_id, depth=20_000)
        try:
            publisher.wait_for_recorder()
            bag = bag_dir(out, recorder)
            time.sleep(0.5)
            kill_after = rng.uniform(1.0, 4.0)
            started = time.monotonic()
            while time.monotonic() - started < kill_after:
                publisher.send()
                next_at = started + len(publisher.sent_ns) / STREAM_HZ
                time.sleep(max(0.0, next_at - time.monotonic()))
            killed_ns = time.time_ns()
            code = recorder.stop(signal.SIGKILL)
        finally:
            publisher.close()
            clean_shm()
        (mcap_file,) = bag.glob("*.mcap")
        got = set(indices(m.data for _, _, m in iter_recovered_messages(mcap_file)))
        sent = publisher.sent_ns
        lost = [i for i in range(len(sent)) if i not in got]
        old = [i for i in lost if sent[i] < killed_ns - MAX_LOSS_S * 1e9]
        oldest_lost_s = (killed_ns - sent[lost[0]]) / 1e9 if lost else 0.0
        results.append(
            {
                "kill_after_s": kill_after,
                "sent": len(sent),
                "recovered": len(got),
                "lost": len(lost),
                "lost_older_than_max_loss": len(old),
                "oldest_lost_age_s": oldest_lost_s,
                "exit": code,
            }
        )
    figure.update(
        seed=seed,
        max_loss_s=MAX_LOSS_S,
        stream_hz=STREAM_HZ,
        trials=results,
        messages_sent=sum(r["sent"] for r in results),
        messages_lost=sum(r["lost"] for r in results),
        lost_older_than_max_loss=sum(r["lost_older_than_max_loss"] for r in results),
        worst_oldest_lost_age_s=max(r["oldest_lost_age_s"] for r in results),
    )
    for r in results:
        assert r["exit"] == -signal.SIGKILL
        assert r["recovered"] > 0
        assert r["lost_older_than_max_loss"] == 0, r


@short_and_full(
    ("count", "name"), (2000, "recorder_burst_fast"), (10_000, "recorder_burst"), ("2000", "10000")
)
def test_a_burst_is_recorded_whole(count, name, start_node, figures, tmp_path):
    run_burst(count, start_node, figures, tmp_path, name)


@short_and_full(("kills", "name"), (1, "recorder_kill_fast"), (6, "recorder_kill"))
def test_a_recorder_killed_at_random_moments_loses_at_most_max_loss_s(
    kills, name, start_node, clean_shm, figures, tmp_path
):
    run_kills(kills, start_node, clean_shm, figures, tmp_path, name)
