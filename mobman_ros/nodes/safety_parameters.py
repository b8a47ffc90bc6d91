"""The planner's safety parameters (``safety.*``, msg_docs/safety.md): specs and settings.

Read once at start (read-only); the stop plan's sample spacing and the detour's publication
lead come from the planner's ``output_dt`` and ``start_lead``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from mobman_ros.nodes.parameters import ParameterSpec
from mobman_ros.nodes.safety import SafetySettings


def safety_specs() -> list[ParameterSpec]:
    """``safety.margin``, ``safety.stop_lead``, ``safety.stop_torque_fraction``."""
    defaults = SafetySettings()
    return [
        ParameterSpec(
            "safety.margin",
            defaults.margin,
            "footprint growth of the swept obstacle checks of running and stop plans, m",
            (0.0, 10.0),
            read_only=True,
        ),
        ParameterSpec(
            "safety.stop_lead",
            defaults.stop_lead,
            "a stop plan starts this long after it is decided, s (delivery to the robot)",
            (0.0, 1.0),
            read_only=True,
        ),
        ParameterSpec(
            "safety.stop_torque_fraction",
            defaults.torque_fraction,
            "share of the torque bounds a stop may use (the emergency stop uses all)",
            (0.05, 1.0),
            read_only=True,
        ),
    ]


def safety_settings(values: Mapping[str, Any], output_dt: float, start_lead: float):
    """SafetySettings from the declared ``safety.*`` values and the planner's settings."""
    return SafetySettings(
        margin=float(values["safety.margin"]),
        stop_lead=float(values["safety.stop_lead"]),
        torque_fraction=float(values["safety.stop_torque_fraction"]),
        output_dt=float(output_dt),
        start_lead=float(start_lead),
    )
