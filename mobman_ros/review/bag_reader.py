"""Read a recorded run: a rosbag2 bag directory or a bare ``.mcap``, every message decoded.

Decoding is mcap-ros2-support's (``read_ros2_messages``), which reads every message rclpy
serializes (notes/ros2-pip.md section 8). A file whose summary cannot be read (the recorder
was killed: no summary, no footer, maybe half a chunk) is read again linearly over the
complete chunks (``mobman_ros.recording.recovery.iter_recovered_messages``), so a cut bag
still gives everything that reached the disk.

Times are integer nanoseconds since the Unix epoch: ``log_time_ns`` is when the recorder
received the message.
"""

from __future__ import annotations

import os
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.reader import make_reader

from mobman_ros.recording.recovery import iter_recovered_messages

with warnings.catch_warnings():  # mcap_ros2.reader warns about its own deprecation at import
    warnings.simplefilter("ignore", DeprecationWarning)
    from mcap_ros2.decoder import DecoderFactory
    from mcap_ros2.reader import read_ros2_messages

MCAP_MAGIC = b"\x89MCAP0\r\n"
METADATA_FILE = "metadata.yaml"
DECODABLE_SCHEMA = "ros2msg"  # the only schema encoding mcap-ros2-support decodes
DECODABLE_MESSAGES = "cdr"


class BagReadError(Exception):
    """The path is not a readable bag: no such path, no MCAP file in it, or not MCAP."""


@dataclass(frozen=True)
class BagMessage:
    """One decoded message: topic, type 'pkg/msg/Type', receive time (ns) and the message
    (mcap-ros2-support's dynamic class: the ROS field names, sequences as lists)."""

    topic: str
    msg_type: str
    log_time_ns: int
    msg: Any


@dataclass
class BagContents:
    """Every decoded message of a bag, per topic in receive order.

    ``types``: topic -> type of every channel in the files (also those without decodable
    messages); ``truncated``: the files whose summary was unreadable and which were read
    linearly; ``notes``: one line per thing that could not be read.
    """

    source: Path
    mcap_files: tuple[Path, ...]
    messages: dict[str, list[BagMessage]] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)
    truncated: tuple[Path, ...] = ()
    notes: list[str] = field(default_factory=list)

    def find(self, name: str) -> list[BagMessage]:
        """Messages of the topic ``name`` ('/odom' or 'odom'): the exact topic, else the one
        topic whose last name component matches (a namespaced '/robot/odom'); [] if none."""
        name = "/" + name.lstrip("/")
        if name in self.messages:
            return self.messages[name]
        matches = [t for t in self.messages if t.rsplit("/", 1)[-1] == name[1:]]
        return self.messages[matches[0]] if len(matches) == 1 else []

    @property
    def message_count(self) -> int:
        return sum(len(m) for m in self.messages.values())

    @property
    def start_ns(self) -> int | None:
        """Receive time of the first message, or None for an empty bag."""
        firsts = [m[0].log_time_ns for m in self.messages.values() if m]
        return min(firsts) if firsts else None

    @property
    def end_ns(self) -> int | None:
        """Receive time of the last message, or None for an empty bag."""
        lasts = [m[-1].log_time_ns for m in self.messages.values() if m]
        return max(lasts) if lasts else None


def bag_files(path: str | os.PathLike[str]) -> list[Path]:
    """The MCAP files of a bag directory (metadata.yaml's ``relative_file_paths`` that exist,
    else every ``*.mcap`` in it), of a ``metadata.yaml``, or a bare ``.mcap`` file.
    Raises BagReadError when there is none."""
    source = Path(path)
    if source.is_file() and source.name == METADATA_FILE:
        source = source.parent
    if source.is_dir():
        files = _listed_files(source) or sorted(source.glob("*.mcap"))
        if not files:
            raise BagReadError(
                f"{source} is not a bag: no .mcap file and no usable {METADATA_FILE} in it"
            )
        return files
    if not source.exists():
        raise BagReadError(f"{source} does not exist; expected a bag directory or a .mcap file")
    if not source.is_file():
        raise BagReadError(f"{source} is not a regular file or a directory")
    return [source]


def _listed_files(bag_dir: Path) -> list[Path]:
    try:
        info = yaml.safe_load((bag_dir / METADATA_FILE).read_text())
        names = info["rosbag2_bagfile_information"]["relative_file_paths"]
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return []
    return [bag_dir / n for n in names if isinstance(n, str) and (bag_dir / n).is_file()]


def read_bag(path: str | os.PathLike[str]) -> BagContents:
    """Decode every message of the bag at ``path`` (see :func:`bag_files`).

    Raises BagReadError for a path that is no bag, or a file that is not MCAP (wrong magic).
    Messages that cannot be decoded (no ros2msg schema, a broken schema, bad CDR) are
    skipped with a note; so are the records after the cut of a truncated file.
    """
    files = bag_files(path)
    contents = BagContents(source=Path(path), mcap_files=tuple(files))
    collected: list[BagMessage] = []
    truncated = []
    for mcap_file in files:
        _check_magic(mcap_file)
        try:
            collected += _read_indexed(mcap_file, contents)
        except Exception as exc:  # noqa: BLE001 - any failure of the indexed read: go linear
            truncated.append(mcap_file)
            contents.notes.append(
                f"{mcap_file.name}: no readable summary ({type(exc).__name__}: "
                f"{' '.join(str(exc).split())[:120]}); read linearly: every complete chunk"
            )
            collected += _read_linear(mcap_file, contents)
    collected.sort(key=lambda m: m.log_time_ns)  # stable: file order within equal times
    for message in collected:
        contents.messages.setdefault(message.topic, []).append(message)
    contents.truncated = tuple(truncated)
    return contents


def _check_magic(mcap_file: Path) -> None:
    try:
        with open(mcap_file, "rb") as stream:
            magic = stream.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise BagReadError(f"cannot read {mcap_file}: {exc.strerror}") from None
    if magic != MCAP_MAGIC:
        raise BagReadError(
            f"{mcap_file} is not an MCAP file (its first bytes are not the MCAP magic)"
        )


def _read_indexed(mcap_file: Path, contents: BagContents) -> list[BagMessage]:
    """Read with the summary (seeking reader); raises when the summary is missing."""
    with open(mcap_file, "rb") as stream:
        summary = make_reader(stream).get_summary()
    if summary is None:
        raise ValueError("the file has no summary section")
    decodable, notes = [], []
    for channel in summary.channels.values():
        schema = summary.schemas.get(channel.schema_id)
        type_name = schema.name if schema is not None else "?"
        contents.types.setdefault(channel.topic, type_name)
        if _decodable(channel.message_encoding, schema):
            decodable.append(channel.topic)
        else:
            count = (
                summary.statistics.channel_message_counts.get(channel.id, 0)
                if summary.statistics
                else 0
            )
            notes.append(_undecodable_note(channel.topic, type_name, count))
    messages = (
        [
            BagMessage(m.channel.topic, m.schema.name, m.log_time_ns, m.ros_msg)
            for m in read_ros2_messages(str(mcap_file), topics=decodable)
        ]
        if decodable
        else []
    )
    contents.notes += notes
    return messages


def _read_linear(mcap_file: Path, contents: BagContents) -> list[BagMessage]:
    """Every message of the complete records, decoded one by one; failures are counted."""
    factory = DecoderFactory()
    decoders: dict[int, Any] = {}
    failed: Counter[str] = Counter()
    undecodable: Counter[tuple[str, str]] = Counter()
    out = []
    for schema, channel, message in iter_recovered_messages(mcap_file):
        type_name = schema.name if schema is not None else "?"
        contents.types.setdefault(channel.topic, type_name)
        if not _decodable(channel.message_encoding, schema):
            undecodable[(channel.topic, type_name)] += 1
            continue
        try:
            decoder = decoders.get(channel.id)
            if decoder is None:
                decoder = decoders[channel.id] = factory.decoder_for(
                    channel.message_encoding, schema
                )
            out.append(
                BagMessage(channel.topic, type_name, message.log_time, decoder(message.data))
            )
        except Exception:  # noqa: BLE001 - one bad message or schema: skip it, count it
            failed[channel.topic] += 1
    for (topic, type_name), count in undecodable.items():
        contents.notes.append(_undecodable_note(topic, type_name, count))
    for topic, count in failed.items():
        contents.notes.append(f"{topic}: {count} message(s) could not be decoded: skipped")
    return out


def _decodable(message_encoding: str, schema: Any) -> bool:
    return (
        message_encoding == DECODABLE_MESSAGES
        and schema is not None
        and schema.encoding == DECODABLE_SCHEMA
    )


def _undecodable_note(topic: str, type_name: str, count: int) -> str:
    return (
        f"{topic} ({type_name}): {count} message(s) without a ros2msg schema and cdr "
        "encoding: not decoded"
    )
