"""Statuses in and out (``diagnostic_msgs/DiagnosticArray``, ``DiagnosticStatus``,
``KeyValue`` on ``/diagnostics``). What the nodes report, and when, is
:mod:`mobman_ros.nodes.diagnostics`; levels, names and keys are :mod:`mobman_ros.protocol`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from mobman_ros.core.optimizers.base import GenerationRecord
from mobman_ros.nodes.conversions.stamps import header_msg
from mobman_ros.protocol.levels import Level


def diagnostic_status(
    name: str, level: Level, message: str, values: Mapping[str, Any], hardware_id: str = ""
) -> DiagnosticStatus:
    """A ``DiagnosticStatus`` (level as its byte); floats with 6 significant digits,
    everything else as ``str``."""
    pairs = [
        KeyValue(key=str(k), value=f"{v:.6g}" if isinstance(v, float) else str(v))
        for k, v in values.items()
    ]
    return DiagnosticStatus(
        level=bytes([level]), name=name, message=message, hardware_id=hardware_id, values=pairs
    )


def history_values(history: Sequence[GenerationRecord]) -> dict[str, str]:
    """The whole per-generation cost history for an outcome status (progress statuses are
    throttled): ``history_best_cost``, ``history_mean_cost``, ``history_best_so_far`` as
    ``"[c0, c1, ...]"`` (6 significant digits, ``nan`` for a generation with no valid
    individual)."""
    fields = {
        "history_best_cost": "best_cost",
        "history_mean_cost": "mean_cost",
        "history_best_so_far": "best_so_far",
    }
    return {
        key: "[" + ", ".join(f"{getattr(r, name):.6g}" for r in history) + "]"
        for key, name in fields.items()
    }


def diagnostic_array(stamp_ns: int, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    """A ``DiagnosticArray`` stamped ``stamp_ns`` (integer ns) holding ``statuses``."""
    return DiagnosticArray(header=header_msg(stamp_ns, ""), status=list(statuses))


def status_values(status: DiagnosticStatus) -> dict[str, str]:
    """The key/value pairs of a status as a dict."""
    return {kv.key: kv.value for kv in status.values}
