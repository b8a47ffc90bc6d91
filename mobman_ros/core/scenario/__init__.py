"""A planning scenario: path, duration, obstacles, start, goals, bounds, weights, settings.

Loaded from YAML (see ``config/scenarios/``) or built in code. Every refusal is a
:class:`~mobman_ros.core.errors.ScenarioError` (or PolygonError) naming the bad key.
Frames and units: positions in ``map`` (m), angles rad, times s.

The dataclass and its parts are in :mod:`.model`, the mapping and YAML forms in
:mod:`.loading`, the checks of single values in :mod:`.values`; everything public is
importable from here.
"""

from mobman_ros.core.scenario.loading import (
    RENAMED_KEYS,
    SCENARIO_KEYS,
    load_scenario,
    scenario_from_dict,
)
from mobman_ros.core.scenario.model import (
    MAX_COORDINATE_M,
    MAX_DURATION_S,
    MAX_OUTPUT_SAMPLES,
    MAX_WAYPOINTS,
    MERGE_DISTANCE_M,
    MIN_TIME_STEP_S,
    PLANNING_METHODS,
    RegenerationSettings,
    Scenario,
    StartState,
)

__all__ = [
    "MAX_COORDINATE_M",
    "MAX_DURATION_S",
    "MAX_OUTPUT_SAMPLES",
    "MAX_WAYPOINTS",
    "MERGE_DISTANCE_M",
    "MIN_TIME_STEP_S",
    "PLANNING_METHODS",
    "RENAMED_KEYS",
    "SCENARIO_KEYS",
    "RegenerationSettings",
    "Scenario",
    "StartState",
    "load_scenario",
    "scenario_from_dict",
]
