"""Angle wrapping and eq 41's hashed draws, one value at a time."""

from __future__ import annotations

import math

import numpy as np

from mobman_ros.core.kernels.jit import jit


@jit
def wrap(angle: float) -> float:
    """Wrap to (-pi, pi] exactly as ``pi - np.mod(pi - angle, 2 pi)`` (numpy's divmod)."""
    period = 2.0 * math.pi
    a = math.pi - angle
    m = a if -period < a < period else np.fmod(a, period)  # fmod is exact: a itself there
    if m != 0.0:
        if m < 0.0:
            m += period
    else:
        m = 0.0
    return math.pi - m


# --- eq 41's draws ----------------------------------------------------------------------
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_SALT_B = np.uint64(0xD1B54A32D192ED03)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


@jit
def _mix64(v: np.uint64) -> np.uint64:
    """SplitMix64 finaliser (wrapping uint64 arithmetic), as via_pass._mix64."""
    v = (v ^ (v >> np.uint64(30))) * _M1
    v = (v ^ (v >> np.uint64(27))) * _M2
    return v ^ (v >> np.uint64(31))


@jit
def individual_key(x: np.ndarray, seed: int) -> np.uint64:
    """via_pass.individual_keys for one parameter vector x (D,): a hash of its exact bits."""
    bits = x.view(np.uint64)
    key = np.uint64(seed) * _GOLDEN + np.uint64(1)
    for d in range(bits.shape[0]):
        key = _mix64(key ^ bits[d])
    return key


@jit
def draw_multiples(key: np.uint64, j: int, attempt: int, max_multiple: int) -> tuple[int, int]:
    """The integers (r_heading, r_shoulder) in [-max_multiple, max_multiple] of eq 41 for one
    individual's key, via-point j and attempt number: via_pass.draw_multiples, one entry."""
    span = np.uint64(2 * max_multiple + 1)
    salt = np.uint64(j * 1_000_003) + np.uint64(attempt) * np.uint64(7_919)
    a = _mix64(key ^ (salt * np.uint64(2) + np.uint64(1)))
    b = _mix64(a ^ _SALT_B)
    return np.int64(a % span) - max_multiple, np.int64(b % span) - max_multiple
