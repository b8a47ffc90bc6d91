"""The nodes' ROS parameters: specifications, descriptors and the typed settings they make.

Every planner parameter maps onto a field of the core's Scenario, RobotParams,
GeneticSettings or RegenerationSettings (``robot.<field>``, ``ga.<field>``,
``regeneration.<field>``, ``weights.eps``...), so validation is the core's:
:func:`planner_settings` builds the settings from a flat ``{name: value}`` mapping and
raises the core's PlanningInputError with its message, which the nodes return as the
reason of a refused parameter set.
Conventions: NaN means "automatic" (``goal.*``) or "uniform box" (``robot.platform_inertia``);
pairs ``[lower, upper]`` and the five torque limits are double arrays.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar, get_type_hints

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from mobman_ros.core.errors import SettingsError
from mobman_ros.core.inverse_kinematics import start_configuration
from mobman_ros.core.optimizers.genetic import GeneticSettings
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.scenario import RegenerationSettings, Scenario, scenario_from_dict
from mobman_ros.nodes.conversions import parse_polygons

T = TypeVar("T")


@dataclass(frozen=True)
class ParameterSpec:
    """One declared parameter: default (its type is the parameter's type), description and
    optional inclusive ``bounds``, an integer range for an integer default and a
    floating-point range otherwise."""

    name: str
    default: Any
    description: str
    bounds: tuple[float, float] | None = None
    read_only: bool = False

    def descriptor(self) -> ParameterDescriptor:
        descriptor = ParameterDescriptor(
            name=self.name, description=self.description, read_only=self.read_only
        )
        if self.bounds is None:
            return descriptor
        lo, hi = self.bounds
        if isinstance(self.default, int) and not isinstance(self.default, bool):
            descriptor.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
        else:
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
            ]
        return descriptor


_ROBOT_DESCRIPTIONS = {
    "platform_length": "[l3] footprint length along the heading, m",
    "platform_width": "[d3] footprint width across the heading, m",
    "platform_height": "[h3] platform height, m (drawing only)",
    "platform_mass": "[m3] platform mass, kg",
    "platform_inertia": "platform inertia about the vertical through P, kg m^2; NaN = box",
    "wheel_radius": "[r] driving wheel radius, m",
    "track": "[R] distance between the driving wheels, m",
    "column_length": "[l4] vertical column from P to the shoulder, m",
    "column_mass": "[m4] column mass, kg",
    "upper_arm_length": "[l5] upper arm length, m",
    "upper_arm_mass": "[m5] upper arm mass, kg",
    "forearm_length": "[l6] forearm length, m",
    "forearm_mass": "[m6] forearm mass, kg",
    "gravity": "gravity along -z, m/s^2",
    "yaw_limits": "theta4 bounds [lower, upper], rad (eq 16)",
    "shoulder_limits": "theta5 bounds [lower, upper], rad (eq 16)",
    "elbow_limits": "theta6 bounds [lower, upper], rad (eq 16)",
    "torque_limits": "torque bounds [right_wheel, left_wheel, theta4, theta5, theta6], N m (eq 19)",
}

_GA_DESCRIPTIONS = {
    "population_size": ("individuals per generation", (2, 100_000)),
    "generations": ("evaluated populations (generation 0 is the random one)", (1, 100_000)),
    "crossover_probability": ("single-point crossover probability p_c", (0.0, 1.0)),
    "mutation_probability": ("bitwise mutation probability p_m", (0.0, 1.0)),
    "bits_per_parameter": ("bits per encoded acceleration (eq 40)", (1, 32)),
    "immigration_fraction": ("share of each population replaced by random genomes", (0.0, 1.0)),
    "scaling_multiple": ("expected copies of the best after linear fitness scaling", (1.0, 10.0)),
    "penalty_fraction": ("torque penalty f_p as a fraction of f_max (eq 42)", (0.0, 1.0)),
    "seed": ("random seed: same seed and inputs give the same plan", (0, 2**63 - 1)),
}

_REGENERATION_DESCRIPTIONS = {
    "heading_step": "eq 41 random-walk step Delta for theta3, rad",
    "shoulder_step": "eq 41 random-walk step Delta for theta5, rad",
    "max_multiple": "eq 41 multiples r drawn from [-max_multiple, max_multiple]",
    "attempts": "eq 41 draws per invalid via-point before the individual is infeasible",
    "seed": "seed of the eq 41 draws",
}


def robot_specs() -> list[ParameterSpec]:
    """``robot.<field>`` for every RobotParams field, defaults the paper's robot."""
    defaults = RobotParams()
    specs = []
    for f in dataclasses.fields(RobotParams):
        value = getattr(defaults, f.name)
        if value is None:
            value = math.nan
        elif isinstance(value, tuple):
            value = [float(v) for v in value]
        else:
            value = float(value)
        specs.append(ParameterSpec(f"robot.{f.name}", value, _ROBOT_DESCRIPTIONS[f.name]))
    return specs


# The template Scenario's values that are planner parameters: name (the mapping form's
# section.key; a top-level key or path.duration alone) -> (description, bounds or None).
# Defaults are the Scenario's own (NaN for an automatic goal).
_SCENARIO_DESCRIPTIONS = {
    "duration": (
        "T, s: duration of a path whose pose stamps do not increase (rest-to-rest timing)",
        (0.01, 3600.0),
    ),
    "via_points": ("N via-points t_j = j T / (N - 1)", (3, 1000)),
    "output_dt": ("sample spacing of the published trajectories, s", (0.001, 10.0)),
    "safety_margin": ("footprint growth for the via-point obstacle test, m", (0.0, 10.0)),
    "weights.eps": ("eps of eq 21: weight of integral(tau^T tau dt)", None),
    "weights.lam": ("lam of eq 21: weight of integral((w_m - w) dt)", None),
    "start.x": ("start platform x, m (when no robot state is fresh)", None),
    "start.y": ("start platform y, m (when no robot state is fresh)", None),
    "start.heading": ("start platform heading theta3, rad", None),
    "start.elbow": ("elbow branch of the start IK: 'up' or 'down'", None),
    "goal.heading": ("theta3 at T, rad; NaN = automatic", None),
    "goal.shoulder": ("theta5 at T, rad; NaN = the start shoulder", None),
    "acceleration_bounds.heading": (
        "bounds [lower, upper] of the encoded theta3 boundary accelerations, rad/s^2",
        None,
    ),
    "acceleration_bounds.shoulder": (
        "bounds [lower, upper] of the encoded theta5 boundary accelerations, rad/s^2",
        None,
    ),
}


def _scenario_specs() -> list[ParameterSpec]:
    """The ``_SCENARIO_DESCRIPTIONS`` parameters with the template Scenario's defaults."""
    form = Scenario(waypoints=np.array(_PLACEHOLDER_PATH)).to_dict()
    form |= form.pop("path")
    specs = []
    for name, (text, bounds) in _SCENARIO_DESCRIPTIONS.items():
        value = form
        for key in name.split("."):
            value = value[key]
        specs.append(ParameterSpec(name, math.nan if value is None else value, text, bounds))
    return specs


def planner_specs() -> list[ParameterSpec]:
    """Every parameter of ``mobman_planner`` (msg_docs/planner_node.md)."""
    specs = [
        ParameterSpec("frame_id", "map", "planning frame of ee_path, obstacles and all outputs"),
        ParameterSpec(
            "method",
            str(Scenario.__dataclass_fields__["method"].default),
            "planning method: 'general' (any request) or 'paper' (Chen & Zalzala's exact method)",
        ),
        ParameterSpec(
            "state_timeout",
            1.0,
            "odom/joint_states older than this (s) are not used",
            (0.0, 3600.0),
        ),
        ParameterSpec(
            "handover_delay",
            1.0,
            "a plan replacing a moving one starts this long (s) after the request; must exceed "
            "the planning time and start_lead",
            (0.05, 60.0),
        ),
        ParameterSpec(
            "handover_retries",
            2,
            "replans with a later handover when planning was too slow",
            (0, 10),
        ),
        ParameterSpec(
            "search_retries",
            True,
            "general method: when the first search finds no publishable motion, search again "
            "(CMA-ES from the same seeds, then a GA over a richer genome; up to 4x the budget)",
        ),
        ParameterSpec(
            "planning_threads",
            1,
            "threads a search's population evaluation may use (0: every core): 1 leaves the "
            "other cores to the robot's controller and the nodes beside the planner",
            (0, 256),
        ),
        ParameterSpec(
            "start_lead",
            0.2,
            "a plan from rest starts this long (s) after it is published",
            (0.0, 10.0),
        ),
        ParameterSpec(
            "replan_on_obstacles", True, "replan the last path when the obstacles change"
        ),
        ParameterSpec(
            "static_obstacles",
            "",
            "obstacle polygons in the planning frame, Nav2 style '[[[x, y], [x, y], ...], ...]'",
        ),
        *_scenario_specs(),
    ]
    regeneration = RegenerationSettings()
    for f in dataclasses.fields(RegenerationSettings):
        value = getattr(regeneration, f.name)
        integer = isinstance(value, int)
        specs.append(
            ParameterSpec(
                f"regeneration.{f.name}",
                value if integer else float(value),
                _REGENERATION_DESCRIPTIONS[f.name],
                (0, 2**62) if integer else None,
            )
        )
    specs += robot_specs()
    ga = GeneticSettings()
    for f in dataclasses.fields(GeneticSettings):
        value = getattr(ga, f.name)
        text, bounds = _GA_DESCRIPTIONS[f.name]
        value = value if isinstance(value, int) else float(value)
        specs.append(ParameterSpec(f"ga.{f.name}", value, text, bounds))
    return specs


def fake_robot_specs() -> list[ParameterSpec]:
    """Every parameter of ``mobman_fake_robot`` (msg_docs/fake_robot_node.md); read once at
    start, so read-only."""
    specs = [
        ParameterSpec("rate", 50.0, "simulation and publishing rate, Hz", (1.0, 1000.0)),
        ParameterSpec("substeps", 5, "integration substeps per tick", (1, 100)),
        ParameterSpec("marker_rate", 10.0, "robot marker rate, Hz", (0.1, 100.0)),
        ParameterSpec("frame_id", "map", "frame of odom, ee_pose and markers (the planning frame)"),
        ParameterSpec("child_frame_id", "base_link", "odom child frame (the platform at P)"),
        ParameterSpec(
            "start_tolerance",
            0.05,
            "largest start mismatch accepted, m for x, y and rad for angles",
            (0.0, 100.0),
        ),
        ParameterSpec(
            "max_delivery_delay",
            5.0,
            "a plan from rest arriving at most this long after its stamp starts on arrival, s",
            (0.0, 3600.0),
        ),
        ParameterSpec("initial.x", 3.163, "initial platform x, m"),
        ParameterSpec("initial.y", -0.581, "initial platform y, m"),
        ParameterSpec("initial.heading", 2.6779, "initial platform heading, rad"),
        ParameterSpec(
            "initial.ee", [2.0, 0.0, 1.0], "initial end-effector [x, y, z], m; the arm by IK"
        ),
        ParameterSpec("initial.elbow", "up", "elbow branch of the initial IK: 'up' or 'down'"),
        *robot_specs(),
    ]
    return [dataclasses.replace(spec, read_only=True) for spec in specs]


@dataclass(frozen=True)
class PlannerSettings:
    """The planner's parameters, checked: the template Scenario (path placeholder) and the
    node's own settings."""

    template: Scenario
    frame_id: str
    state_timeout: float
    handover_delay: float
    handover_retries: int
    search_retries: bool
    planning_threads: int
    start_lead: float
    replan_on_obstacles: bool
    static_obstacles: tuple[np.ndarray, ...]


# Placeholder path of the template; every request replaces it.
_PLACEHOLDER_PATH = [[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]]


def robot_from_parameters(values: Mapping[str, Any]) -> RobotParams:
    """RobotParams from the ``robot.*`` values (NaN inertia = box); the core's errors."""
    fields = {}
    for f in dataclasses.fields(RobotParams):
        value = values[f"robot.{f.name}"]
        if f.name == "platform_inertia" and isinstance(value, float) and math.isnan(value):
            value = None
        elif isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
            value = [float(v) for v in value]
        fields[f.name] = value
    return RobotParams.from_dict(fields)


def planner_settings(values: Mapping[str, Any]) -> PlannerSettings:
    """Settings from flat parameter values; raises the core's PlanningInputError."""

    def pick(prefix: str) -> dict[str, Any]:
        return {k[len(prefix) :]: v for k, v in values.items() if k.startswith(prefix)}

    goal = {k: (None if _is_nan(v) else v) for k, v in pick("goal.").items()}
    mapping = {
        "path": {"waypoints": _PLACEHOLDER_PATH, "duration": values["duration"]},
        "start": pick("start."),
        "goal": goal,
        "acceleration_bounds": {k: list(v) for k, v in pick("acceleration_bounds.").items()},
        "weights": pick("weights."),
        "via_points": values["via_points"],
        "output_dt": values["output_dt"],
        "safety_margin": values["safety_margin"],
        "ga": pick("ga."),
        "regeneration": pick("regeneration."),
        "name": "ros",
        "method": values["method"],
    }
    robot = robot_from_parameters(values)
    template = scenario_from_dict(mapping).with_changes(robot=robot)
    frame_id = str(values["frame_id"])
    if not frame_id:
        raise SettingsError("frame_id must name the planning frame, got ''")
    handover_delay, start_lead = float(values["handover_delay"]), float(values["start_lead"])
    if not handover_delay > start_lead:
        raise SettingsError(
            f"handover_delay ({handover_delay} s) must exceed start_lead ({start_lead} s), so a "
            "handover plan never starts before the plan it replaces"
        )
    return typed_settings(
        PlannerSettings,
        values,
        template=template,
        static_obstacles=parse_polygons(str(values["static_obstacles"])),
    )


@dataclass(frozen=True)
class FakeRobotSettings:
    """The fake robot's parameters, checked; ``initial_q`` (6,) from the initial IK."""

    robot: RobotParams
    rate: float
    substeps: int
    marker_rate: float
    frame_id: str
    child_frame_id: str
    start_tolerance: float
    max_delivery_delay: float
    initial_q: np.ndarray


def fake_robot_settings(values: Mapping[str, Any]) -> FakeRobotSettings:
    """Settings from flat parameter values; raises the core's PlanningInputError (an
    unreachable initial end-effector is an UnreachableError)."""
    robot = robot_from_parameters(values)
    ee = [float(v) for v in values["initial.ee"]]
    if len(ee) != 3 or not all(math.isfinite(v) for v in ee):
        raise SettingsError(f"initial.ee must be 3 finite numbers [x, y, z], got {ee}")
    pose = tuple(float(values[f"initial.{k}"]) for k in ("x", "y", "heading"))
    if not all(math.isfinite(v) for v in pose):
        raise SettingsError(f"initial.x, y and heading must be finite, got {list(pose)}")
    q0 = start_configuration(robot, pose, np.array(ee), str(values["initial.elbow"]))
    for name in ("frame_id", "child_frame_id"):
        if not values[name]:
            raise SettingsError(f"{name} must not be empty")
    return typed_settings(FakeRobotSettings, values, robot=robot, initial_q=q0)


def typed_settings(cls: type[T], values: Mapping[str, Any], **given: Any) -> T:
    """The settings dataclass ``cls`` from flat parameter values: the ``given`` fields as
    they are, every other field ``kind(values[name])`` with ``kind`` its annotated type
    (float, int, str or bool)."""
    kinds = get_type_hints(cls)
    plain = {
        f.name: kinds[f.name](values[f.name])
        for f in dataclasses.fields(cls)
        if f.name not in given
    }
    return cls(**given, **plain)


# Parameters rclpy declares on every node itself.
RCLPY_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service"})
# Parameters renamed since a release, former prefix -> prefix now (a params file may still
# give the former name).
RENAMED_PARAMETERS = {"repair.": "regeneration."}


def unknown_parameters(given: Iterable[str], specs: Sequence[ParameterSpec]) -> list[str]:
    """One sentence per parameter a params file or ``-p`` gave that no spec declares: rclpy
    ignores such a value without a word, so the node reports it (with the name now of a
    renamed one)."""
    known = {spec.name for spec in specs} | RCLPY_PARAMETERS
    lines = []
    for name in sorted(set(given) - known):
        now = next(
            (
                name.replace(old, new, 1)
                for old, new in RENAMED_PARAMETERS.items()
                if name.startswith(old)
            ),
            None,
        )
        hint = f": it was renamed {now}" if now else " (msg_docs lists the node's parameters)"
        lines.append(f"parameter {name} is not a parameter of this node and was ignored{hint}")
    return lines


def given_parameters(node: Any) -> list[str]:
    """Names of the parameter values given to an rclpy node at start (params files, ``-p``):
    rclpy keeps them in ``Node._parameter_overrides`` (rclpy 7.1, pinned), declared or not."""
    return list(getattr(node, "_parameter_overrides", {}))


def declare(node: Any, specs: Sequence[ParameterSpec]) -> dict[str, Any]:
    """Declare ``specs`` on an rclpy node; returns the current values (overrides applied)."""
    for spec in specs:
        node.declare_parameter(spec.name, spec.default, spec.descriptor())
    return current_values(node, specs)


def current_values(node: Any, specs: Sequence[ParameterSpec]) -> dict[str, Any]:
    """``{name: value}`` of the declared parameters (arrays as lists)."""
    return {spec.name: plain_value(node.get_parameter(spec.name).value) for spec in specs}


def plain_value(value: Any) -> Any:
    """A parameter value with arrays (``array.array``, numpy, tuples) as lists."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    return list(value)


def _is_nan(value: Any) -> bool:
    return isinstance(value, float) and math.isnan(value)
