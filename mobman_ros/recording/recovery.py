"""Reading what a killed recorder left: the messages of an MCAP file's complete records, and
a finished copy of a bag cut short (crash safety: mobman_ros/recording/bag_writer.py)."""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from pathlib import Path

import zstandard
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader
from mcap.records import Channel, Message, Schema

from mobman_ros.recording.bag_writer import BagWriter, new_bag_directory
from mobman_ros.recording.message_definitions import MessageDefinition
from mobman_ros.recording.offered_qos import parse_offered_qos

# What a linear MCAP reader raises at a cut: EndOfFile (McapError) for a missing record,
# struct.error for a short field, CRCValidationError (ValueError) or ZstdError for a short
# chunk.
_TRUNCATION_ERRORS = (McapError, struct.error, ValueError, zstandard.ZstdError)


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
