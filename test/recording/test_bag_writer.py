"""BagWriter, message definitions and crash recovery, without a ROS graph.

Messages are serialized with rclpy's own CDR serializer (no rclpy.init needed) and read back
with two independent readers: rosbags (bag directory) and mcap-ros2-support (the .mcap).
"""

from __future__ import annotations

import shutil
import threading
import time
from collections import Counter
from datetime import datetime
from pathlib import Path

import pytest
import yaml
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
from nav_msgs.msg import Path as PathMsg
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from mobman_ros.recording.bag_writer import BagWriter, new_bag_directory
from mobman_ros.recording.message_definitions import (
    DELIMITER,
    MessageDefinitionNotFound,
    interface_share_prefixes,
    message_definition,
)
from mobman_ros.recording.offered_qos import (
    DURATION_INFINITE_NS,
    OfferedQos,
    dump_offered_qos,
    parse_offered_qos,
)
from mobman_ros.recording.recovery import iter_recovered_messages, recover_bag
from mobman_ros.recording.spooled_writer import SpooledBagWriter
from support.bags import read_ros2_messages

QOS_FIELDS = {
    "history",
    "depth",
    "reliability",
    "durability",
    "deadline",
    "lifespan",
    "liveliness",
    "liveliness_lease_duration",
    "avoid_ros_namespace_conventions",
}
LATCHED = OfferedQos(
    history="keep_last", depth=1, reliability="reliable", durability="transient_local"
)
T0 = 1_700_000_000_000_000_000  # [ns since epoch]


def _msg_file(type_name: str, ext: str = ".msg") -> Path:
    pkg, ns, name = type_name.split("/")
    for prefix in interface_share_prefixes():
        path = prefix / "share" / pkg / ns / f"{name}{ext}"
        if path.is_file():
            return path
    raise AssertionError(f"{type_name} not installed")


def _path(i: int) -> PathMsg:
    msg = PathMsg()
    msg.header.frame_id = "map"
    for k in range(3):
        pose = PoseStamped()
        pose.pose.position.x = float(i + k)
        msg.poses.append(pose)
    return msg


def _joint_state(i: int) -> JointState:
    # every array filled: rosbags cannot decode some rclpy JointStates otherwise (notes §8)
    return JointState(
        name=["shoulder", "elbow"], position=[0.1 * i, 0.2], velocity=[1.0, 2.0], effort=[3.0, 4.0]
    )


def _positions_only_trajectory(i: int) -> JointTrajectory:
    # rosbags 0.11.9 refuses to decode this exact CDR (notes §8): count it, decode with mcap
    point = JointTrajectoryPoint(
        positions=[float(i), 2.0, 3.0], time_from_start=Duration(sec=i, nanosec=0)
    )
    return JointTrajectory(joint_names=["a", "b", "c"], points=[point])


def _diagnostics(i: int) -> DiagnosticArray:
    status = DiagnosticStatus(
        level=DiagnosticStatus.OK,
        name="planner",
        message=f"gen {i}",
        values=[KeyValue(key="generation", value=str(i))],
    )
    return DiagnosticArray(status=[status])


# topic -> (type, offered QoS, message factory, count)
TOPICS = {
    "/ee_path": ("nav_msgs/msg/Path", [LATCHED], _path, 2),
    "/joint_states": ("sensor_msgs/msg/JointState", [OfferedQos()], _joint_state, 40),
    "/arm_trajectory": (
        "trajectory_msgs/msg/JointTrajectory",
        [OfferedQos(depth=5)],
        _positions_only_trajectory,
        3,
    ),
    "/diagnostics": (
        "diagnostic_msgs/msg/DiagnosticArray",
        [OfferedQos(), OfferedQos(reliability="best_effort")],
        _diagnostics,
        7,
    ),
}


def _write_sample_bag(bag_dir: Path) -> dict[str, list[int]]:
    """Write TOPICS interleaved; return the log times per topic."""
    times: dict[str, list[int]] = {topic: [] for topic in TOPICS}
    with BagWriter(bag_dir) as writer:
        for topic, (msg_type, qos, _, _) in TOPICS.items():
            writer.add_topic(topic, msg_type, qos)
        for i in range(max(n for *_, n in TOPICS.values())):
            for k, (topic, (_, _, make, count)) in enumerate(TOPICS.items()):
                if i < count:
                    t = T0 + 1_000_000 * i + k
                    writer.write(topic, serialize_message(make(i)), t, t - 500)
                    times[topic].append(t)
    return times


@pytest.fixture(scope="module")
def sample_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, list[int]]]:
    bag_dir = tmp_path_factory.mktemp("bags") / "sample"
    return bag_dir, _write_sample_bag(bag_dir)


def test_rosbags_reads_the_bag_directory_with_the_written_counts(sample_bag):
    bag_dir, times = sample_bag
    with AnyReader([bag_dir]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        listed = {c.topic: c.msgcount for c in reader.connections}
        counted = Counter(c.topic for c, _, _ in reader.messages())
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        decoded = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages()
            if c.topic in {"/ee_path", "/joint_states", "/diagnostics"}
        ]
    assert types == {t: spec[0] for t, spec in TOPICS.items()}
    assert listed == dict(counted) == {t: len(v) for t, v in times.items()}
    assert qos["/ee_path"][0].durability.name == "TRANSIENT_LOCAL"
    assert [q.reliability.name for q in qos["/diagnostics"]] == ["RELIABLE", "BEST_EFFORT"]
    paths = [m for m in decoded if hasattr(m, "poses")]
    assert [p.poses[2].pose.position.x for p in paths] == [2.0, 3.0]
    states = [m for m in decoded if hasattr(m, "effort")]
    assert [round(s.position[0], 9) for s in states[:3]] == [0.0, 0.1, 0.2]


def test_mcap_ros2_decodes_every_message_with_schema_names_and_times(sample_bag):
    bag_dir, times = sample_bag
    (mcap_file,) = bag_dir.glob("*.mcap")
    assert mcap_file.name == f"{bag_dir.name}_0.mcap"
    seen: dict[str, list[int]] = {topic: [] for topic in TOPICS}
    trajectories = []
    for m in read_ros2_messages(str(mcap_file)):
        assert m.schema.name == TOPICS[m.channel.topic][0]
        assert m.schema.encoding == "ros2msg" and m.channel.message_encoding == "cdr"
        assert m.publish_time_ns == m.log_time_ns - 500
        seen[m.channel.topic].append(m.log_time_ns)
        if m.channel.topic == "/arm_trajectory":
            trajectories.append(m.ros_msg)
    assert seen == times
    assert [t.points[0].positions[0] for t in trajectories] == [0.0, 1.0, 2.0]
    assert [t.points[0].time_from_start.sec for t in trajectories] == [0, 1, 2]


def test_summary_has_statistics_zstd_chunks_qos_and_type_hash(sample_bag):
    bag_dir, times = sample_bag
    (mcap_file,) = bag_dir.glob("*.mcap")
    with open(mcap_file, "rb") as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        rosbag2_records = [r for r in reader.iter_metadata() if r.name == "rosbag2"]
    assert header.profile == "ros2"
    stats = summary.statistics
    assert stats.message_count == sum(len(v) for v in times.values())
    by_topic = {summary.channels[cid].topic: n for cid, n in stats.channel_message_counts.items()}
    assert by_topic == {t: len(v) for t, v in times.items()}
    assert stats.message_start_time == min(min(v) for v in times.values())
    assert summary.chunk_indexes and all(c.compression == "zstd" for c in summary.chunk_indexes)
    for channel in summary.channels.values():
        msg_type, offered, *_ = TOPICS[channel.topic]
        profiles = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert isinstance(profiles, list) and len(profiles) == len(offered)
        assert all(set(p) == QOS_FIELDS for p in profiles)
        assert profiles == [q.to_dict() for q in offered]
        pkg, _, name = msg_type.split("/")
        hashes = yaml.safe_load(_msg_file(msg_type, ".json").read_text())["type_hashes"]
        assert channel.metadata["topic_type_hash"] == hashes[0]["hash_string"]
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
    (record,) = rosbag2_records
    embedded = yaml.safe_load(record.metadata["serialized_metadata"])
    assert embedded["message_count"] == stats.message_count


def test_metadata_yaml_is_rosbag2_version_9_with_the_counts(sample_bag):
    bag_dir, times = sample_bag
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == [f"{bag_dir.name}_0.mcap"]
    assert (bag_dir / info["relative_file_paths"][0]).is_file()
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    first = min(min(v) for v in times.values())
    last = max(max(v) for v in times.values())
    assert info["starting_time"]["nanoseconds_since_epoch"] == first
    assert info["duration"]["nanoseconds"] == last - first
    assert info["message_count"] == sum(len(v) for v in times.values())
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }
    assert counts == {t: len(v) for t, v in times.items()}
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        assert meta["type"] == TOPICS[meta["name"]][0]
        assert meta["serialization_format"] == "cdr"
        assert all(set(p) == QOS_FIELDS for p in meta["offered_qos_profiles"])
        assert meta["type_description_hash"].startswith("RIHS01_")
    assert info["files"][0]["message_count"] == info["message_count"]


# -- message definitions -----------------------------------------------------------------------


def test_path_definition_is_rosbag2_full_text_in_rosbag2_order():
    definition = message_definition("nav_msgs/msg/Path")
    text = definition.text
    assert definition.encoding == "ros2msg" and definition.name == "nav_msgs/msg/Path"
    assert text.startswith(_msg_file("nav_msgs/msg/Path").read_text())
    headers = [line for line in text.splitlines() if line.startswith("MSG: ")]
    # Hand-derived: Path uses {geometry_msgs/PoseStamped, std_msgs/Header} (sorted); depth
    # first: PoseStamped -> {Pose -> {Point, Quaternion}, Header -> {Time}}; Header once.
    assert headers == [
        "MSG: geometry_msgs/PoseStamped",
        "MSG: geometry_msgs/Pose",
        "MSG: geometry_msgs/Point",
        "MSG: geometry_msgs/Quaternion",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    for header in headers:
        dep = header.removeprefix("MSG: ").replace("/", "/msg/")
        block = "\n" + DELIMITER + header + "\n" + _msg_file(dep).read_text()
        assert block in text
    assert text.count(DELIMITER) == len(headers)


def test_trajectory_definition_lists_every_nested_type_once():
    text = message_definition("trajectory_msgs/JointTrajectory").text
    headers = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert sorted(headers) == sorted(set(headers))
    assert set(headers) == {
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
        "MSG: trajectory_msgs/JointTrajectoryPoint",
        "MSG: builtin_interfaces/Duration",
    }


def test_bad_type_names_are_refused_and_missing_types_reported():
    with pytest.raises(ValueError, match="pkg/msg/Type"):
        message_definition("not a type")
    with pytest.raises(MessageDefinitionNotFound, match="no_such_msgs/msg/Thing"):
        message_definition("no_such_msgs/msg/Thing")


def test_a_type_without_installed_definition_is_still_recorded(tmp_path):
    with BagWriter(tmp_path / "bag") as writer:
        writer.add_topic("/mystery", "no_such_msgs/msg/Thing", [OfferedQos()])
        writer.write("/mystery", b"\x00\x01\x00\x00abcd", T0)
    with open(tmp_path / "bag" / "bag_0.mcap", "rb") as stream:
        ((schema, channel, message),) = list(make_reader(stream).iter_messages())
    assert (schema.name, schema.encoding, schema.data) == ("no_such_msgs/msg/Thing", "unknown", b"")
    assert message.data == b"\x00\x01\x00\x00abcd"


# -- QoS, names, misuse ------------------------------------------------------------------------


def test_offered_qos_round_trips_and_uses_rmw_infinite_durations():
    qos = OfferedQos(history="unknown", depth=0, deadline_ns=0, lifespan_ns=1_500_000_000)
    item = qos.to_dict()
    assert item["deadline"] == {"sec": 0, "nsec": 0}
    assert item["lifespan"] == {"sec": 1, "nsec": 500_000_000}
    assert item["liveliness_lease_duration"] == {"sec": 9223372036, "nsec": 854775807}
    assert DURATION_INFINITE_NS == 9223372036 * 10**9 + 854775807
    assert parse_offered_qos(dump_offered_qos([qos, LATCHED])) == [qos, LATCHED]
    assert dump_offered_qos([]) == "" and parse_offered_qos("") == []


def test_new_bag_directory_never_reuses_a_name(tmp_path):
    now = datetime(2024, 3, 5, 7, 8, 9)
    first = new_bag_directory(tmp_path / "runs", now=now)
    second = new_bag_directory(tmp_path / "runs", now=now)
    named = new_bag_directory(tmp_path / "runs", "demo")
    named_again = new_bag_directory(tmp_path / "runs", "demo")
    assert [p.name for p in (first, second, named, named_again)] == [
        "20240305_070809",
        "20240305_070809_1",
        "demo",
        "demo_1",
    ]
    assert all(p.is_dir() for p in (first, second, named, named_again))
    with pytest.raises(ValueError, match="plain directory name"):
        new_bag_directory(tmp_path, "a/b")


def test_writer_refuses_misuse(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "other.txt").write_text("keep me")
    with pytest.raises(FileExistsError, match="not empty"):
        BagWriter(tmp_path / "full")
    writer = BagWriter(tmp_path / "bag")
    writer.add_topic("/odom", "nav_msgs/msg/Odometry")
    writer.add_topic("/odom", "nav_msgs/msg/Odometry")  # same type again: fine
    with pytest.raises(ValueError, match="one type per topic"):
        writer.add_topic("/odom", "nav_msgs/msg/Path")
    with pytest.raises(KeyError, match="add_topic"):
        writer.write("/unknown", b"", T0)
    writer.finish()
    writer.finish()  # idempotent
    with pytest.raises(RuntimeError, match="finished"):
        writer.write("/odom", b"", T0)


# -- crash safety ------------------------------------------------------------------------------


def _write_js(writer: BagWriter, start: int, count: int) -> None:
    for i in range(start, start + count):
        writer.write("/joint_states", serialize_message(_joint_state(i)), T0 + i)


def test_a_killed_writer_leaves_everything_before_the_last_flush_readable(tmp_path):
    writer = BagWriter(tmp_path / "live")
    writer.add_topic("/joint_states", "sensor_msgs/msg/JointState", [OfferedQos()])
    writer.add_topic("/ee_path", "nav_msgs/msg/Path", [LATCHED])
    writer.write("/ee_path", serialize_message(_path(0)), T0)
    _write_js(writer, 0, 30)
    writer.flush()
    first_flush = writer.mcap_path.stat().st_size
    _write_js(writer, 30, 20)
    writer.flush()
    second_flush = writer.mcap_path.stat().st_size
    _write_js(writer, 50, 25)  # in the open chunk: not in the file yet
    shutil.copytree(writer.path, tmp_path / "killed")  # the directory as SIGKILL leaves it
    writer.finish()

    killed_mcap = tmp_path / "killed" / "live_0.mcap"
    assert killed_mcap.stat().st_size == second_flush
    recovered = [(c.topic, m.log_time) for _, c, m in iter_recovered_messages(killed_mcap)]
    assert Counter(t for t, _ in recovered) == {"/joint_states": 50, "/ee_path": 1}
    assert sorted(t for topic, t in recovered if topic == "/joint_states") == [
        T0 + i for i in range(50)
    ]
    # metadata.yaml was refreshed at the last flush: it describes exactly the file's content
    info = yaml.safe_load((tmp_path / "killed" / "metadata.yaml").read_text())
    counts = {
        t["topic_metadata"]["name"]: t["message_count"]
        for t in info["rosbag2_bagfile_information"]["topics_with_message_count"]
    }
    assert counts == {"/joint_states": 50, "/ee_path": 1}

    # Cut anywhere inside the second flush's records: the first flush's messages survive,
    # and no message is invented from a partial chunk.
    data = killed_mcap.read_bytes()
    for cut in range(first_flush, second_flush + 1, max(1, (second_flush - first_flush) // 23)):
        cut_file = tmp_path / "cut.mcap"
        cut_file.write_bytes(data[:cut])
        n = sum(1 for _ in iter_recovered_messages(cut_file))
        assert n in {31, 51}, (cut, n)
    assert sum(1 for _ in iter_recovered_messages(tmp_path / "live" / "live_0.mcap")) == 76


def test_recover_bag_turns_a_killed_bag_into_a_finished_one(tmp_path):
    writer = BagWriter(tmp_path / "live")
    writer.add_topic("/ee_path", "nav_msgs/msg/Path", [LATCHED])
    writer.add_topic("/joint_states", "sensor_msgs/msg/JointState", [OfferedQos()])
    writer.write("/ee_path", serialize_message(_path(4)), T0)
    _write_js(writer, 0, 12)
    writer.flush()
    _write_js(writer, 12, 5)
    shutil.copytree(writer.path, tmp_path / "killed")
    writer.finish()

    fixed = recover_bag(tmp_path / "killed")
    assert fixed == tmp_path / "killed_recovered"
    with AnyReader([fixed]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        qos = {c.topic: c.ext.offered_qos_profiles[0].durability.name for c in reader.connections}
        (path_msg,) = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages()
            if c.topic == "/ee_path"
        ]
    assert counts == {"/ee_path": 1, "/joint_states": 12}
    assert qos["/ee_path"] == "TRANSIENT_LOCAL"
    assert path_msg.poses[0].pose.position.x == 4.0
    with open(fixed / "killed_recovered_0.mcap", "rb") as stream:
        schemas = {
            s.name: s.data.decode() for s in make_reader(stream).get_summary().schemas.values()
        }
    assert schemas["nav_msgs/msg/Path"] == message_definition("nav_msgs/msg/Path").text


def test_spooled_writer_flushes_on_its_own_and_finishes_on_close(tmp_path):
    bag = SpooledBagWriter(BagWriter(tmp_path / "bag"), flush_period_s=0.05).start()
    try:
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState", [OfferedQos()])
        bag.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", [OfferedQos()])
        js, diag = serialize_message(_joint_state(1)), serialize_message(_diagnostics(1))

        def produce(topic: str, data: bytes, n: int) -> None:
            for i in range(n):
                bag.write(topic, data, T0 + i)

        producers = [
            threading.Thread(target=produce, args=a)
            for a in (("/joint_states", js, 500), ("/diagnostics", diag, 300))
        ]
        for p in producers:
            p.start()
        for p in producers:
            p.join()
        # Without close(): the writer thread writes and flushes by itself (the file's
        # complete chunks catch up with everything queued).
        mcap_file = tmp_path / "bag" / "bag_0.mcap"
        deadline = time.monotonic() + 20.0
        while (
            sum(1 for _ in iter_recovered_messages(mcap_file)) < 800 and time.monotonic() < deadline
        ):
            time.sleep(0.05)
        assert sum(1 for _ in iter_recovered_messages(mcap_file)) == 800
        assert bag.flush_count >= 1 and not bag.writer.finished
    finally:
        bag.close()
    assert bag.writer.finished and bag.error is None
    with AnyReader([tmp_path / "bag"]) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {
            "/joint_states": 500,
            "/diagnostics": 300,
        }


def test_spooled_writer_rejects_a_non_positive_period(tmp_path):
    writer = BagWriter(tmp_path / "bag")
    with pytest.raises(ValueError, match="flush_period_s"):
        SpooledBagWriter(writer, flush_period_s=0.0)
    writer.finish()
