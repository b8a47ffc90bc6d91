"""A bag writer behind a queue, drained and flushed by a thread of its own (the recorder's:
the loss after a SIGKILL is bounded by the flush period plus the drain interval)."""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from mobman_ros.recording.bag_writer import BagWriter
from mobman_ros.recording.offered_qos import OfferedQos


class SpooledBagWriter:
    """A queue in front of a BagWriter, drained by one writer thread that also flushes the
    bag every ``flush_period_s`` seconds.

    ``add_topic`` and ``write`` only append to a deque (O(1), no I/O, safe from any thread),
    so ROS callbacks never wait for the disk. A message handed over at time t is in the file
    by about t + drain_period_s + flush_period_s (plus the time of one flush).
    ``close()`` drains what is queued, finishes the bag and joins the thread.
    """

    def __init__(
        self,
        writer: BagWriter,
        flush_period_s: float,
        *,
        drain_period_s: float = 0.02,
        on_error: Callable[[BaseException], None] | None = None,
    ) -> None:
        if not flush_period_s > 0.0:
            raise ValueError(f"flush_period_s must be > 0 s, got {flush_period_s!r}")
        self.writer = writer
        self.flush_period_s = float(flush_period_s)
        self._drain_period_s = min(float(drain_period_s), self.flush_period_s)
        self._on_error = on_error
        self._queue: collections.deque[tuple[Any, ...]] = collections.deque()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bag_writer", daemon=False)
        self.error: BaseException | None = None
        self.flush_count = 0

    def start(self) -> SpooledBagWriter:
        self._thread.start()
        return self

    def add_topic(self, topic: str, msg_type: str, offered_qos: Sequence[OfferedQos] = ()) -> None:
        """Queue the registration of a topic (before any of its messages)."""
        self._queue.append(("topic", topic, msg_type, tuple(offered_qos)))

    def write(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Queue one serialized message."""
        self._queue.append(("message", topic, data, log_time_ns, publish_time_ns))

    def close(self, timeout_s: float | None = 10.0) -> None:
        """Stop the thread after it has written everything queued and finished the bag."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        elif not self.writer.finished:  # never started, or died: finish here
            try:
                self._drain()
            finally:
                self.writer.finish()

    def _drain(self) -> None:
        while self._queue:
            item = self._queue.popleft()
            if item[0] == "message":
                self.writer.write(item[1], item[2], item[3], item[4])
            else:
                self.writer.add_topic(item[1], item[2], item[3])

    def _run(self) -> None:
        try:
            next_flush = time.monotonic() + self.flush_period_s
            while not self._stop.wait(self._drain_period_s):
                self._drain()
                if time.monotonic() >= next_flush:
                    self.writer.flush()
                    self.flush_count += 1
                    next_flush = time.monotonic() + self.flush_period_s
            self._drain()
        except BaseException as error:  # report, then still try to leave a finished bag
            self.error = error
            if self._on_error is not None:
                self._on_error(error)
        finally:
            self.writer.finish()
