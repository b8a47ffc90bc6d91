"""The plan: a finely sampled whole-body trajectory and the plan file (MODEL.md, JSON).

``q, qd, qdd``: (S, 6) in ``[x, y, heading, theta4, theta5, theta6]`` (m, rad and their
rates); ``tau``: (S, 5) actuator torques ``[right_wheel, left_wheel, theta4, theta5,
theta6]`` (N m); ``ee_ref``: (S, 3) the end-effector position the path asks for (``map``, m).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mobman_ros.core.errors import ScenarioError
from mobman_ros.core.robot import ACTUATOR_NAMES, JOINT_NAMES

_ARRAYS = {"t": 1, "q": 6, "qd": 6, "qdd": 6, "tau": 5, "ee_ref": 3, "manipulability": 1}


@dataclass
class Plan:
    """One plan, as written to and read from the plan file."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    ee_ref: np.ndarray
    manipulability: np.ndarray
    metrics: dict[str, Any]
    history: list[dict[str, Any]] = field(default_factory=list)
    robot: dict[str, Any] = field(default_factory=dict)
    obstacles: list[list[list[float]]] = field(default_factory=list)
    ga: dict[str, Any] = field(default_factory=dict)
    scenario: dict[str, Any] = field(default_factory=dict)
    joint_names: tuple[str, ...] = JOINT_NAMES
    actuator_names: tuple[str, ...] = ACTUATOR_NAMES

    @property
    def duration(self) -> float:
        """Last sample time, s."""
        return float(self.t[-1])

    def to_dict(self) -> dict[str, Any]:
        """The plan file's JSON object (MODEL.md "The plan file")."""
        out: dict[str, Any] = {
            "joint_names": list(self.joint_names),
            "actuator_names": list(self.actuator_names),
        }
        for key in _ARRAYS:
            out[key] = np.asarray(getattr(self, key)).tolist()
        out.update(
            metrics=_plain(self.metrics),
            history=_plain(self.history),
            robot=self.robot,
            obstacles=self.obstacles,
            ga=self.ga,
            scenario=self.scenario,
        )
        return out

    def save(self, path: str | Path) -> None:
        """Write the plan file (JSON; non-finite numbers as null)."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=1, allow_nan=False))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Plan:
        """Read back :meth:`to_dict`; raises ScenarioError on a malformed file."""
        missing = [k for k in (*_ARRAYS, "metrics") if k not in data]
        if missing:
            raise ScenarioError(f"plan file lacks {missing}")
        arrays = {}
        for key, width in _ARRAYS.items():
            array = np.asarray(data[key], dtype=float)
            if width > 1 and (array.ndim != 2 or array.shape[1] != width):
                raise ScenarioError(f"plan file {key} must have rows of {width}")
            arrays[key] = array
        return cls(
            **arrays,
            metrics=dict(data["metrics"]),
            history=list(data.get("history", [])),
            robot=dict(data.get("robot", {})),
            obstacles=list(data.get("obstacles", [])),
            ga=dict(data.get("ga", {})),
            scenario=dict(data.get("scenario", {})),
            joint_names=tuple(data.get("joint_names", JOINT_NAMES)),
            actuator_names=tuple(data.get("actuator_names", ACTUATOR_NAMES)),
        )

    @classmethod
    def load(cls, path: str | Path) -> Plan:
        """Read a plan file written by :meth:`save`."""
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ScenarioError(f"cannot read plan file {path}: {exc}") from None
        return cls.from_dict(data)


def _plain(value: Any) -> Any:
    """JSON-safe copy: numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    return value
