"""Node parameters: specs, the YAML files and validation by the core (no ROS graph)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mobman_ros.core.errors import PolygonError, ScenarioError, SettingsError, UnreachableError
from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.optimizers.genetic import GeneticSettings
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.scenario import RegenerationSettings, load_scenario
from mobman_ros.nodes.parameters import (
    fake_robot_settings,
    fake_robot_specs,
    planner_settings,
    planner_specs,
)


def defaults(specs) -> dict:
    return {s.name: s.default for s in specs}


def test_every_core_setting_is_a_described_parameter():
    names = {s.name for s in planner_specs()}
    for cls, prefix in (
        (RobotParams, "robot."),
        (GeneticSettings, "ga."),
        (RegenerationSettings, "regeneration."),
    ):
        assert {f"{prefix}{f.name}" for f in dataclasses.fields(cls)} <= names
    assert {"weights.eps", "weights.lam", "goal.heading", "start.elbow", "frame_id"} <= names
    for spec in planner_specs() + fake_robot_specs():
        descriptor = spec.descriptor()
        assert descriptor.description, spec.name
        if spec.bounds:
            lo, hi = spec.bounds
            assert lo <= spec.default <= hi, spec.name
            # the range is of the parameter's type: integer for an integer default
            integer = isinstance(spec.default, int)
            ranges = (descriptor.integer_range, descriptor.floating_point_range)
            assert [len(r) for r in ranges] == ([1, 0] if integer else [0, 1]), spec.name
            (declared,) = ranges[0] if integer else ranges[1]
            assert (declared.from_value, declared.to_value) == (lo, hi), spec.name
        else:
            assert not descriptor.integer_range and not descriptor.floating_point_range


def test_planner_yaml_is_the_paper_mixed_scenario(config_dir, params_from_file):
    values = defaults(planner_specs())
    from_file = params_from_file(config_dir / "planner.yaml")
    assert set(from_file) <= set(values), set(from_file) - set(values)
    values.update(from_file)
    settings = planner_settings(values)
    paper = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")
    ours = settings.template.with_changes(waypoints=paper.waypoints).to_dict()
    expected = paper.to_dict()
    ours.pop("name"), expected.pop("name")
    # the node plans every request with the general method; the scenario file is the paper's
    assert (ours.pop("method"), expected.pop("method")) == ("general", "paper")
    # and automatic goals: the general method's goals are genes (README, "Model decisions")
    assert ours.pop("goal") == {"heading": None, "shoulder": None}
    expected.pop("goal")
    assert ours == expected
    assert settings.frame_id == "map" and settings.replan_on_obstacles
    assert settings.static_obstacles == ()


def test_every_params_file_applies_in_any_namespace(config_dir):
    """Each ROS params file under config/ is keyed ``/**`` only: a node-name key matches the
    root namespace only, and under ``-r __ns:=/robot1`` the file would be silently ignored
    (test/nodes/test_several_robots.py runs the files in two namespaces)."""
    import yaml

    params_files = [
        p
        for p in sorted(config_dir.rglob("*.yaml"))
        if any(
            "ros__parameters" in v
            for v in (yaml.safe_load(p.read_text()) or {}).values()
            if isinstance(v, dict)
        )
    ]
    assert {p.name for p in params_files} >= {"planner.yaml", "fake_robot.yaml"}
    for path in params_files:
        assert list(yaml.safe_load(path.read_text())) == ["/**"], path


def test_yaml_float_parameters_are_written_as_floats(config_dir, params_from_file):
    """ROS parameters are statically typed: a double written as `1` would be refused."""
    specs = {s.name: s.default for s in planner_specs() + fake_robot_specs()}
    for path in ("planner.yaml", "fake_robot.yaml"):
        for name, value in params_from_file(config_dir / path).items():
            assert type(value) is type(specs[name]), f"{path}: {name} = {value!r}"


def test_nan_goals_mean_automatic_and_nan_inertia_means_box():
    settings = planner_settings(defaults(planner_specs()))
    assert settings.template.goal_heading is None and settings.template.goal_shoulder is None
    assert settings.template.robot.platform_inertia is None
    values = defaults(planner_specs()) | {"goal.heading": 1.5, "robot.platform_inertia": 9.0}
    settings = planner_settings(values)
    assert settings.template.goal_heading == 1.5
    assert settings.template.robot.yaw_inertia == 9.0


@pytest.mark.parametrize(
    ("changes", "error", "expected"),
    [
        ({"robot.wheel_radius": -0.05}, SettingsError, "robot.wheel_radius must be a finite"),
        ({"robot.yaw_limits": [1.0, -1.0]}, SettingsError, "yaw_limits needs lower < upper"),
        ({"robot.torque_limits": [1.0, 2.0]}, SettingsError, "torque_limits must be 5"),
        ({"weights.eps": 0.0, "weights.lam": 0.0}, ScenarioError, "both 0"),
        ({"ga.crossover_probability": 1.5}, SettingsError, "ga.crossover_probability"),
        ({"start.elbow": "sideways"}, ScenarioError, "start.elbow"),
        ({"output_dt": 9.0}, ScenarioError, "longer than the duration"),
        ({"handover_delay": 0.1, "start_lead": 0.2}, SettingsError, "must exceed start_lead"),
        ({"frame_id": ""}, SettingsError, "frame_id"),
        ({"static_obstacles": "[[[0, 0], [1, 1]]]"}, PolygonError, r"static_obstacles\[0\]"),
        ({"acceleration_bounds.heading": [1.0, 1.0]}, ScenarioError, "lower < upper"),
    ],
)
def test_invalid_values_raise_the_cores_errors(changes, error, expected):
    with pytest.raises(error, match=expected):
        planner_settings(defaults(planner_specs()) | changes)


def test_static_obstacles_parameter_is_parsed():
    text = "[[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]]"
    settings = planner_settings(defaults(planner_specs()) | {"static_obstacles": text})
    assert len(settings.static_obstacles) == 1 and settings.static_obstacles[0].shape == (4, 2)


def test_fake_robot_starts_where_the_paper_scenarios_start(config_dir, params_from_file):
    values = defaults(fake_robot_specs()) | params_from_file(config_dir / "fake_robot.yaml")
    settings = fake_robot_settings(values)
    q = settings.initial_q
    np.testing.assert_allclose(q[:3], [3.163, -0.581, 2.6779])
    np.testing.assert_allclose(q[4:], [0.8632, -1.7264], atol=1e-4)
    np.testing.assert_allclose(forward_kinematics(settings.robot, q), [2.0, 0.0, 1.0], atol=1e-12)
    assert settings.rate == 50.0 and not math.isnan(settings.start_tolerance)
    with pytest.raises(UnreachableError, match="out of the arm's reach"):
        fake_robot_settings(values | {"initial.ee": [9.0, 9.0, 1.0]})


def test_a_given_parameter_no_spec_declares_is_named_with_its_new_name():
    from mobman_ros.nodes.parameters import planner_specs, unknown_parameters

    given = ["ga.seed", "use_sim_time", "repair.seed", "handover_retrys"]
    lines = unknown_parameters(given, planner_specs())
    assert lines == [
        "parameter handover_retrys is not a parameter of this node and was ignored "
        "(msg_docs lists the node's parameters)",
        "parameter repair.seed is not a parameter of this node and was ignored: it was "
        "renamed regeneration.seed",
    ]
    assert unknown_parameters(["ga.seed", "regeneration.seed"], planner_specs()) == []
