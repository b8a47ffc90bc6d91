"""Scenario loading: the paper's files, and every bad input refused with a message naming it.

Each bad case starts from ``paper_mixed.yaml``, changes one thing, writes the YAML and
loads it, so the refusal is the one a user of ``mobman-plan`` would see.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from mobman_ros.core.errors import (
    MessageError,
    PlanningInputError,
    PolygonError,
    ScenarioError,
    SettingsError,
)
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.scenario import (
    RegenerationSettings,
    Scenario,
    load_scenario,
    scenario_from_dict,
)

SCENARIOS = "config/scenarios"
PAPER = ("torque", "manipulability", "mixed", "obstacle")
BASE = yaml.safe_load(Path(f"{SCENARIOS}/paper_mixed.yaml").read_text())


def write(tmp_path, data, name="scenario.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return path


def changed(**sections):
    """A copy of the base mapping with keys set (``path__duration=3`` sets path.duration) or
    removed (``=REMOVE``)."""
    data = copy.deepcopy(BASE)
    for dotted, value in sections.items():
        *parents, key = dotted.split("__")
        target = data
        for parent in parents:
            target = target.setdefault(parent, {})
        if value is REMOVE:
            target.pop(key)
        else:
            target[key] = value
    return data


REMOVE = object()


# ------------------------------------------------------------------ the paper's files


@pytest.mark.parametrize("name", PAPER)
def test_paper_scenarios_load_with_the_papers_settings(name):
    s = load_scenario(f"{SCENARIOS}/paper_{name}.yaml")
    assert s.name == f"paper_{name}"
    np.testing.assert_array_equal(s.waypoints, [[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]])
    assert s.duration == 5.0 and s.via_points == 20 and s.output_dt == 0.05
    weights = {"torque": (1, 0), "manipulability": (0, 1), "mixed": (1, 1), "obstacle": (1, 1)}
    assert (s.eps, s.lam) == weights[name]
    assert (s.ga.population_size, s.ga.generations) == (50, 40)
    assert (s.ga.crossover_probability, s.ga.mutation_probability) == (0.8, 0.03)
    assert s.robot == RobotParams()
    assert len(s.obstacles) == (1 if name == "obstacle" else 0)
    assert s.start.elbow == "up"
    assert (s.goal_heading, s.goal_shoulder) == (2.6779, 0.9)
    # the start pose is 1.3 m behind the first waypoint, facing along the path's ground travel
    assert math.hypot(2.0 - s.start.x, 0.0 - s.start.y) == pytest.approx(1.3, abs=1e-3)
    assert s.start.heading == pytest.approx(math.atan2(2.0, -4.0), abs=1e-4)


def test_name_defaults_to_the_file_stem(tmp_path):
    data = changed(name=REMOVE)
    assert load_scenario(write(tmp_path, data, "my_run.yaml")).name == "my_run"


def test_defaults_fill_what_the_file_leaves_out(tmp_path):
    minimal = {"path": {"waypoints": [[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]]}}
    s = load_scenario(write(tmp_path, minimal))
    assert s.duration == 5.0 and (s.eps, s.lam) == (1.0, 1.0)
    assert s.goal_heading is None and s.goal_shoulder is None
    assert s.start_ee_velocity == (0.0, 0.0, 0.0)


def test_timed_path_takes_its_duration_from_the_stamps():
    s = Scenario(waypoints=np.array([[2, 0, 1], [0, 1, 1.5], [-2, 2, 2]]), times=[1.0, 2.0, 4.0])
    np.testing.assert_array_equal(s.times, [0.0, 1.0, 3.0])
    assert s.duration == 3.0


def test_repeated_waypoints_are_merged():
    s = Scenario(waypoints=np.array([[2, 0, 1], [2, 0, 1], [-2, 2, 2]]))
    np.testing.assert_array_equal(s.waypoints, [[2, 0, 1], [-2, 2, 2]])
    still = Scenario(waypoints=np.array([[1.0, 0.0, 1.5]]))  # one point: stand still
    np.testing.assert_array_equal(still.waypoints, [[1.0, 0.0, 1.5], [1.0, 0.0, 1.5]])


# A saved file's eq-41 section under its former name, with values other than the defaults.
SAVED_REGENERATION = {
    "heading_step": 0.05,
    "shoulder_step": 0.02,
    "max_multiple": 2,
    "attempts": 5,
    "seed": 9,
}


def test_the_former_repair_section_loads_as_the_regeneration_section(tmp_path):
    new = load_scenario(write(tmp_path, changed(regeneration=SAVED_REGENERATION), "new.yaml"))
    old = load_scenario(write(tmp_path, changed(repair=SAVED_REGENERATION), "old.yaml"))
    assert old.regeneration == RegenerationSettings(**SAVED_REGENERATION)
    assert old.to_dict() == new.to_dict()
    with pytest.raises(ScenarioError, match=r"regeneration\.attempts"):
        load_scenario(write(tmp_path, changed(repair={"attempts": -1})))


def test_the_regeneration_section_under_both_names_is_refused(tmp_path):
    both = changed(regeneration=SAVED_REGENERATION, repair=SAVED_REGENERATION)
    with pytest.raises(ScenarioError, match="both regeneration and repair"):
        load_scenario(write(tmp_path, both))


# ------------------------------------------------------------------ refusals, by key

NAN, INF = float("nan"), float("inf")
BOWTIE = [[0, 0], [1, 1], [1, 0], [0, 1]]

BAD = [
    # unknown keys, at every level
    ("unknown-top", changed(colour="red"), ScenarioError, r"colour"),
    ("unknown-path", changed(path__speed=1.0), ScenarioError, r"\['speed'\] in path"),
    ("unknown-start", changed(start__z=1.0), ScenarioError, r"\['z'\] in start"),
    ("unknown-goal", changed(goal__elbow=0.1), ScenarioError, r"\['elbow'\] in goal"),
    ("unknown-weights", changed(weights__mu=1.0), ScenarioError, r"\['mu'\] in weights"),
    ("unknown-bounds", changed(acceleration_bounds__yaw=[0, 1]), ScenarioError, r"'yaw'"),
    ("unknown-regeneration", changed(regeneration={"tries": 3}), ScenarioError,
     r"\['tries'\] in regeneration"),
    ("unknown-robot", changed(robot={"wheels": 4}), SettingsError, r"robot parameter.*wheels"),
    ("unknown-ga", changed(ga__elitism=True), SettingsError, r"elitism"),
    # NaN and infinities
    ("nan-waypoint", changed(path__waypoints=[[2, NAN, 1], [0, 0, 1]]), ScenarioError,
     r"path\.waypoints"),
    ("nan-duration", changed(path__duration=NAN), ScenarioError, r"path\.duration"),
    ("inf-start", changed(start__x=INF), ScenarioError, r"start\.x"),
    ("nan-goal", changed(goal__shoulder=NAN), ScenarioError, r"goal\.shoulder"),
    ("nan-eps", changed(weights__eps=NAN), ScenarioError, r"weights\.eps"),
    ("nan-vertex", changed(obstacles=[[[0, 0], [1, NAN], [1, 1]]]), ScenarioError,
     r"obstacles\[0\]"),
    ("nan-robot", changed(robot={"forearm_mass": NAN}), SettingsError, r"robot\.forearm_mass"),
    ("nan-ga", changed(ga__crossover_probability=NAN), SettingsError, r"ga\.crossover"),
    ("nan-times", changed(path__times=[0, NAN]), ScenarioError, r"path\.times"),
    # the path
    ("empty-path", changed(path__waypoints=[]), ScenarioError, r"path\.waypoints is empty"),
    ("no-waypoints", changed(path__waypoints=REMOVE), ScenarioError,
     r"path\.waypoints is missing"),
    ("2d-points", changed(path__waypoints=[[1, 2], [3, 4]]), ScenarioError,
     r"path\.waypoints must be a list of \[x, y, z\]"),
    ("ragged-points", changed(path__waypoints=[[1, 2, 3], [3, 4]]), ScenarioError,
     r"path\.waypoints must be numbers"),
    ("text-points", changed(path__waypoints="here"), ScenarioError, r"path\.waypoints"),
    ("times-count", changed(path__times=[0, 1, 2]), ScenarioError, r"path\.times must be 2"),
    ("times-order", changed(path__times=[3, 1]), ScenarioError, r"path\.times must be strictly"),
    # bad types and values
    ("text-duration", changed(path__duration="five"), ScenarioError,
     r"path\.duration must be a number"),
    ("zero-duration", changed(path__duration=0), ScenarioError, r"duration must be > 0"),
    ("bool-x", changed(start__x=True), ScenarioError, r"start\.x must be a number"),
    ("bad-elbow", changed(start__elbow="sideways"), ScenarioError, r"start\.elbow"),
    ("text-goal", changed(goal__heading="north"), ScenarioError, r"goal\.heading"),
    ("text-eps", changed(weights__eps="high"), ScenarioError, r"weights\.eps"),
    ("negative-eps", changed(weights__eps=-1.0), ScenarioError, r"eps must be >= 0"),
    ("negative-lam", changed(weights__lam=-0.5), ScenarioError, r"lam must be >= 0"),
    ("no-weights", changed(weights={"eps": 0, "lam": 0}), ScenarioError, r"eps and lam"),
    ("float-via", changed(via_points=20.5), ScenarioError, r"via_points must be an integer"),
    ("bool-via", changed(via_points=True), ScenarioError, r"via_points must be an integer"),
    ("few-via", changed(via_points=2), ScenarioError, r"via_points must be an integer in"),
    ("long-dt", changed(output_dt=6.0), ScenarioError, r"output_dt 6\.0 s is longer"),
    ("negative-margin", changed(safety_margin=-0.1), ScenarioError, r"safety_margin"),
    ("reversed-bounds", changed(acceleration_bounds__heading=[1.0, -1.0]), ScenarioError,
     r"heading_acceleration needs lower < upper"),
    ("text-bounds", changed(acceleration_bounds__shoulder=["a", 1]), ScenarioError,
     r"acceleration_bounds\.shoulder"),
    ("negative-attempts", changed(regeneration={"attempts": -1}), ScenarioError,
     r"regeneration\.attempts"),
    ("zero-step", changed(regeneration={"heading_step": 0}), ScenarioError,
     r"regeneration\.heading_step"),
    ("negative-length", changed(robot={"upper_arm_length": -1.0}), SettingsError,
     r"robot\.upper_arm_length"),
    ("reversed-limits", changed(robot={"yaw_limits": [1.0, -1.0]}), SettingsError,
     r"robot\.yaw_limits"),
    ("four-torques", changed(robot={"torque_limits": [1, 2, 3, 4]}), SettingsError,
     r"robot\.torque_limits"),
    ("text-mass", changed(robot={"column_mass": "heavy"}), SettingsError, r"robot\.column_mass"),
    ("zero-population", changed(ga__population_size=0), SettingsError, r"ga\.population_size"),
    ("big-mutation", changed(ga__mutation_probability=2.0), SettingsError,
     r"ga\.mutation_probability"),
    ("start-not-mapping", changed(start=5), ScenarioError, r"start must be a mapping"),
    ("path-not-mapping", changed(path=[1, 2]), ScenarioError, r"path must be a mapping"),
    # polygons
    ("two-vertices", changed(obstacles=[[[0, 0], [1, 1]]]), PolygonError, r"obstacle 0"),
    ("bowtie", changed(obstacles=[[[5, 5], [6, 5], [6, 6], [5, 6]], BOWTIE]), PolygonError,
     r"obstacle 1"),
    ("collinear", changed(obstacles=[[[0, 0], [1, 1], [2, 2]]]), PolygonError, r"collinear"),
    ("repeated-vertex", changed(obstacles=[[[0, 0], [1, 0], [1, 0], [0, 1]]]), PolygonError,
     r"coincide"),
    ("text-vertex", changed(obstacles=["square"]), ScenarioError, r"obstacles\[0\]"),
]  # fmt: skip


@pytest.mark.parametrize(("data", "error", "match"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_scenarios_are_refused_naming_the_key(tmp_path, data, error, match):
    with pytest.raises(error, match=match):
        load_scenario(write(tmp_path, data))


def test_every_refusal_is_a_planning_input_error():
    for error in (ScenarioError, SettingsError, MessageError, PolygonError):
        assert issubclass(error, PlanningInputError)


@pytest.mark.parametrize(
    ("data", "key"),
    [
        pytest.param(changed(obstacles=5), "obstacles", id="obstacles-number"),
        pytest.param(changed(robot=5), "robot", id="robot-number"),
        pytest.param(changed(ga=5), "ga", id="ga-number"),
        pytest.param(changed(acceleration_bounds__heading=[1.0]), "heading", id="one-bound"),
        pytest.param(changed(acceleration_bounds__heading=5), "heading", id="scalar-bound"),
    ],
)
def test_sections_of_the_wrong_type_are_refused_naming_the_key(tmp_path, data, key):
    with pytest.raises(ScenarioError, match=key):
        load_scenario(write(tmp_path, data))


# ------------------------------------------------------------------ the file itself


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "nope.yaml")


def test_invalid_yaml_names_the_line(tmp_path):
    path = write(tmp_path, "path:\n  waypoints: [[1, 2, 3]\n  duration: 5\n")
    with pytest.raises(ScenarioError, match=r"not valid YAML at line \d+"):
        load_scenario(path)


def test_empty_file(tmp_path):
    with pytest.raises(ScenarioError, match="is empty"):
        load_scenario(write(tmp_path, ""))


def test_a_list_is_not_a_scenario(tmp_path):
    with pytest.raises(ScenarioError, match="must be a mapping"):
        load_scenario(write(tmp_path, "- 1\n- 2\n"))


# ------------------------------------------------------------------ round trip


def test_to_dict_keeps_every_setting():
    s = load_scenario(f"{SCENARIOS}/paper_obstacle.yaml")
    d = s.to_dict()
    assert d["path"]["waypoints"] == s.waypoints.tolist()
    assert d["weights"] == {"eps": 1.0, "lam": 1.0}
    assert d["obstacles"] == [p.tolist() for p in s.obstacles]
    assert d["robot"] == RobotParams().to_dict()
    assert d["ga"]["population_size"] == 50


@pytest.mark.parametrize("name", PAPER)
def test_to_dict_round_trips_through_scenario_from_dict(name):
    s = load_scenario(f"{SCENARIOS}/paper_{name}.yaml")
    again = scenario_from_dict(s.to_dict())
    assert again.to_dict() == s.to_dict()
