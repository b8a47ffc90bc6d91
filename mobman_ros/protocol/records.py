"""The planner's ``planning`` statuses as typed records (ROS-free).

Each record is one status of ``mobman_planner: planning`` (msg_docs/planner_node.md,
"Diagnostics"): its level, its message (for humans and logs) and its values. The values
carry ``outcome`` (:class:`Outcome`), so a reader takes the record from the values with
:func:`planning_record` and never parses message text. Field names are the value keys
(:mod:`mobman_ros.protocol.keys`).

Values travel as ``KeyValue`` text, written by :func:`value_text` (floats with 6 significant
digits): ``from_values(text_values(r.to_values()))`` equals ``r`` up to that rounding.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, fields
from enum import StrEnum
from typing import ClassVar, get_type_hints

from mobman_ros.protocol.keys import KEY_OUTCOME
from mobman_ros.protocol.levels import Level

Value = str | float | int | bool


class Outcome(StrEnum):
    """What a planning status says about its request (the ``outcome`` value)."""

    PUBLISHED = "published"
    FAILED = "failed"
    STOPPED = "stopped"
    PROGRESS = "progress"


# The level of a planning status, by its outcome.
LEVELS = {
    Outcome.PUBLISHED: Level.OK,
    Outcome.FAILED: Level.ERROR,
    Outcome.STOPPED: Level.WARN,
    Outcome.PROGRESS: Level.OK,
}


class ProtocolError(ValueError):
    """A status's values do not make the record they claim to be."""


def value_text(value: Value) -> str:
    """The ``KeyValue.value`` text of a value: floats with 6 significant digits, everything
    else as ``str``."""
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def text_values(values: Mapping[str, Value]) -> dict[str, str]:
    """``values`` as a status carries them (:func:`value_text` of each)."""
    return {key: value_text(value) for key, value in values.items()}


def list_text(numbers: tuple[float, ...]) -> str:
    """``(5.0, nan, 3.25)`` -> ``"[5, nan, 3.25]"`` (6 significant digits)."""
    return "[" + ", ".join(f"{x:.6g}" for x in numbers) + "]"


def parse_list(text: str) -> tuple[float, ...]:
    """``"[1.5, 2, nan]"`` (or comma/space separated) as floats; ``None``/``null`` are nan.
    ProtocolError when an item is not a number."""
    items = [s for s in re.split(r"[\s,]+", text.strip().strip("[]()")) if s]
    try:
        return tuple(math.nan if s in {"None", "null"} else float(s) for s in items)
    except ValueError as exc:
        raise ProtocolError(f"expected a list of numbers like [1.5, 2, nan], got {text!r}") from exc


@dataclass(frozen=True)
class Record:
    """Base of the planning records: ``to_values`` and ``from_values`` by field type
    (``int``, ``float``, ``str``, ``tuple[float, ...]``; ``| None`` fields are optional and
    left out of the values when None)."""

    OUTCOME: ClassVar[Outcome]
    LEVEL: ClassVar[Level]
    MESSAGE: ClassVar[str]  # the message, a str.format template of the fields

    request: int

    def __init_subclass__(cls, *, outcome: Outcome, message: str, **kw) -> None:
        """A record class names its outcome (its level is the outcome's, LEVELS) and its
        message template: ``class RequestFailed(Record, outcome=..., message="...")``."""
        super().__init_subclass__(**kw)
        cls.OUTCOME, cls.LEVEL, cls.MESSAGE = outcome, LEVELS[outcome], message

    @property
    def message(self) -> str:
        """The status message (for humans and logs; readers use the values)."""
        return self.MESSAGE.format_map({f.name: getattr(self, f.name) for f in fields(self)})

    def to_values(self) -> dict[str, Value]:
        """The status values: ``outcome`` first, then each field that is not None."""
        values: dict[str, Value] = {KEY_OUTCOME: self.OUTCOME.value}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is not None:
                values[f.name] = list_text(value) if isinstance(value, tuple) else value
        return values

    @classmethod
    def from_values(cls, values: Mapping[str, str]) -> Record:
        """The record of a status's (text) values. ProtocolError when ``outcome`` is not
        this record's, a required value is missing or a value does not parse."""
        if values.get(KEY_OUTCOME) != cls.OUTCOME.value:
            raise ProtocolError(
                f"{cls.__name__} needs outcome {cls.OUTCOME.value!r}, "
                f"got {values.get(KEY_OUTCOME)!r}"
            )
        hints = get_type_hints(cls)
        kwargs = {}
        for f in fields(cls):
            text = values.get(f.name)
            if text is None:
                if f.default is MISSING:
                    raise ProtocolError(f"{cls.__name__} needs the value {f.name!r}")
                continue
            kwargs[f.name] = _parse(hints[f.name], f.name, text)
        return cls(**kwargs)


def _parse(hint: object, key: str, text: str) -> Value | tuple[float, ...]:
    kinds = getattr(hint, "__args__", (hint,)) if not _is_tuple(hint) else (hint,)
    kind = next(k for k in kinds if k is not type(None))
    if _is_tuple(kind):
        return parse_list(text)
    try:
        if kind is int:
            return int(text)
        if kind is float:
            return float(text)
    except ValueError as exc:
        raise ProtocolError(f"value {key!r}: expected {kind}, got {text!r}") from exc
    return text


def _is_tuple(hint: object) -> bool:
    return getattr(hint, "__origin__", None) is tuple


@dataclass(frozen=True)
class GenerationProgress(
    Record, outcome=Outcome.PROGRESS, message="request {request}: generation {generation}"
):
    """One GA generation (at most 10 Hz): costs over its valid individuals, the figures of
    its best (total torque N^2 m^2 s, manipulability summed over the via-points), the
    evaluations so far and the wall time since planning began (s)."""

    generation: int
    best_cost: float
    mean_cost: float
    best_so_far: float
    total_torque: float
    manipulability_sum: float
    valid: int
    evaluations: int
    elapsed_s: float


@dataclass(frozen=True)
class PlanPublished(
    Record, outcome=Outcome.PUBLISHED, message="request {request}: plan {plan} published ({start})"
):
    """A request's plan is out: its stamp text ``plan``, where it starts (``start``), how
    long after publishing it starts (``starts_in_s``, s), its figures, the search effort and
    the whole cost history (one entry per generation; nan where none was valid).
    ``via_points``, ``threads`` (those the search's population evaluation used) and the
    histories are always given by the planner."""

    source: str
    plan: str
    start: str
    starts_in_s: float
    duration_s: float
    total_torque: float
    manipulability_sum: float
    cost: float
    generations: int
    evaluations: int
    wall_time_s: float
    obstacles: int
    via_points: int | None = None
    history_best_cost: tuple[float, ...] | None = None
    history_mean_cost: tuple[float, ...] | None = None
    history_best_so_far: tuple[float, ...] | None = None
    threads: int | None = None


@dataclass(frozen=True)
class RequestFailed(Record, outcome=Outcome.FAILED, message="request {request} failed: {reason}"):
    """A request ended without a plan; ``reason`` says why."""

    source: str
    reason: str


@dataclass(frozen=True)
class RequestStopped(Record, outcome=Outcome.STOPPED, message="request {request} {reason}"):
    """A request stopped before its plan was out: superseded (``by`` the newer request's
    id when it never started) or cancelled; ``reason`` as in the message."""

    source: str
    reason: str
    by: int | None = None


RECORDS: dict[str, type[Record]] = {
    r.OUTCOME.value: r for r in (GenerationProgress, PlanPublished, RequestFailed, RequestStopped)
}


def planning_record(values: Mapping[str, str]) -> Record | None:
    """The record a planning status's values hold, by their ``outcome``; None for a status
    without one (a handover retry). ProtocolError for an unknown outcome or bad values."""
    outcome = values.get(KEY_OUTCOME)
    if outcome is None:
        return None
    if outcome not in RECORDS:
        raise ProtocolError(f"unknown outcome {outcome!r}; expected one of {sorted(RECORDS)}")
    return RECORDS[outcome].from_values(values)
