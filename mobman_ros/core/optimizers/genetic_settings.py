"""The genetic algorithm's settings (:class:`GeneticSettings`), checked when made.

Their meaning is :mod:`mobman_ros.core.optimizers.genetic`'s (the paper's section 4);
ranges per field in ``_RANGES``; a bad value raises SettingsError naming the field.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from mobman_ros.core.errors import SettingsError

# name: (integer?, lower, upper, lower inclusive, upper inclusive)
_RANGES: dict[str, tuple[bool, float, float, bool, bool]] = {
    "population_size": (True, 2, 100_000, True, True),
    "generations": (True, 1, 100_000, True, True),
    "crossover_probability": (False, 0.0, 1.0, True, True),
    "mutation_probability": (False, 0.0, 1.0, True, True),
    "bits_per_parameter": (True, 1, 32, True, True),
    "immigration_fraction": (False, 0.0, 1.0, True, True),
    "scaling_multiple": (False, 1.0, 10.0, False, True),
    "penalty_fraction": (False, 0.0, 1.0, True, False),
    "seed": (True, 0, 2**63 - 1, True, True),
}


@dataclass(frozen=True)
class GeneticSettings:
    """GA parameters; defaults are the paper's typical set (section 5) and eq 42's f_max/20.

    ``generations`` counts evaluated populations (generation 0 is the random initial
    one), so a run makes ``population_size * generations`` evaluations.
    ``scaling_multiple``: the best individual's expected copies after linear scaling.
    ``immigration_fraction``: share of each new population replaced by random genomes.
    ``penalty_fraction``: torque penalty ``f_p = penalty_fraction * f_max`` (eq 42).
    """

    population_size: int = 50
    generations: int = 40
    crossover_probability: float = 0.8
    mutation_probability: float = 0.03
    bits_per_parameter: int = 10
    immigration_fraction: float = 0.1
    scaling_multiple: float = 2.0
    penalty_fraction: float = 0.05
    seed: int = 0

    def __post_init__(self) -> None:
        for name, (integer, lo, hi, lo_in, hi_in) in _RANGES.items():
            value = getattr(self, name)
            allowed = f"{'[' if lo_in else '('}{lo}, {hi}{']' if hi_in else ')'}"
            kind = "an integer" if integer else "a number"
            numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not numeric or (integer and not isinstance(value, int)):
                raise SettingsError(f"ga.{name} must be {kind} in {allowed}, got {value!r}")
            inside = (value >= lo if lo_in else value > lo) and (
                value <= hi if hi_in else value < hi
            )
            if not (math.isfinite(value) and inside):
                raise SettingsError(f"ga.{name} must be {kind} in {allowed}, got {value!r}")
            if not integer:
                object.__setattr__(self, name, float(value))

    @property
    def immigrant_count(self) -> int:
        """Genomes replaced by immigrants per generation: nearest integer, halves up."""
        return int(math.floor(self.immigration_fraction * self.population_size + 0.5))

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form, the inverse of :meth:`from_dict`."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any] | None) -> GeneticSettings:
        """Build from a mapping of overrides; unknown keys are refused by name.

        Integral floats (``50.0``) are accepted for the integer fields.
        """
        values = dict(values or {})
        unknown = sorted(set(values) - set(_RANGES))
        if unknown:
            raise SettingsError(
                f"unknown ga parameter(s) {unknown}; expected some of {sorted(_RANGES)}"
            )
        for name, value in values.items():
            integral_float = isinstance(value, float) and value.is_integer()
            if _RANGES[name][0] and integral_float:
                values[name] = int(value)
        return cls(**values)


__all__ = ["GeneticSettings"]
