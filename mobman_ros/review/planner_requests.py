"""The planner's requests as it reported them in ``/diagnostics``: source, progress per
generation, outcome and the outcome's figures (``mobman_ros.protocol.records``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mobman_ros.protocol import names as sn
from mobman_ros.protocol.keys import (
    KEY_BEST_COST,
    KEY_BEST_SO_FAR,
    KEY_ELAPSED,
    KEY_EVALUATIONS,
    KEY_GENERATIONS,
    KEY_HISTORY_BEST,
    KEY_HISTORY_BEST_SO_FAR,
    KEY_HISTORY_MEAN,
    KEY_MANIPULABILITY,
    KEY_MEAN_COST,
    KEY_PLAN,
    KEY_TOTAL_TORQUE,
    KEY_WALL_TIME,
)
from mobman_ros.protocol.records import (
    GenerationProgress,
    Outcome,
    ProtocolError,
    Record,
    RequestFailed,
    RequestStopped,
    planning_record,
)
from mobman_ros.review.diagnostics import Status, integer, number, number_list
from mobman_ros.review.stamps import NS

# the figures of one generation in a progress status
PROGRESS_KEYS = (
    KEY_BEST_COST,
    KEY_MEAN_COST,
    KEY_BEST_SO_FAR,
    KEY_TOTAL_TORQUE,
    KEY_MANIPULABILITY,
    KEY_EVALUATIONS,
    KEY_ELAPSED,
)


@dataclass
class PlanRequest:
    """One planning request as the planner reported it.

    history: per-generation figures (G,) arrays ``generation, best_cost, mean_cost,
    best_so_far`` (from the outcome's history keys when present: complete; else from the
    throttled progress statuses); outcome: 'published', 'failed: ...', 'stopped: ...',
    'superseded by request N', or 'no outcome in the bag'; values: the outcome's values.
    """

    request: int
    first_ns: int
    started_ns: int
    source: str = "-"
    progress: list[dict[str, float]] = field(default_factory=list)
    outcome: str = "no outcome in the bag"
    outcome_ns: int | None = None
    values: dict[str, str] = field(default_factory=dict)
    history_complete: bool = False

    @property
    def plan_name(self) -> str | None:
        return self.values.get(KEY_PLAN) if self.outcome == "published" else None

    @property
    def generations(self) -> int | None:
        reported = integer(self.values, KEY_GENERATIONS)
        if reported is not None:
            return reported
        if not self.progress:
            return None
        return int(max(p["generation"] for p in self.progress)) + 1

    @property
    def planning_time(self) -> float | None:
        """Wall time s: the outcome's wall_time_s, else the last progress's elapsed_s."""
        wall = number(self.values, KEY_WALL_TIME)
        if wall is not None:
            return wall
        elapsed = [p["elapsed_s"] for p in self.progress if math.isfinite(p["elapsed_s"])]
        return max(elapsed) if elapsed else None

    def history(self) -> dict[str, np.ndarray]:
        """generation (G,) int and best_cost, mean_cost, best_so_far (G,) float (nan gaps)."""
        best = number_list(self.values.get(KEY_HISTORY_BEST))
        mean = number_list(self.values.get(KEY_HISTORY_MEAN))
        if best is not None and mean is not None and best.size == mean.size and best.size:
            so_far = number_list(self.values.get(KEY_HISTORY_BEST_SO_FAR))
            if so_far is None or so_far.size != best.size:
                so_far = np.fmin.accumulate(np.where(np.isnan(best), np.inf, best))
                so_far[np.isinf(so_far)] = np.nan
            return {
                "generation": np.arange(best.size),
                "best_cost": best,
                "mean_cost": mean,
                "best_so_far": so_far,
            }
        rows = sorted(
            {int(p["generation"]): p for p in self.progress}.values(),
            key=lambda p: p["generation"],
        )
        return {
            key: np.array([p[key] for p in rows], dtype=int if key == "generation" else float)
            for key in ("generation", "best_cost", "mean_cost", "best_so_far")
        }


def plan_requests(all_statuses: Sequence[Status]) -> list[PlanRequest]:
    """The planner's requests, by id, from its planning statuses (read as
    :mod:`mobman_ros.protocol.records` by their ``outcome`` value; a status without one, a
    handover retry, or with values that make no record, is skipped)."""
    requests: dict[int, PlanRequest] = {}
    for status in all_statuses:
        if not _is_planner(status):
            continue
        try:
            record = planning_record(status.values)
        except ProtocolError:
            continue
        if record is None:
            continue
        request = requests.get(record.request)
        if request is None:  # planning began elapsed_s before its first status
            started = status.time_ns
            if isinstance(record, GenerationProgress) and math.isfinite(record.elapsed_s):
                started -= int(record.elapsed_s * NS)
            request = PlanRequest(record.request, status.time_ns, started)
            requests[record.request] = request
        request.source = getattr(record, "source", request.source)
        if isinstance(record, GenerationProgress):
            figures = {k: float(getattr(record, k)) for k in PROGRESS_KEYS}
            request.progress.append({"generation": record.generation, **figures})
            continue
        request.outcome, request.outcome_ns = _outcome(record), status.time_ns
        if not (isinstance(record, RequestStopped) and record.by is not None):
            request.values = dict(status.values)
    for request in requests.values():
        history = request.history()
        count = integer(request.values, KEY_GENERATIONS)
        request.history_complete = bool(history["generation"].size) and (
            count is None or history["generation"].size >= count
        )
    return sorted(requests.values(), key=lambda r: r.request)


def _is_planner(status: Status) -> bool:
    return sn.PLANNER_PLANNING.matches(status.name) or (
        sn.is_node(status.hardware_id, sn.PLANNER_NODE)
        and status.name.endswith(sn.SEPARATOR + sn.PLANNER_PLANNING.topic)
    )


def _outcome(record: Record) -> str:
    """The final word on a request, as the review prints it."""
    if isinstance(record, RequestFailed):
        return f"failed: {record.reason}"
    if isinstance(record, RequestStopped):
        if record.by is not None:
            return f"superseded by request {record.by}"
        return f"stopped: {record.reason}"
    return Outcome.PUBLISHED.value
