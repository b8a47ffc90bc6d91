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
complete chunks that a linear reader recovers (``recovery.iter_recovered_messages``), and
the directory is still a bag. ``spooled_writer.SpooledBagWriter`` keeps a writer thread that
flushes on a fixed period, so the loss after a SIGKILL is bounded by that period plus the
drain interval. The publishers' QoS: ``offered_qos``.

All methods of ``BagWriter`` are thread-safe.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, BinaryIO

import yaml
from mcap.writer import CompressionType, Writer

from mobman_ros.recording.message_definitions import (
    MessageDefinition,
    MessageDefinitionNotFound,
    message_definition,
)
from mobman_ros.recording.offered_qos import OfferedQos, dump_offered_qos

METADATA_VERSION = 9  # rosbag2 Jazzy
_NS = 1_000_000_000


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
