"""A client of the mobman nodes for tests and benchmarks: publish, collect, call.

A :class:`GraphProbe` owns an rclpy context in a given ROS domain and a node spun by its
own executor in a background thread (never the global executor, see the shared notes §5),
so the caller's thread can publish, wait for messages and call services.

QoS: the nodes' profiles are :mod:`mobman_ros.nodes.qos` (subscribe to a latched topic with
its ``LATCHED``). A probe records every message, so its own two keep more than the nodes'
subscriptions do: its one executor thread may fall behind a burst (a replan storm, a stop
announcement burst) and a reader queue that overflows loses what the test counts.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from mobman_ros.nodes import qos

# The nodes' qos.LATCHED_IN (transient local, reliable), but 50 deep.
LATCHED_IN = QoSProfile(
    depth=50, durability=qos.LATCHED_IN.durability, reliability=qos.LATCHED_IN.reliability
)
# Volatile and reliable, 200 deep: the default for every other topic a probe records.
RELIABLE = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)


class GraphProbe:
    """Subscriptions that record ``(receive time ns, message)``, publishers and services."""

    def __init__(self, domain_id: int, name: str = "mobman_probe", namespace: str = "") -> None:
        """A probe in ROS domain ``domain_id``; relative topic and service names resolve in
        ``namespace`` (e.g. ``/robot1``: ``ee_path`` is ``/robot1/ee_path``)."""
        self.context = Context()
        rclpy.init(args=[], context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, namespace=namespace, context=self.context)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._lock = threading.Lock()
        self._messages: dict[str, list[tuple[int, Any]]] = {}
        self._clients: dict[str, Any] = {}
        self._thread = threading.Thread(target=self._spin, daemon=True, name=name)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self._executor.spin()
        except Exception:  # noqa: BLE001 - shutdown from another thread
            pass

    def subscribe(self, topic: str, msg_type: type, qos: QoSProfile = RELIABLE) -> None:
        """Record every message on ``topic``."""
        with self._lock:
            self._messages.setdefault(topic, [])

        def record(msg: Any) -> None:
            now = time.time_ns()
            with self._lock:
                self._messages[topic].append((now, msg))

        self.node.create_subscription(msg_type, topic, record, qos)

    def received(self, topic: str) -> list[tuple[int, Any]]:
        """``(receive time ns, message)`` pairs on ``topic`` so far (a copy)."""
        with self._lock:
            return list(self._messages.get(topic, []))

    def messages(self, topic: str) -> list[Any]:
        return [m for _, m in self.received(topic)]

    def clear(self, topic: str | None = None) -> None:
        with self._lock:
            for key in [topic] if topic else list(self._messages):
                self._messages[key] = []

    def publisher(
        self, topic: str, msg_type: type, qos: QoSProfile = RELIABLE, wait_s: float = 10.0
    ) -> Any:
        """A publisher, returned once a subscriber has matched (or after ``wait_s``)."""
        pub = self.node.create_publisher(msg_type, topic, qos)
        self.wait_for(lambda: pub.get_subscription_count() > 0, wait_s)
        return pub

    def wait_for(self, predicate: Callable[[], Any], timeout: float, period: float = 0.01) -> Any:
        """Poll ``predicate`` until it is truthy (returns its value) or ``timeout`` s pass."""
        deadline = time.monotonic() + timeout
        while True:
            value = predicate()
            if value or time.monotonic() > deadline:
                return value
            time.sleep(period)

    def call(self, srv_type: type, name: str, request: Any, timeout: float = 10.0) -> Any:
        """Call a service (one client per name, kept); the response, None on timeout."""
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout):
            return None
        future = client.call_async(request)
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        done.wait(timeout)
        return future.result() if future.done() else None

    def close(self) -> None:
        self._executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
        self._thread.join(timeout=5.0)
