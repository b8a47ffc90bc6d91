"""Central differences in time, against which the tests check every analytic rate."""

from __future__ import annotations

import numpy as np

STEP = 1e-6  # s, central-difference step


def central(f, t: np.ndarray) -> np.ndarray:
    """Central difference of f in time; f maps times (S,) to arrays indexed by those times."""
    return (f(t + STEP) - f(t - STEP)) / (2 * STEP)
