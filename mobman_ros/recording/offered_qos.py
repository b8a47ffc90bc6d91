"""The QoS a topic's publishers offered, as rosbag2 stores it in a channel's
``offered_qos_profiles`` metadata and in ``metadata.yaml`` (YAML, rosbag2's keys)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import yaml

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
