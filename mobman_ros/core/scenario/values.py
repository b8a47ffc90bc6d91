"""A scenario's numbers, checked: each function returns the value or raises a
:class:`~mobman_ros.core.errors.ScenarioError` that names it (``name``) and says what was
expected."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mobman_ros.core.errors import ScenarioError


def number(name: str, value: Any) -> float:
    """A finite int or float (a bool is not a number here)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{name} must be a number, got {value!r}")
    return finite(name, value)


def optional_number(name: str, value: Any) -> float | None:
    """None, or a number as :func:`number` checks it."""
    return None if value is None else number(name, value)


def finite(name: str, value: Any) -> float:
    """``value`` as a finite float."""
    value = float(value)
    if not math.isfinite(value):
        raise ScenarioError(f"{name} must be finite, got {value}")
    return value


def positive(name: str, value: Any) -> float:
    """``value`` as a finite float > 0."""
    value = finite(name, value)
    if value <= 0:
        raise ScenarioError(f"{name} must be > 0, got {value}")
    return value


def numbers(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array of finite numbers (any shape)."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name} must be numbers, got {value!r}") from None
    if not np.all(np.isfinite(array)):
        raise ScenarioError(f"{name} contains NaN or infinite values")
    return array


def vector(name: str, value: Any, size: int) -> tuple[float, ...]:
    """``value`` as a tuple of ``size`` finite numbers."""
    array = numbers(name, value)
    if array.shape != (size,):
        raise ScenarioError(f"{name} must be a list of {size} numbers, got {value!r}")
    return tuple(float(v) for v in array)
