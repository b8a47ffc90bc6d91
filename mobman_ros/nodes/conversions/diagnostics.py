"""Statuses in and out (``diagnostic_msgs/DiagnosticArray``, ``DiagnosticStatus``,
``KeyValue`` on ``/diagnostics``). What the nodes report, and when, is
:mod:`mobman_ros.nodes.diagnostics`; levels, names and keys are :mod:`mobman_ros.protocol`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from mobman_ros.nodes.conversions.stamps import header_msg
from mobman_ros.protocol.keys import KEY_OUTCOME
from mobman_ros.protocol.levels import Level
from mobman_ros.protocol.records import value_text


def diagnostic_status(
    name: str, level: Level, message: str, values: Mapping[str, Any], hardware_id: str = ""
) -> DiagnosticStatus:
    """A ``DiagnosticStatus`` (level as its byte); values as
    :func:`mobman_ros.protocol.records.value_text` writes them (floats with 6 significant
    digits, everything else as ``str``)."""
    pairs = [KeyValue(key=str(k), value=value_text(v)) for k, v in values.items()]
    return DiagnosticStatus(
        level=bytes([level]), name=name, message=message, hardware_id=hardware_id, values=pairs
    )


def diagnostic_array(stamp_ns: int, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    """A ``DiagnosticArray`` stamped ``stamp_ns`` (integer ns) holding ``statuses``."""
    return DiagnosticArray(header=header_msg(stamp_ns, ""), status=list(statuses))


def status_values(status: DiagnosticStatus) -> dict[str, str]:
    """The key/value pairs of a status as a dict."""
    return {kv.key: kv.value for kv in status.values}


def status_outcome(status: DiagnosticStatus) -> str | None:
    """A planning status's ``outcome`` value (compare with
    :class:`mobman_ros.protocol.records.Outcome`), None for a status without one."""
    return next((kv.value for kv in status.values if kv.key == KEY_OUTCOME), None)
