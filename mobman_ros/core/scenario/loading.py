"""A scenario from its YAML/JSON mapping form (``config/scenarios/``) or a YAML file:
unknown keys are refused by name, every value is checked (:mod:`.values`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from mobman_ros.core.errors import ScenarioError
from mobman_ros.core.optimizers.genetic import GeneticSettings
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.scenario.model import RegenerationSettings, Scenario, StartState
from mobman_ros.core.scenario.values import number, numbers, optional_number, vector

# The keys of a scenario mapping; any other is refused by name.
SCENARIO_KEYS = frozenset(
    {
        "method",
        "start_ee_velocity",
        "start_ee_acceleration",
        "name",
        "description",
        "path",
        "start",
        "goal",
        "acceleration_bounds",
        "weights",
        "via_points",
        "output_dt",
        "safety_margin",
        "obstacles",
        "robot",
        "ga",
        "regeneration",
    }
)
# Former names of scenario keys, still read as their new names: {former: new}. Saved files
# with a former name keep loading; a mapping with both names is refused.
RENAMED_KEYS = {"repair": "regeneration"}


def scenario_from_dict(data: Mapping[str, Any]) -> Scenario:
    """Build a Scenario from the YAML/JSON mapping form; unknown keys are refused by name."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"a scenario must be a mapping of keys, got {type(data).__name__}")
    data = _current_names(data)
    _only(data, SCENARIO_KEYS, "scenario")
    path = _section(data, "path")
    _only(path, {"waypoints", "duration", "times", "join_duration"}, "path")
    if "waypoints" not in path:
        raise ScenarioError("path.waypoints is missing: give at least one [x, y, z] point")
    waypoints = numbers("path.waypoints", path["waypoints"])
    if waypoints.size == 0:
        raise ScenarioError("path.waypoints is empty: give at least one [x, y, z] point")
    start = _section(data, "start")
    _only(start, {f.name for f in dataclasses.fields(StartState)}, "start")
    goal = _section(data, "goal")
    _only(goal, {"heading", "shoulder"}, "goal")
    bounds = _section(data, "acceleration_bounds")
    _only(bounds, {"heading", "shoulder"}, "acceleration_bounds")
    weights = _section(data, "weights")
    _only(weights, {"eps", "lam"}, "weights")
    regeneration = _section(data, "regeneration")
    _only(regeneration, {f.name for f in dataclasses.fields(RegenerationSettings)}, "regeneration")
    defaults = Scenario.__dataclass_fields__
    kwargs: dict[str, Any] = {
        "name": str(data.get("name", "scenario")),
        "method": str(data.get("method", defaults["method"].default)),
        "waypoints": waypoints,
        "duration": number("path.duration", path.get("duration", defaults["duration"].default)),
        "times": None if path.get("times") is None else numbers("path.times", path["times"]),
        "join_duration": number("path.join_duration", path.get("join_duration", 0.0)),
        "start": StartState(
            **{k: (v if k == "elbow" else number(f"start.{k}", v)) for k, v in start.items()}
        ),
        "goal_heading": optional_number("goal.heading", goal.get("heading")),
        "goal_shoulder": optional_number("goal.shoulder", goal.get("shoulder")),
        "eps": number("weights.eps", weights.get("eps", 1.0)),
        "lam": number("weights.lam", weights.get("lam", 1.0)),
        "obstacles": tuple(
            numbers(f"obstacles[{i}]", p) for i, p in enumerate(_list(data, "obstacles"))
        ),
        "robot": RobotParams.from_dict(_section(data, "robot")),
        "ga": GeneticSettings.from_dict(_section(data, "ga")),
        "regeneration": RegenerationSettings(
            **{k: _regeneration_value(k, v) for k, v in regeneration.items()}
        ),
    }
    for key in ("heading", "shoulder"):
        if key in bounds:
            kwargs[f"{key}_acceleration"] = vector(f"acceleration_bounds.{key}", bounds[key], 2)
    for key in ("start_ee_velocity", "start_ee_acceleration"):
        if key in data:
            kwargs[key] = vector(key, data[key], 3)
    for key in ("via_points",):
        if key in data:
            value = data[key]
            if isinstance(value, bool) or not isinstance(value, int):
                raise ScenarioError(f"{key} must be an integer, got {value!r}")
            kwargs[key] = value
    for key in ("output_dt", "safety_margin"):
        if key in data:
            kwargs[key] = number(key, data[key])
    return Scenario(**kwargs)


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario YAML file; every problem is a ScenarioError with a one-line reason."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ScenarioError(f"scenario file {path} does not exist") from None
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario file {path}: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ScenarioError(f"{path} is not valid YAML{where}") from None
    if data is None:
        raise ScenarioError(f"{path} is empty")
    scenario = scenario_from_dict(data)
    if "name" not in data:
        scenario = scenario.with_changes(name=path.stem)
    return scenario


def _current_names(data: Mapping[str, Any]) -> Mapping[str, Any]:
    """``data`` with each former key of RENAMED_KEYS under its new name."""
    for former, new in RENAMED_KEYS.items():
        if former in data:
            if new in data:
                raise ScenarioError(
                    f"both {new} and {former} (its former name) are given: keep only {new}"
                )
            data = {(new if k == former else k): v for k, v in data.items()}
    return data


def _only(mapping: Mapping[str, Any], allowed: set[str], where: str) -> None:
    unknown = sorted(set(mapping) - allowed)
    if unknown:
        raise ScenarioError(
            f"unknown key(s) {unknown} in {where}; expected some of {sorted(allowed)}"
        )


def _list(data: Mapping[str, Any], key: str) -> list[Any]:
    value = data.get(key) or []
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f"{key} must be a list, got {value!r}")
    return list(value)


def _section(data: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    value = data.get(key) or {}
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{key} must be a mapping, got {value!r}")
    return value


def _regeneration_value(key: str, value: Any) -> float | int:
    if key in ("max_multiple", "attempts", "seed"):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ScenarioError(f"regeneration.{key} must be a non-negative integer, got {value!r}")
        return value
    step = number(f"regeneration.{key}", value)
    if step <= 0:
        raise ScenarioError(f"regeneration.{key} must be > 0, got {step}")
    return step
