"""The robot's parameters: a differential-drive platform carrying a 3-joint arm.

Defaults are the paper's section 5 robot as fixed by MODEL.md. All values SI: metres,
kilograms, kg m^2, radians, newton metres, m/s^2.

Generalised coordinates everywhere in the core (eq 1, MODEL.md):
``q = [x, y, heading, yaw, shoulder, elbow]`` = ``[x, y, theta3, theta4, theta5, theta6]``
with ``(x, y)`` the point P (middle of the driving-wheel axle, centre of the footprint)
in the world frame ``map``. Actuators: ``[right_wheel, left_wheel, yaw, shoulder, elbow]``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from mobman_ros.core.errors import SettingsError

JOINT_NAMES = ("base_x", "base_y", "base_yaw", "theta4", "theta5", "theta6")
ACTUATOR_NAMES = ("right_wheel", "left_wheel", "theta4", "theta5", "theta6")
ARM_JOINT_NAMES = ("theta4", "theta5", "theta6")
WHEEL_JOINT_NAMES = ("right_wheel", "left_wheel")


@dataclass(frozen=True)
class RobotParams:
    """Geometry, masses and limits of the mobile manipulator (SI units).

    Paper names in brackets: footprint ``l3 x d3 x h3``, wheel radius ``r``, track ``R``,
    links ``l4`` (vertical yaw column), ``l5`` (upper arm), ``l6`` (forearm).
    Links 4-6 are uniform slender rods; the platform is a uniform box about P.
    """

    platform_length: float = 1.4  # [l3] footprint along the heading, m
    platform_width: float = 1.0  # [d3] footprint across the heading, m
    platform_height: float = 0.2  # [h3] m (drawing only)
    platform_mass: float = 40.0  # [m3] kg
    platform_inertia: float | None = None  # kg m^2 about the vertical through P; None: box
    wheel_radius: float = 0.05  # [r] m
    track: float = 1.0  # [R] distance between the driving wheels, m
    column_length: float = 1.0  # [l4] m, vertical from P to the shoulder
    column_mass: float = 10.0  # [m4] kg
    upper_arm_length: float = 1.0  # [l5] m
    upper_arm_mass: float = 5.0  # [m5] kg
    forearm_length: float = 1.0  # [l6] m
    forearm_mass: float = 4.0  # [m6] kg
    gravity: float = 9.81  # m/s^2 along -z
    # Joint bounds (eq 16), rad: [lower, upper].
    yaw_limits: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    shoulder_limits: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    elbow_limits: tuple[float, float] = (-2.6, 2.6)
    # Torque bounds (eq 19): symmetric magnitude per actuator
    # [right_wheel, left_wheel, theta4, theta5, theta6], N m.
    torque_limits: tuple[float, float, float, float, float] = (20.0, 20.0, 60.0, 150.0, 60.0)

    def __post_init__(self) -> None:
        positive = (
            "platform_length",
            "platform_width",
            "platform_height",
            "platform_mass",
            "wheel_radius",
            "track",
            "column_length",
            "column_mass",
            "upper_arm_length",
            "upper_arm_mass",
            "forearm_length",
            "forearm_mass",
            "gravity",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise SettingsError(f"robot.{name} must be a finite number > 0, got {value!r}")
        if self.platform_inertia is not None and not (
            math.isfinite(self.platform_inertia) and self.platform_inertia > 0
        ):
            raise SettingsError(
                f"robot.platform_inertia must be > 0 or null, got {self.platform_inertia!r}"
            )
        for name in ("yaw_limits", "shoulder_limits", "elbow_limits"):
            lower, upper = _pair(name, getattr(self, name))
            if not lower < upper:
                raise SettingsError(f"robot.{name} needs lower < upper, got [{lower}, {upper}]")
            object.__setattr__(self, name, (lower, upper))
        limits = tuple(float(v) for v in np.asarray(self.torque_limits, dtype=float).ravel())
        if len(limits) != 5 or not all(math.isfinite(v) and v > 0 for v in limits):
            raise SettingsError(
                "robot.torque_limits must be 5 finite magnitudes > 0 "
                f"[right_wheel, left_wheel, theta4, theta5, theta6], got {self.torque_limits!r}"
            )
        object.__setattr__(self, "torque_limits", limits)

    @property
    def yaw_inertia(self) -> float:
        """Platform body inertia about the vertical through P, kg m^2 (box if unset)."""
        if self.platform_inertia is not None:
            return float(self.platform_inertia)
        return self.platform_mass * (self.platform_length**2 + self.platform_width**2) / 12.0

    @property
    def total_mass(self) -> float:
        """Mass of platform and arm, kg."""
        return self.platform_mass + self.column_mass + self.upper_arm_mass + self.forearm_mass

    @property
    def arm_joint_limits(self) -> np.ndarray:
        """Bounds of ``[theta4, theta5, theta6]`` as a (3, 2) array, rad."""
        return np.array([self.yaw_limits, self.shoulder_limits, self.elbow_limits])

    def max_manipulability(self) -> float:
        """``w_m`` of eq 21: the largest ``w = |l5 l6 sin(theta6) rho|`` the bounds allow.

        Found on a dense grid of (shoulder, elbow) inside the bounds, then refined
        locally; yaw does not enter ``w``. Cached per (lengths, bounds).
        """
        return _max_manipulability(
            self.upper_arm_length, self.forearm_length, self.shoulder_limits, self.elbow_limits
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (lists for tuples), the inverse of :meth:`from_dict`."""
        out = dataclasses.asdict(self)
        for key, value in out.items():
            if isinstance(value, tuple):
                out[key] = list(value)
        return out

    @classmethod
    def from_dict(cls, values: Mapping[str, Any] | None) -> RobotParams:
        """Build from a mapping of overrides; unknown keys are refused by name."""
        values = dict(values or {})
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise SettingsError(
                f"unknown robot parameter(s) {unknown}; expected some of {sorted(known)}"
            )
        kwargs: dict[str, Any] = {}
        for name, value in values.items():
            if name.endswith("_limits"):
                kwargs[name] = tuple(_floats(f"robot.{name}", value))
            elif name == "platform_inertia" and value is None:
                kwargs[name] = None
            else:
                kwargs[name] = _float(f"robot.{name}", value)
        return cls(**kwargs)


@functools.lru_cache(maxsize=64)
def _max_manipulability(
    l5: float, l6: float, shoulder: tuple[float, float], elbow: tuple[float, float]
) -> float:
    (s_lo, s_hi), (e_lo, e_hi) = shoulder, elbow

    def best_on(s_grid: np.ndarray, e_grid: np.ndarray) -> tuple[float, float, float]:
        s, e = np.meshgrid(s_grid, e_grid, indexing="ij")
        rho = l5 * np.cos(s) + l6 * np.cos(s + e)
        w = np.abs(l5 * l6 * np.sin(e) * rho)
        k = np.unravel_index(np.argmax(w), w.shape)
        return float(w[k]), float(s[k]), float(e[k])

    w, s0, e0 = best_on(np.linspace(s_lo, s_hi, 401), np.linspace(e_lo, e_hi, 401))
    ds, de = (s_hi - s_lo) / 400, (e_hi - e_lo) / 400
    w, _, _ = best_on(
        np.linspace(max(s_lo, s0 - ds), min(s_hi, s0 + ds), 201),
        np.linspace(max(e_lo, e0 - de), min(e_hi, e0 + de), 201),
    )
    return w


def _float(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SettingsError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise SettingsError(f"{name} must be finite, got {value!r}")
    return float(value)


def _floats(name: str, value: Any) -> list[float]:
    if not isinstance(value, (list, tuple)):
        raise SettingsError(f"{name} must be a list of numbers, got {value!r}")
    return [_float(f"{name}[{i}]", v) for i, v in enumerate(value)]


def _pair(name: str, value: Any) -> tuple[float, float]:
    numbers = _floats(f"robot.{name}", value)
    if len(numbers) != 2:
        raise SettingsError(f"robot.{name} must be [lower, upper], got {value!r}")
    return numbers[0], numbers[1]


__all__ = ["ACTUATOR_NAMES", "ARM_JOINT_NAMES", "JOINT_NAMES", "RobotParams", "WHEEL_JOINT_NAMES"]
