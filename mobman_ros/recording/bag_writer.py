"""A rosbag2 bag directory (``metadata.yaml`` + one MCAP file) written without rclpy.

The layout is what ``ros2 bag record -s mcap`` (Jazzy, metadata version 9) writes::

    <bag>/metadata.yaml
    <bag>/<bag>_0.mcap      profile 'ros2'; schemas 'pkg/msg/Type' (ros2msg, full text);
                            channels 'cdr' with 'offered_qos_profiles' and 'topic_type_hash'
                            metadata; zstd chunks; summary with statistics and indexes;
                            a 'rosbag2' metadata record holding the final metadata.yaml.

Crash safety: ``flush()`` closes the current chunk, writes it and its message indexes to the
file, flushes the stream and rewrites ``metadata.yaml`` (atomically) with the counts of what
is now in the file. After a SIGKILL every message written before the last flush is in
complete chunks that a linear reader recovers (``iter_recovered_messages``), and the
directory is still a bag. ``SpooledBagWriter`` keeps a writer thread that flushes on a fixed
period, so the loss after a SIGKILL is bounded by that period plus the drain interval.

All methods of ``BagWriter`` are thread-safe.
"""

from __future__ import annotations

import collections
import os
import struct
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, BinaryIO

import yaml
import zstandard
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader
from mcap.records import Channel, Message, Schema
from mcap.writer import CompressionType, Writer

from mobman_ros.recording.message_definitions import (
    MessageDefinition,
    MessageDefinitionNotFound,
    message_definition,
)

__all__ = [
    "DURATION_INFINITE_NS",
    "BagWriter",
    "OfferedQos",
    "SpooledBagWriter",
    "dump_offered_qos",
    "iter_recovered_messages",
    "new_bag_directory",
    "parse_offered_qos",
    "recover_bag",
]

METADATA_VERSION = 9  # rosbag2 Jazzy
DURATION_INFINITE_NS = 2**63 - 1  # RMW_DURATION_INFINITE: {sec: 9223372036, nsec: 854775807}
_NS = 1_000_000_000


@dataclass(frozen=True)
class OfferedQos:
    """One publisher's offered QoS profile, in rosbag2's metadata-version-9 vocabulary.

    Policies are the lower-case rmw names: history 'keep_last' | 'keep_all' |
    'system_default' | 'unknown'; reliability 'reliable' | 'best_effort' | ...; durability
    'volatile' | 'transient_local' | ...; liveliness 'automatic' | 'manual_by_topic' | ....
    Durations are in ns (0 = unspecified, DURATION_INFINITE_NS = infinite).
    """

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = DURATION_INFINITE_NS
    lifespan_ns: int = DURATION_INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = DURATION_INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The mapping rosbag2 serialises (keys in rosbag2's order, durations {sec, nsec})."""

        def duration(ns: int) -> dict[str, int]:
            return {"sec": ns // _NS, "nsec": ns % _NS}

        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": duration(self.deadline_ns),
            "lifespan": duration(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": duration(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }

    @classmethod
    def from_dict(cls, item: dict[str, Any]) -> OfferedQos:
        """Inverse of ``to_dict`` (a mapping in the version-9 vocabulary)."""

        def duration(value: dict[str, int]) -> int:
            return int(value["sec"]) * _NS + int(value["nsec"])

        return cls(
            history=str(item["history"]),
            depth=int(item["depth"]),
            reliability=str(item["reliability"]),
            durability=str(item["durability"]),
            deadline_ns=duration(item["deadline"]),
            lifespan_ns=duration(item["lifespan"]),
            liveliness=str(item["liveliness"]),
            liveliness_lease_duration_ns=duration(item["liveliness_lease_duration"]),
            avoid_ros_namespace_conventions=bool(item["avoid_ros_namespace_conventions"]),
        )


def parse_offered_qos(text: str) -> list[OfferedQos]:
    """Inverse of ``dump_offered_qos``."""
    items = yaml.safe_load(text) if text.strip() else []
    return [OfferedQos.from_dict(item) for item in items or []]


def dump_offered_qos(profiles: Sequence[OfferedQos]) -> str:
    """The ``offered_qos_profiles`` channel-metadata string: a YAML block list of the
    profiles' mappings, as rosbag2's ``serialize_rclcpp_qos_vector`` writes it ('' if none)."""
    if not profiles:
        return ""
    return yaml.safe_dump(
        [p.to_dict() for p in profiles], sort_keys=False, default_flow_style=False
    )


def new_bag_directory(
    output_dir: str | os.PathLike[str], bag_name: str | None = None, now: datetime | None = None
) -> Path:
    """Create and return a new, empty bag directory under ``output_dir`` (created if needed).

    The name is ``bag_name``, or the local start time ``YYYYmmdd_HHMMSS``; when that
    directory already exists, ``_1``, ``_2``, ... is appended: an existing bag is never
    overwritten (``mkdir`` is atomic, so two recorders starting in the same second differ).
    """
    parent = Path(output_dir)
    parent.mkdir(parents=True, exist_ok=True)
    base = bag_name or (now or datetime.now()).strftime("%Y%m%d_%H%M%S")
    if not base or "/" in base or base in {".", ".."}:
        raise ValueError(f"bag name {base!r} is not a plain directory name")
    for index in range(10_000):
        candidate = parent / (base if index == 0 else f"{base}_{index}")
        try:
            candidate.mkdir()
        except FileExistsError:
            continue
        return candidate
    raise FileExistsError(f"10000 bags named {base!r}* already exist under {parent}")


@dataclass
class _Topic:
    name: str
    msg_type: str
    offered_qos: tuple[OfferedQos, ...]
    type_hash: str
    channel_id: int
    message_count: int = 0
    next_sequence: int = 0


class BagWriter:
    """Writes one rosbag2 bag directory; see the module docstring for the layout.

    ``bag_dir`` must exist and be empty (``new_bag_directory`` makes one), or not exist.
    Timestamps are ns since the Unix epoch. Use ``add_topic`` before ``write`` for a topic.
    """

    def __init__(
        self,
        bag_dir: str | os.PathLike[str],
        *,
        chunk_size: int = 1024 * 1024,
        ros_distro: str = "jazzy",
        library: str = "mobman_ros recorder",
    ) -> None:
        self.path = Path(bag_dir)
        self.path.mkdir(parents=True, exist_ok=True)
        if any(self.path.iterdir()):
            raise FileExistsError(
                f"bag directory {self.path} is not empty: refusing to "
                "overwrite; pass a new directory (see new_bag_directory)"
            )
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        self.metadata_path = self.path / "metadata.yaml"
        self._ros_distro = ros_distro
        self._lock = threading.RLock()
        self._topics: dict[str, _Topic] = {}
        self._schema_ids: dict[str, int] = {}
        self._opened_ns = time.time_ns()
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        self._finished = False
        self._dirty = False  # metadata.yaml is behind what has been written
        self._stream: BinaryIO = open(self.mcap_path, "xb")  # closed in finish()
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library=library)
        self._stream.flush()
        self._write_metadata_file()

    # -- topics and messages --------------------------------------------------------------

    def add_topic(
        self,
        topic: str,
        msg_type: str,
        offered_qos: Sequence[OfferedQos] = (),
        definition: MessageDefinition | None = None,
    ) -> None:
        """Register ``topic`` of ``msg_type`` ('pkg/msg/Type'), recording the publishers'
        offered QoS profiles. The schema is written once per type: ``definition``, or the
        full definition read from the installed .msg files (an empty schema of encoding
        'unknown' when they are missing, as rosbag2 does).
        Registering a topic again with the same type is a no-op; another type is refused."""
        with self._lock:
            self._check_open()
            known = self._topics.get(topic)
            if known is not None:
                if known.msg_type != msg_type:
                    raise ValueError(
                        f"topic {topic} is already recorded as {known.msg_type}, "
                        f"not {msg_type}: one type per topic"
                    )
                return
            type_hash = ""
            if msg_type not in self._schema_ids:
                try:
                    if definition is None:
                        definition = message_definition(msg_type)
                    name, encoding = definition.name, definition.encoding
                    data, type_hash = definition.text.encode(), definition.type_hash
                except MessageDefinitionNotFound:
                    # rosbag2's fallback: keep the data, leave the definition unknown.
                    name, encoding, data = msg_type, "unknown", b""
                self._schema_ids[msg_type] = self._writer.register_schema(
                    name=name, encoding=encoding, data=data
                )
            else:
                type_hash = next(
                    t.type_hash for t in self._topics.values() if t.msg_type == msg_type
                )
            qos = tuple(offered_qos)
            channel_id = self._writer.register_channel(
                topic=topic,
                message_encoding="cdr",
                schema_id=self._schema_ids[msg_type],
                metadata={
                    "offered_qos_profiles": dump_offered_qos(qos),
                    "topic_type_hash": type_hash,
                },
            )
            self._topics[topic] = _Topic(topic, msg_type, qos, type_hash, channel_id)
            self._dirty = True

    def write(
        self,
        topic: str,
        data: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        sequence: int | None = None,
    ) -> None:
        """Append one serialized (CDR) message; ``log_time_ns`` is when it was received."""
        with self._lock:
            self._check_open()
            entry = self._topics.get(topic)
            if entry is None:
                raise KeyError(f"topic {topic} was not added: call add_topic first")
            if sequence is None:
                sequence = entry.next_sequence
            entry.next_sequence = sequence + 1
            self._writer.add_message(
                channel_id=entry.channel_id,
                log_time=log_time_ns,
                data=data,
                publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                sequence=sequence & 0xFFFFFFFF,
            )
            entry.message_count += 1
            self._dirty = True
            self._first_ns = (
                log_time_ns if self._first_ns is None else min(self._first_ns, log_time_ns)
            )
            self._last_ns = (
                log_time_ns if self._last_ns is None else max(self._last_ns, log_time_ns)
            )

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written so far per topic (flushed or not)."""
        with self._lock:
            return {name: t.message_count for name, t in self._topics.items()}

    @property
    def finished(self) -> bool:
        return self._finished

    # -- durability -------------------------------------------------------------------------

    def flush(self) -> None:
        """Close the current chunk, write it to the file, and refresh metadata.yaml: after
        this returns, everything written so far survives a SIGKILL."""
        with self._lock:
            self._check_open()
            self._writer.flush()
            if self._dirty:
                self._write_metadata_file()

    def finish(self) -> None:
        """Write the last chunk, the rosbag2 metadata record, the summary (schemas, channels,
        statistics, indexes) and the footer, close the file and write the final
        metadata.yaml. Calling it again does nothing."""
        with self._lock:
            if self._finished:
                return
            self._writer.flush()
            self._writer.add_metadata(
                "rosbag2",
                {
                    "serialized_metadata": yaml.safe_dump(
                        self._metadata()["rosbag2_bagfile_information"], sort_keys=False
                    )
                },
            )
            self._writer.finish()
            self._stream.flush()
            os.fsync(self._stream.fileno())
            self._stream.close()
            self._finished = True
            self._write_metadata_file()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.finish()

    # -- metadata.yaml ----------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._finished:
            raise RuntimeError(f"bag {self.path} is finished: no more writes")

    def _metadata(self) -> dict[str, Any]:
        """metadata.yaml content (rosbag2 version 9) for what has been written so far."""
        start = self._opened_ns if self._first_ns is None else self._first_ns
        duration = 0 if self._last_ns is None else self._last_ns - start
        count = sum(t.message_count for t in self._topics.values())
        return {
            "rosbag2_bagfile_information": {
                "version": METADATA_VERSION,
                "storage_identifier": "mcap",
                "duration": {"nanoseconds": duration},
                "starting_time": {"nanoseconds_since_epoch": start},
                "message_count": count,
                "topics_with_message_count": [
                    {
                        "topic_metadata": {
                            "name": t.name,
                            "type": t.msg_type,
                            "serialization_format": "cdr",
                            "offered_qos_profiles": [q.to_dict() for q in t.offered_qos],
                            "type_description_hash": t.type_hash,
                        },
                        "message_count": t.message_count,
                    }
                    for t in self._topics.values()
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [self.mcap_path.name],
                "files": [
                    {
                        "path": self.mcap_path.name,
                        "starting_time": {"nanoseconds_since_epoch": start},
                        "duration": {"nanoseconds": duration},
                        "message_count": count,
                    }
                ],
                "custom_data": None,
                "ros_distro": self._ros_distro,
            }
        }

    def _write_metadata_file(self) -> None:
        """Replace metadata.yaml atomically (write a temporary file, then rename)."""
        text = yaml.safe_dump(self._metadata(), sort_keys=False, default_flow_style=False)
        tmp = self.metadata_path.with_name("metadata.yaml.tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, self.metadata_path)
        self._dirty = False


def iter_recovered_messages(
    mcap_path: str | os.PathLike[str],
) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """Every message in the complete records of an MCAP file, in file order, also when the
    file was cut short (writer killed: no summary, no footer, maybe half a chunk). Reading
    stops silently at the first incomplete or unreadable record; chunk CRCs are checked, so
    a cut chunk yields nothing rather than garbage."""
    with open(mcap_path, "rb") as stream:
        messages = NonSeekingReader(stream, validate_crcs=True).iter_messages(log_time_order=False)
        while True:
            try:
                item = next(messages)
            except StopIteration:
                return
            except _TRUNCATION_ERRORS:
                return
            yield item


def recover_bag(
    bag_dir: str | os.PathLike[str], output_dir: str | os.PathLike[str] | None = None
) -> Path:
    """Copy the readable part of a bag whose MCAP was cut short (recorder killed) into a
    new, finished bag that any reader opens; returns the new bag directory.

    Every message of the complete chunks is kept with its times, sequence, schema and the
    channel's QoS metadata. The new bag is ``<output_dir>/<name>_recovered`` (``output_dir``
    defaults to the bag's parent; never overwrites, see ``new_bag_directory``).
    """
    source = Path(bag_dir)
    mcap_files = sorted(source.glob("*.mcap")) if source.is_dir() else [source]
    if not mcap_files:
        raise FileNotFoundError(f"no .mcap file in {source}")
    name = source.name if source.is_dir() else source.stem
    target = new_bag_directory(
        source.parent if output_dir is None else output_dir, f"{name}_recovered"
    )
    with BagWriter(target) as writer:
        for mcap_file in mcap_files:
            for schema, channel, message in iter_recovered_messages(mcap_file):
                if channel.topic not in writer.message_counts:
                    definition = None
                    if schema is not None and schema.encoding in {"ros2msg", "ros2idl"}:
                        definition = MessageDefinition(
                            schema.name,
                            schema.encoding,
                            schema.data.decode(),
                            channel.metadata.get("topic_type_hash", ""),
                        )
                    writer.add_topic(
                        channel.topic,
                        schema.name if schema is not None else "",
                        parse_offered_qos(channel.metadata.get("offered_qos_profiles", "")),
                        definition,
                    )
                writer.write(
                    channel.topic,
                    message.data,
                    message.log_time,
                    message.publish_time,
                    message.sequence,
                )
    return target


# What a linear MCAP reader raises at a cut: EndOfFile (McapError) for a missing record,
# struct.error for a short field, CRCValidationError (ValueError) or ZstdError for a short
# chunk.
_TRUNCATION_ERRORS = (McapError, struct.error, ValueError, zstandard.ZstdError)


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
