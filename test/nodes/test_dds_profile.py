"""mobman's Fast DDS profile (mobman_ros/nodes/dds_profile.py): named unless the environment
names another, the heartbeat period it states, and across processes what it is for: a
latched sample that a stalled reader dropped arrives within a second of the reader going on
(with Fast DDS's 3 s default heartbeat up to 2.6 s late, in 1 to 4 of 8 trials: README,
Benchmarks 6f)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from mobman_ros.nodes import dds_profile
from support.processes import node_environment, script_result

# A reader that prints when each "final" sample arrives (wall clock, ns).
READER = """
import time, rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from mobman_ros.nodes import dds_profile
dds_profile.use_default()
qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                 reliability=ReliabilityPolicy.RELIABLE)  # nodes/qos.py's LATCHED
rclpy.init()
node = rclpy.create_node("stalled_reader")
def heard(m):
    if m.data.startswith("final"):
        print(m.data.split()[1], time.time_ns(), flush=True)
node.create_subscription(String, "stall_test", heard, qos)
print("ready", flush=True)
rclpy.spin(node)
"""

# A writer that stops the reader, floods 300 samples of 200 kB at it (more than its
# transport buffers hold), lets it go on and publishes one more: how late does that arrive?
WRITER = """
import json, os, signal, subprocess, sys, time, rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from mobman_ros.nodes import dds_profile
dds_profile.use_default()
qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                 reliability=ReliabilityPolicy.RELIABLE)
reader = subprocess.Popen([sys.executable, "-c", sys.argv[1]], stdout=subprocess.PIPE, text=True)
assert reader.stdout.readline().strip() == "ready"
rclpy.init()
node = rclpy.create_node("flooding_writer")
pub = node.create_publisher(String, "stall_test", qos)
deadline = time.monotonic() + 60.0
while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.05)
time.sleep(1.0)
flood = "y" * 200_000
delays = []
for trial in range(int(sys.argv[2])):
    os.kill(reader.pid, signal.SIGSTOP)
    for _ in range(300):
        pub.publish(String(data=flood))
        time.sleep(0.001)
    os.kill(reader.pid, signal.SIGCONT)
    sent = time.time_ns()
    pub.publish(String(data=f"final {trial}"))
    heard = reader.stdout.readline().split()
    assert heard[0] == str(trial), heard
    delays.append((int(heard[1]) - sent) / 1e9)
    time.sleep(0.3)
reader.kill()
print(json.dumps(delays), flush=True)
"""


TRIALS = 12


def test_the_profile_is_named_unless_the_environment_names_one():
    environ: dict[str, str] = {}
    assert dds_profile.use_default(environ) == str(dds_profile.PROFILE_FILE)
    assert environ == {"FASTRTPS_DEFAULT_PROFILES_FILE": str(dds_profile.PROFILE_FILE)}
    for name in dds_profile.PROFILE_VARIABLES:
        own = {name: "/etc/my_fastdds.xml"}
        assert dds_profile.use_default(own) == "/etc/my_fastdds.xml"
        assert own == {name: "/etc/my_fastdds.xml"}  # a user's profile is left alone


def test_the_profile_sets_the_default_writers_heartbeat_period_only():
    namespace = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(dds_profile.PROFILE_FILE).getroot()
    (writer,) = root.findall("p:data_writer", namespace)
    assert writer.get("is_default_profile") == "true"
    assert [child.tag.split("}")[1] for child in writer] == ["times"]
    period = writer.find("p:times/p:heartbeatPeriod", namespace)
    seconds = int(period.find("p:sec", namespace).text)
    seconds += int(period.find("p:nanosec", namespace).text) * 1e-9
    assert seconds == pytest.approx(dds_profile.HEARTBEAT_PERIOD_S)


@pytest.mark.integration
def test_a_sample_a_stalled_reader_dropped_arrives_within_a_second(ros_env, repo_root):
    env = node_environment(ros_env, repo_root)
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(dds_profile.PROFILE_FILE)  # conftest
    delays = script_result(WRITER, READER, str(TRIALS), env=env)
    assert len(delays) == TRIALS
    assert max(delays) < 1.0, delays
