"""``mobman_recorder``: records ROS topics raw (serialized CDR) into a rosbag2 MCAP bag.

Parameters (read once at start; read-only):
- ``topics`` (string[]): topics to record; default every mobman topic and /diagnostics.
- ``output_dir`` (string, default ``runs/``): a new bag directory is made under it per run.
- ``bag_name`` (string, default '' = the start time ``YYYYmmdd_HHMMSS``); a suffix ``_1``,
  ``_2``... is added when that directory exists, so a bag is never overwritten.
- ``max_loss_s`` (double, default 1.0 s): after a SIGKILL, everything received more than
  this long before the kill is in the bag (the writer flushes every ``max_loss_s / 2``).

A timer polls the ROS graph; a topic is subscribed once it has a publisher, with its type
from the graph and a QoS every publisher is compatible with: TRANSIENT_LOCAL when all of
them offer it (so latched samples published before the recorder started arrive), RELIABLE
when all are reliable, else BEST_EFFORT. The publishers' offered QoS go into the channel
metadata so ``ros2 bag play`` re-offers them (latched topics replay as latched). A publisher
that joins later with a weaker QoS makes the recorder re-subscribe with the weaker QoS.

Callbacks only append to a queue; a writer thread writes, closes a chunk and refreshes
metadata.yaml every ``max_loss_s / 2``. SIGINT or SIGTERM finish the bag (summary, final
metadata.yaml).
"""

from __future__ import annotations

import importlib
import time
from collections import Counter
from dataclasses import dataclass
from functools import partial
from typing import Any

import rclpy
import rclpy.logging
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.executors import SingleThreadedExecutor
from rclpy.expand_topic_name import expand_topic_name
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from rclpy.topic_endpoint_info import TopicEndpointInfo

from mobman_ros.nodes.lifecycle import run_node
from mobman_ros.recording.bag_writer import BagWriter, new_bag_directory
from mobman_ros.recording.offered_qos import OfferedQos
from mobman_ros.recording.spooled_writer import SpooledBagWriter

NODE_NAME = "mobman_recorder"
DEFAULT_TOPICS = (
    "/ee_path",
    "/obstacles",
    "/odom",
    "/joint_states",
    "/ee_pose",
    "/arm_trajectory",
    "/wheel_trajectory",
    "/base_trajectory",
    "/planned_path",
    "/markers",
    "/diagnostics",
)
GRAPH_POLL_PERIOD_S = 0.1  # as rosbag2's default topic polling interval
MIN_SUBSCRIPTION_DEPTH = 100  # room for bursts while the executor is busy
# History depth is not discovered over DDS: a publisher in another process shows depth 0.
# For those the queue holds a burst of 10,000 messages in a second with room to spare (a
# KEEP_LAST reader that the callback cannot keep up with drops the oldest samples).
UNKNOWN_DEPTH_QUEUE = 20_000


@dataclass(frozen=True)
class RecorderSettings:
    """The recorder's parameters, validated."""

    topics: tuple[str, ...]
    output_dir: str
    bag_name: str
    max_loss_s: float


def offered_qos_from_profile(profile: QoSProfile) -> OfferedQos:
    """A publisher's QoSProfile (from the graph) in rosbag2's metadata vocabulary."""
    return OfferedQos(
        history=profile.history.name.lower(),
        depth=int(profile.depth),
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline_ns=profile.deadline.nanoseconds,
        lifespan_ns=profile.lifespan.nanoseconds,
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def subscription_qos(publishers: list[QoSProfile]) -> QoSProfile:
    """A QoS that matches every one of ``publishers`` (rosbag2's adapt_request_to_offers,
    with a deeper queue): durability and reliability are the weakest offered."""
    all_latched = bool(publishers) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers
    )
    all_reliable = bool(publishers) and all(
        p.reliability == ReliabilityPolicy.RELIABLE for p in publishers
    )
    depths = [int(p.depth) for p in publishers]
    floor = UNKNOWN_DEPTH_QUEUE if any(d <= 0 for d in depths) else MIN_SUBSCRIPTION_DEPTH
    depth = max([floor, *depths])
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if all_reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if all_latched else DurabilityPolicy.VOLATILE),
    )


def message_class(type_name: str) -> Any:
    """The Python class of 'pkg/msg/Type' (ImportError/AttributeError if not installed)."""
    pkg, namespace, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{namespace}"), name)


@dataclass
class _Recorded:
    msg_type: str
    subscription: Subscription
    qos: QoSProfile
    publisher_count: int


class RecorderNode(Node):
    """Records the configured topics into a new bag under ``output_dir``; see module doc."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.add_on_set_parameters_callback(self._validate_parameters)
        read_only = {"read_only": True}
        self.declare_parameter(
            "topics",
            list(DEFAULT_TOPICS),
            ParameterDescriptor(
                description="Topics to record (relative names resolve in the node namespace)",
                **read_only,
            ),
        )
        self.declare_parameter(
            "output_dir",
            "runs/",
            ParameterDescriptor(
                description="Directory under which each run's bag directory is created", **read_only
            ),
        )
        self.declare_parameter(
            "bag_name",
            "",
            ParameterDescriptor(
                description="Bag directory name; '' = start time YYYYmmdd_HHMMSS", **read_only
            ),
        )
        self.declare_parameter(
            "max_loss_s",
            1.0,
            ParameterDescriptor(
                description="Most data [s] lost on SIGKILL; the bag is flushed twice as often",
                **read_only,
            ),
        )
        self.settings = RecorderSettings(
            topics=tuple(
                dict.fromkeys(
                    expand_topic_name(t, self.get_name(), self.get_namespace())
                    for t in self.get_parameter("topics").value
                )
            ),
            output_dir=self.get_parameter("output_dir").value,
            bag_name=self.get_parameter("bag_name").value,
            max_loss_s=float(self.get_parameter("max_loss_s").value),
        )
        bag_dir = new_bag_directory(self.settings.output_dir, self.settings.bag_name or None)
        self.bag = SpooledBagWriter(
            BagWriter(bag_dir),
            flush_period_s=self.settings.max_loss_s / 2.0,
            on_error=lambda e: self.get_logger().error(f"bag writer failed: {e!r}"),
        ).start()
        self.received: Counter[str] = Counter()
        self._recorded: dict[str, _Recorded] = {}
        self._unrecordable: set[str] = set()
        self.get_logger().info(
            f"recording to {bag_dir.resolve()} (topics: {', '.join(self.settings.topics)})"
        )
        self._poll_timer = self.create_timer(GRAPH_POLL_PERIOD_S, self._poll_graph)
        self._poll_graph()

    @staticmethod
    def _validate_parameters(params: list[Parameter]) -> SetParametersResult:
        for param in params:
            if param.name == "max_loss_s" and not (
                isinstance(param.value, float) and param.value > 0.0
            ):
                return SetParametersResult(
                    successful=False,
                    reason=f"max_loss_s must be a positive number of seconds, got {param.value!r}",
                )
            if param.name == "topics" and not param.value:
                return SetParametersResult(
                    successful=False, reason="topics must list at least one topic name"
                )
            if param.name == "output_dir" and not param.value:
                return SetParametersResult(
                    successful=False, reason="output_dir must be a directory path, got ''"
                )
        return SetParametersResult(successful=True)

    # -- graph ------------------------------------------------------------------------------

    def _poll_graph(self) -> None:
        """Timer: :meth:`_follow_graph`, unless a signal is shutting the context down under it
        (SIGTERM/SIGINT finish the bag from rclpy's shutdown; the graph is gone with it)."""
        try:
            self._follow_graph()
        except Exception:
            if self.context.ok():
                raise

    def _follow_graph(self) -> None:
        """Subscribe topics that gained a publisher; re-subscribe when a new publisher would
        not match the current subscription's QoS."""
        types_by_topic = dict(self.get_topic_names_and_types())
        for topic in self.settings.topics:
            if topic in self._unrecordable or topic not in types_by_topic:
                continue
            recorded = self._recorded.get(topic)
            count = self.count_publishers(topic)
            if count == 0 or (recorded is not None and count == recorded.publisher_count):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if recorded is None:
                self._start_recording(topic, types_by_topic[topic], publishers)
            else:
                self._adapt_subscription(topic, recorded, publishers)

    def _start_recording(
        self, topic: str, types: list[str], publishers: list[TopicEndpointInfo]
    ) -> None:
        msg_type = types[0]
        if len(types) > 1:
            self.get_logger().warning(
                f"{topic} has several types {types}: recording {msg_type} only"
            )
        try:
            msg_class = message_class(msg_type)
        except (ImportError, AttributeError, ValueError) as error:
            self._unrecordable.add(topic)
            self.get_logger().error(
                f"cannot record {topic}: type {msg_type} is not importable here ({error})"
            )
            return
        profiles = [p.qos_profile for p in publishers if p.topic_type == msg_type]
        self.bag.add_topic(topic, msg_type, [offered_qos_from_profile(p) for p in profiles])
        qos = subscription_qos(profiles)
        subscription = self.create_subscription(
            msg_class, topic, partial(self._on_message, topic), qos, raw=True
        )
        self._recorded[topic] = _Recorded(msg_type, subscription, qos, len(publishers))
        self.get_logger().info(
            f"recording {topic} [{msg_type}] {qos.reliability.name.lower()}, "
            f"{qos.durability.name.lower()} ({len(profiles)} publisher(s))"
        )

    def _adapt_subscription(
        self, topic: str, recorded: _Recorded, publishers: list[TopicEndpointInfo]
    ) -> None:
        recorded.publisher_count = len(publishers)
        profiles = [p.qos_profile for p in publishers if p.topic_type == recorded.msg_type]
        qos = subscription_qos(profiles)
        weaker = (
            qos.durability != recorded.qos.durability
            and qos.durability == DurabilityPolicy.VOLATILE
        ) or (
            qos.reliability != recorded.qos.reliability
            and qos.reliability == ReliabilityPolicy.BEST_EFFORT
        )
        if not weaker:
            return
        self.get_logger().warning(
            f"a publisher on {topic} offers weaker QoS: re-subscribing "
            f"{qos.reliability.name.lower()}, {qos.durability.name.lower()}"
        )
        self.destroy_subscription(recorded.subscription)
        recorded.subscription = self.create_subscription(
            message_class(recorded.msg_type), topic, partial(self._on_message, topic), qos, raw=True
        )
        recorded.qos = qos

    # -- messages ---------------------------------------------------------------------------

    def _on_message(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        """Raw CDR in; only queues it (log time = DDS reception time)."""
        received = info.get("received_timestamp") or time.time_ns()
        self.bag.write(topic, data, received, info.get("source_timestamp") or received)
        self.received[topic] += 1

    def close(self) -> None:
        """Finish the bag: write what is queued, the summary and the final metadata.yaml."""
        self._poll_timer.cancel()
        self.bag.close()
        # run_node calls this before the context is shut down; if something else shut it
        # down, /rosout cannot be published on: log to the console only (a logger of another
        # name has no rosout publisher).
        logger = (
            self.get_logger()
            if self.context.ok()
            else rclpy.logging.get_logger(f"{NODE_NAME}.shutdown")
        )
        written = self.bag.writer.message_counts
        summary = ", ".join(f"{t}: {n}" for t, n in sorted(written.items())) or "no messages"
        logger.info(f"bag finished: {self.bag.writer.path.resolve()} ({summary})")
        lost = {
            t: n - written.get(t, 0) for t, n in self.received.items() if n != written.get(t, 0)
        }
        if lost or self.bag.error is not None or not self.bag.writer.finished:
            logger.error(
                f"bag incomplete: received but not written {lost}, error {self.bag.error!r}"
            )


def main(args: list[str] | None = None) -> None:
    """Entry point ``recorder_node``: init, spin, finish the bag on SIGINT/SIGTERM, shut down."""
    run_node(RecorderNode, SingleThreadedExecutor, NODE_NAME, args, before_destroy=_close)


def _close(node: Node) -> None:
    assert isinstance(node, RecorderNode)
    node.close()


if __name__ == "__main__":
    main()
