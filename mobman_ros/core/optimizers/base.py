"""What every optimizer shares: the objective interface, the ranking rule, the records.

The optimizers know nothing of the robot. They drive an :class:`Objective` through a
batch of ``P`` real parameter vectors ``x: (P, D)`` inside ``[lower, upper]`` and read
back an :class:`Evaluation` of three arrays. Lower cost is better.

Ranking rule (shared by the GA and random search, eq 42's penalty):
``penalised = cost + f_p`` with ``f_p = penalty_fraction * f_max`` for an individual that
breaks a torque bound (eq 19), ``0`` otherwise, and ``+inf`` for an invalid one.
``f_max`` is :func:`cost_ceiling` of the costs at hand: per generation in the GA's
fitness, over the whole run for the candidate archive.
"""

from __future__ import annotations

import bisect
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Protocol, TypedDict

import numpy as np

from mobman_ros.core.errors import SettingsError

# Relative margin by which f_max exceeds the least value keeping F > 0; see cost_ceiling.
CEILING_MARGIN = 0.01


@dataclass
class Evaluation:
    """One evaluated batch of ``P`` individuals.

    ``cost: (P,)`` float, eq 21's f (lower is better), may be nan/inf where not valid;
    ``valid: (P,)`` bool, kinematically feasible (bounds, no slip, no collision);
    ``torque_ok: (P,)`` bool, the torque bounds of eq 19 hold;
    ``violation: (P,)`` float >= 0 or None, how far an invalid individual is from
    feasibility (0 for a valid one); optimizers that can use it rank invalid individuals
    by it (below every valid one) instead of discarding them alike.
    """

    cost: np.ndarray
    valid: np.ndarray
    torque_ok: np.ndarray
    violation: np.ndarray | None = field(default=None, kw_only=True)


class Objective(Protocol):
    """Anything with bounds ``lower, upper: (D,)`` and a deterministic batch evaluation."""

    lower: np.ndarray
    upper: np.ndarray

    def evaluate(self, x: np.ndarray) -> Evaluation:
        """Evaluate ``x: (P, D)``, every row within ``[lower, upper]``."""
        ...


@dataclass
class GenerationRecord:
    """One evaluated population (GA generation) or batch (random search).

    ``best_cost``/``mean_cost``: best and mean cost over this batch's valid individuals
    (nan if none); ``best_so_far``: cost of the run's best candidate under the ranking
    rule after this batch (nan if none yet; it only decreases unless a torque violator
    was best and the run's growing ``f_max`` pushes it behind a non-violator);
    ``evaluations``: cumulative count; ``elapsed_s``: wall time since the run began.
    """

    generation: int
    best_cost: float
    mean_cost: float
    best_so_far: float
    valid_count: int
    evaluations: int
    elapsed_s: float


@dataclass
class Candidate:
    """A valid individual: parameters ``x: (D,)``, its cost and whether torques hold."""

    x: np.ndarray
    cost: float
    torque_ok: bool


@dataclass
class OptimizerResult:
    """Outcome of a run.

    ``candidates``: up to ``keep`` best distinct valid individuals of the whole run, best
    first under the ranking rule; ``best`` is the first of them (None if nothing valid
    was seen); ``history``: one record per evaluated batch; ``cancelled``: the run ended
    because ``should_stop`` returned True.
    """

    best: Candidate | None
    candidates: list[Candidate] = field(default_factory=list)
    history: list[GenerationRecord] = field(default_factory=list)
    evaluations: int = 0
    cancelled: bool = False
    elapsed_s: float = 0.0


OnGeneration = Callable[[GenerationRecord], None]
ShouldStop = Callable[[], bool]


class RunOptions(TypedDict, total=False):
    """The keyword options every optimizer's run takes besides its own (``**options``),
    handed to :class:`SearchRun`: ``on_generation`` gets each history record right after
    its batch; ``should_stop()`` is asked before every batch, and True ends the run with
    ``cancelled=True`` and what it has; ``keep``: size of the candidate archive (10)."""

    on_generation: OnGeneration | None
    should_stop: ShouldStop | None
    keep: int


def usable(evaluation: Evaluation) -> np.ndarray:
    """``(P,)`` bool: valid and with a finite cost (a valid but non-finite cost is invalid)."""
    return np.asarray(evaluation.valid, dtype=bool) & np.isfinite(evaluation.cost)


def cost_ceiling(cost: np.ndarray, valid: np.ndarray, penalty_fraction: float) -> float:
    """``f_max`` of eq 42 for the valid entries of ``cost: (P,)``; nan if none is valid.

    With ``c_max`` the largest valid cost and ``a = penalty_fraction`` (< 1):
    ``f_max = (1 + CEILING_MARGIN) / (1 - a) * m`` where ``m = c_max`` if ``c_max > 0``,
    else the spread ``c_max - c_min`` of the valid costs (or 1 if they are all equal).
    The factor makes ``F = f_max - f - f_p`` strictly positive for every valid
    individual, even the costliest torque violator: ``F >= CEILING_MARGIN * m > 0``.
    The paper's costs (eq 21) are never negative, so ``m = c_max`` in practice.
    """
    mask = np.asarray(valid, dtype=bool) & np.isfinite(cost)
    if not mask.any():
        return math.nan
    good = np.asarray(cost, dtype=float)[mask]
    return ceiling_of(float(good.max()), float(good.min()), penalty_fraction)


def ceiling_of(c_max: float, c_min: float, penalty_fraction: float) -> float:
    """:func:`cost_ceiling` from the largest and least valid costs ``c_max >= c_min``
    (finite) alone: what the GA's fitness and the archive need, without the arrays."""
    if c_max > 0:
        scale = c_max
    elif c_max > c_min:
        scale = c_max - c_min
    else:
        scale = 1.0
    return (1.0 + CEILING_MARGIN) / (1.0 - penalty_fraction) * scale


def penalised_cost(
    cost: np.ndarray, valid: np.ndarray, torque_ok: np.ndarray, torque_penalty: float
) -> np.ndarray:
    """The ranking key ``(P,)``: ``cost + torque_penalty`` where torques break, +inf if invalid.

    ``torque_penalty`` is ``f_p = penalty_fraction * f_max`` (eq 42).
    """
    cost = np.asarray(cost, dtype=float)
    valid = np.asarray(valid, dtype=bool) & np.isfinite(cost)
    out = np.where(np.asarray(torque_ok, dtype=bool), cost, cost + torque_penalty)
    return np.where(valid, out, np.inf)


class CandidateArchive:
    """The ``keep`` best distinct valid individuals seen in a run (a record only).

    Because the run's ``f_max`` (hence the torque penalty) only grows, the archive keeps
    the ``keep`` cheapest torque-abiding and the ``keep`` cheapest torque-violating
    individuals apart; the overall best ``keep`` under any penalty are among them, and
    :meth:`ranked` merges them with the penalty of the whole run. Each group is a sorted
    list of ``(cost, row)`` (rows as tuples of floats: by cost, then by row in
    lexicographic order; rows distinct by value), so a generation's few rows that enter
    cost a few comparisons.
    """

    def __init__(self, dimension: int, keep: int, penalty_fraction: float) -> None:
        if isinstance(keep, bool) or not isinstance(keep, int) or keep < 1:
            raise SettingsError(f"keep must be an integer >= 1, got {keep!r}")
        self.keep = keep
        self.dimension = dimension
        self.penalty_fraction = penalty_fraction
        self._kept: dict[bool, list[tuple[float, tuple[float, ...]]]] = {True: [], False: []}
        self._rows: dict[bool, set[tuple[float, ...]]] = {True: set(), False: set()}
        self._c_min = math.inf
        self._c_max = -math.inf

    def add(self, x: np.ndarray, evaluation: Evaluation, mask: np.ndarray | None = None) -> None:
        """Merge the valid rows of ``x: (P, D)`` evaluated as ``evaluation``; a row already
        kept (or repeated in ``x``) keeps its first cost. ``mask``: ``usable(evaluation)``
        where the caller has it already."""
        mask = usable(evaluation) if mask is None else mask
        cost = np.asarray(evaluation.cost, dtype=float)
        good = cost[mask]
        if not good.size:
            return
        self._c_min = min(self._c_min, float(good.min()))
        self._c_max = max(self._c_max, float(good.max()))
        torque_ok = np.asarray(evaluation.torque_ok, dtype=bool)
        for ok, rows in ((True, mask & torque_ok), (False, mask & ~torque_ok)):
            kept = self._kept[ok]
            if not rows.any() or (
                len(kept) == self.keep and not (rows & (cost <= kept[-1][0])).any()
            ):
                continue  # none, or every one dearer than the last of a full group
            self._merge(ok, cost[rows].tolist(), x[rows].tolist())

    def _merge(self, ok: bool, costs: list[float], rows: list[list[float]]) -> None:
        """Insert the first occurrence of each row of group ``ok`` not kept yet where it can
        enter (a row dearer than the last of a full group cannot), keep the ``keep`` first."""
        kept, seen, batch = self._kept[ok], self._rows[ok], set()
        limit = kept[-1][0] if len(kept) == self.keep else math.inf
        for c, values in zip(costs, rows, strict=True):
            row = tuple(values)
            if row in seen or row in batch:
                continue
            batch.add(row)
            if c <= limit:
                seen.add(row)
                bisect.insort(kept, (c, row))
        for _, row in kept[self.keep :]:
            seen.discard(row)
        del kept[self.keep :]

    @property
    def torque_penalty(self) -> float:
        """``f_p`` of the whole run so far (0 before anything valid was seen)."""
        if self._c_max == -math.inf:
            return 0.0
        ceiling = ceiling_of(self._c_max, self._c_min, self.penalty_fraction)
        return self.penalty_fraction * ceiling

    def _group(self, ok: bool) -> tuple[np.ndarray, np.ndarray]:
        """The kept rows ``(M, D)`` and costs ``(M,)`` of group ``ok``, in order."""
        kept = self._kept[ok]
        xs = np.array([row for _, row in kept], dtype=float).reshape(len(kept), self.dimension)
        return xs, np.array([c for c, _ in kept], dtype=float)

    def _ranking(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """All kept rows: parameters, costs, torque flags and ranking keys."""
        (x_ok, c_ok), (x_bad, c_bad) = self._group(True), self._group(False)
        xs = np.concatenate([x_ok, x_bad])
        cs = np.concatenate([c_ok, c_bad])
        ok = np.concatenate([np.ones(len(c_ok), bool), np.zeros(len(c_bad), bool)])
        return xs, cs, ok, penalised_cost(cs, np.ones(len(cs), bool), ok, self.torque_penalty)

    def ranked(self) -> list[Candidate]:
        """Up to ``keep`` candidates, best first under the ranking rule."""
        xs, cs, ok, key = self._ranking()
        order = np.argsort(key, kind="stable")[: self.keep]
        return [Candidate(x=xs[i].copy(), cost=float(cs[i]), torque_ok=bool(ok[i])) for i in order]

    def best_cost(self) -> float:
        """Cost of the current best candidate, nan if none (the first of :meth:`ranked`).

        Each group is sorted by cost, so its first row has its least ranking key; the
        torque-abiding one wins ties, as it comes first in :meth:`_ranking`.
        """
        abiding, violating = self._kept[True], self._kept[False]
        if not violating:
            return abiding[0][0] if abiding else math.nan
        if abiding and abiding[0][0] <= violating[0][0] + self.torque_penalty:
            return abiding[0][0]
        return violating[0][0]


def checked_bounds(objective: Objective) -> tuple[np.ndarray, np.ndarray]:
    """``lower, upper: (D,)`` of ``objective`` as float arrays; refuses malformed bounds."""
    lower = np.asarray(objective.lower, dtype=float)
    upper = np.asarray(objective.upper, dtype=float)
    if lower.ndim != 1 or lower.shape != upper.shape or lower.size == 0:
        raise SettingsError(
            f"objective bounds must be two (D,) arrays with D >= 1, got shapes "
            f"{lower.shape} and {upper.shape}"
        )
    if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
        raise SettingsError("objective bounds must be finite")
    if np.any(lower > upper):
        bad = np.flatnonzero(lower > upper).tolist()
        raise SettingsError(f"objective bounds need lower <= upper; broken at parameters {bad}")
    return lower, upper


def checked_evaluation(evaluation: Evaluation, count: int) -> Evaluation:
    """The three fields of ``evaluation`` as ``(count,)`` float/bool arrays, or SettingsError."""
    cost = np.asarray(evaluation.cost, dtype=float)
    valid = np.asarray(evaluation.valid, dtype=bool)
    torque_ok = np.asarray(evaluation.torque_ok, dtype=bool)
    for name, value in (("cost", cost), ("valid", valid), ("torque_ok", torque_ok)):
        if value.shape != (count,):
            raise SettingsError(
                f"objective returned {name} of shape {value.shape}, expected ({count},)"
            )
    violation = getattr(evaluation, "violation", None)
    if violation is not None:
        violation = np.asarray(violation, dtype=float)
        if violation.shape != (count,):
            raise SettingsError(
                f"objective returned violation of shape {violation.shape}, expected ({count},)"
            )
    return Evaluation(cost=cost, valid=valid, torque_ok=torque_ok, violation=violation)


_FIELDS = ("cost", "valid", "torque_ok")


def joined(evaluations: Sequence[Evaluation]) -> Evaluation:
    """One evaluation of several batches, in order (cost, valid and torque_ok)."""
    return Evaluation(*(np.concatenate([getattr(e, f) for e in evaluations]) for f in _FIELDS))


def check_run_settings(
    optimizer: str, counts: Iterable[tuple[str, object, int]], penalty_fraction: float
) -> None:
    """SettingsError unless every ``(name, value, least)`` of ``counts`` is an integer >=
    least (a bool is not an integer here; the message names ``optimizer`` and the setting)
    and eq 42's ``penalty_fraction`` is in [0, 1)."""
    for name, value, least in counts:
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise SettingsError(f"{optimizer} {name} must be an integer >= {least}, got {value!r}")
    if not 0.0 <= penalty_fraction < 1.0:
        raise SettingsError(f"penalty_fraction must be in [0, 1), got {penalty_fraction!r}")


class SearchRun:
    """The bookkeeping every optimizer's run shares: the objective's checked bounds, the
    candidate archive, the evaluation count, the history, cancellation and the result.

    ``lower, upper: (D,)`` the bounds (:func:`checked_bounds`); :meth:`stop_requested` asks
    ``should_stop``; :meth:`evaluate` evaluates a batch (checked, counted); the caller adds
    what it keeps to :attr:`archive`, then :meth:`record` appends the history record of a
    batch and passes it to ``on_generation``; :meth:`result` is the run's outcome. The
    wall clock starts when the run is made.
    """

    def __init__(
        self,
        objective: Objective,
        penalty_fraction: float,
        *,
        on_generation: OnGeneration | None = None,
        should_stop: ShouldStop | None = None,
        keep: int = 10,
    ) -> None:
        self.lower, self.upper = checked_bounds(objective)
        self.archive = CandidateArchive(self.lower.size, keep, penalty_fraction)
        self.history: list[GenerationRecord] = []
        self.evaluations = 0
        self.cancelled = False
        self._objective = objective
        self._on_generation = on_generation
        self._should_stop = should_stop
        self._started = time.perf_counter()

    def stop_requested(self) -> bool:
        """Ask ``should_stop``; True (and the run cancelled) when it says stop."""
        if self._should_stop is not None and self._should_stop():
            self.cancelled = True
        return self.cancelled

    def evaluate(self, x: np.ndarray) -> Evaluation:
        """The checked evaluation of the batch ``x: (P, D)``, counted in :attr:`evaluations`."""
        evaluation = checked_evaluation(self._objective.evaluate(x), len(x))
        self.evaluations += len(x)
        return evaluation

    def record(
        self, evaluation: Evaluation, announce: bool = True, mask: np.ndarray | None = None
    ) -> GenerationRecord:
        """Append the history record of ``evaluation`` (after the archive has taken it) and,
        when ``announce``, pass it to ``on_generation``. ``mask``: ``usable(evaluation)``
        where the caller has it already."""
        mask = usable(evaluation) if mask is None else mask
        good = evaluation.cost[mask]
        record = GenerationRecord(
            generation=len(self.history),
            best_cost=float(good.min()) if good.size else math.nan,
            mean_cost=float(good.sum()) / good.size if good.size else math.nan,  # = mean()
            best_so_far=self.archive.best_cost(),
            valid_count=good.size,
            evaluations=self.evaluations,
            elapsed_s=time.perf_counter() - self._started,
        )
        self.history.append(record)
        if announce and self._on_generation is not None:
            self._on_generation(record)
        return record

    def result(self) -> OptimizerResult:
        """The outcome so far: the archive's candidates, the history, the count."""
        candidates = self.archive.ranked()
        return OptimizerResult(
            best=candidates[0] if candidates else None,
            candidates=candidates,
            history=self.history,
            evaluations=self.evaluations,
            cancelled=self.cancelled,
            elapsed_s=time.perf_counter() - self._started,
        )


__all__ = [
    "Candidate",
    "CandidateArchive",
    "Evaluation",
    "GenerationRecord",
    "Objective",
    "OnGeneration",
    "OptimizerResult",
    "RunOptions",
    "SearchRun",
    "ShouldStop",
    "check_run_settings",
    "checked_bounds",
    "checked_evaluation",
    "ceiling_of",
    "cost_ceiling",
    "joined",
    "penalised_cost",
    "usable",
]
