"""The Scenario dataclass and its parts (the start state, the eq 41 regeneration settings),
validated when built; the bounds that keep a scenario's numerics finite."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mobman_ros.core.ee_paths import EndEffectorPath
from mobman_ros.core.errors import ScenarioError
from mobman_ros.core.geometry import validate_polygon
from mobman_ros.core.optimizers.genetic import GeneticSettings
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.scenario.values import finite, positive

# Bounds that keep the numerics finite (squared lengths and times, spline knot spacing) and
# the plan's size bounded; input beyond them is refused with a ScenarioError.
MAX_COORDINATE_M = 1e6  # |x|, |y|, |z| of the waypoints and |x|, |y| of the start, m
MAX_DURATION_S = 1e6  # s
MAX_OUTPUT_SAMPLES = 100_000  # duration / output_dt
MIN_TIME_STEP_S = 1e-9  # between path stamps (the resolution of ROS time)
MERGE_DISTANCE_M = 1e-9  # consecutive untimed waypoints closer than this are one point
MAX_WAYPOINTS = 1000  # the path spline is solved densely: O(K^2) memory, O(K^3) time

# How a scenario is planned (README, "Model decisions"): "paper" is Chen & Zalzala's method
# exactly (the paper table comes from it); "general" is the default planner for any request.
PLANNING_METHODS = ("general", "paper")


@dataclass(frozen=True)
class StartState:
    """Platform pose at t = 0 in ``map`` and the arm's elbow choice for its start IK."""

    x: float = 0.0  # m
    y: float = 0.0  # m
    heading: float = 0.0  # rad from +x
    elbow: str = "up"  # "up": theta6 <= 0, "down": theta6 >= 0
    heading_rate: float = 0.0  # rad/s, non-zero only for a plan handed over in motion
    shoulder_rate: float = 0.0  # rad/s, idem
    heading_acceleration: float = 0.0  # rad/s^2, idem (a handover continuous in acceleration)
    shoulder_acceleration: float = 0.0  # rad/s^2, idem


@dataclass(frozen=True)
class RegenerationSettings:
    """Eq 41 regeneration of invalid via-points: ``p_j = p_{j-1} + r Delta``.

    ``r`` is an integer drawn uniformly from [-max_multiple, max_multiple]; at most
    ``attempts`` draws per via-point before the individual is declared infeasible.
    """

    heading_step: float = 0.03  # Delta for theta3, rad
    shoulder_step: float = 0.03  # Delta for theta5, rad
    max_multiple: int = 3
    attempts: int = 12
    seed: int = 0  # mixes into the deterministic draw, so evaluation is a pure function


@dataclass(frozen=True)
class Scenario:
    """Everything one plan needs; see MODEL.md "The planning problem".

    waypoints: (K, 3) end-effector path in ``map``; times: optional (K,) stamps from 0.
    goal_heading, goal_shoulder: end values of the encoded joints theta3, theta5 (rad);
    None picks them: the heading of the path's ground displacement from start to end (the
    start heading if it moves less than 0.1 m), and the start shoulder.
    start_ee_velocity: end-effector velocity at t = 0 (m/s, ``map``), zero for a start at
    rest; a handover in motion sets it together with the start rates.
    start_ee_acceleration: end-effector acceleration at t = 0 (m/s^2, ``map``), zero at rest;
    a handover in motion sets it together with the start accelerations.
    heading_acceleration, shoulder_acceleration: bounds (rad/s^2) of the encoded boundary
    accelerations (eq 40), the optimizer's search box.
    method: "general" (the default planner for any request) or "paper" (the paper's exact
    method, which the paper table uses); see PLANNING_METHODS.
    join_duration: seconds of the join (general method only, 0: none): waypoints[0] is then
    where the end effector starts and the path proper, waypoints[1:], begins that long after
    the start (with times, times[1] = join_duration); see EndEffectorPath and README,
    "Model decisions". The duration includes it.
    """

    waypoints: np.ndarray
    duration: float = 5.0
    times: np.ndarray | None = None
    start: StartState = field(default_factory=StartState)
    goal_heading: float | None = None
    goal_shoulder: float | None = None
    start_ee_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_ee_acceleration: tuple[float, float, float] = (0.0, 0.0, 0.0)
    heading_acceleration: tuple[float, float] = (-1.0, 1.0)
    shoulder_acceleration: tuple[float, float] = (-1.0, 1.0)
    eps: float = 1.0
    lam: float = 1.0
    via_points: int = 20
    output_dt: float = 0.05
    safety_margin: float = 0.05
    obstacles: tuple[np.ndarray, ...] = ()
    robot: RobotParams = field(default_factory=RobotParams)
    ga: GeneticSettings = field(default_factory=GeneticSettings)
    regeneration: RegenerationSettings = field(default_factory=RegenerationSettings)
    name: str = "scenario"
    method: str = "general"
    join_duration: float = 0.0

    def __post_init__(self) -> None:
        points = np.asarray(self.waypoints, dtype=float)
        if self.method not in PLANNING_METHODS:
            raise ScenarioError(
                f"method must be one of {', '.join(PLANNING_METHODS)}, got {self.method!r}"
            )
        if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 1:
            raise ScenarioError(
                f"path.waypoints must be a list of [x, y, z] points, got shape {points.shape}"
            )
        if not np.all(np.isfinite(points)):
            raise ScenarioError("path.waypoints contain NaN or infinite values")
        if np.max(np.abs(points)) > MAX_COORDINATE_M:
            raise ScenarioError(
                f"path.waypoints reach {np.max(np.abs(points)):.3g} m from the origin; expected "
                f"coordinates within +-{MAX_COORDINATE_M:g} m"
            )
        positive("duration", self.duration)
        times = None if self.times is None else np.asarray(self.times, dtype=float)
        if times is not None:
            if times.shape != (points.shape[0],) or not np.all(np.isfinite(times)):
                raise ScenarioError(
                    f"path.times must be {points.shape[0]} finite stamps, one per waypoint"
                )
            if np.any(np.diff(times) <= 0):
                raise ScenarioError("path.times must be strictly increasing")
            if np.any(np.diff(times) < MIN_TIME_STEP_S):
                raise ScenarioError(
                    f"path.times must increase by at least {MIN_TIME_STEP_S:g} s per waypoint"
                )
            times = times - times[0]
            if points.shape[0] < 2:
                raise ScenarioError("a timed path needs at least 2 waypoints")
            object.__setattr__(self, "duration", float(times[-1]))
        else:
            steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
            keep = np.concatenate(([True], steps > MERGE_DISTANCE_M))
            points = points[keep]
            if points.shape[0] == 1:
                points = np.vstack((points, points))
        if points.shape[0] > MAX_WAYPOINTS:
            raise ScenarioError(
                f"path has {points.shape[0]} waypoints; expected at most {MAX_WAYPOINTS} "
                "(thin the path)"
            )
        object.__setattr__(self, "waypoints", points)
        object.__setattr__(self, "times", times)
        self._check_join(points, times)
        for name in ("goal_heading", "goal_shoulder"):
            if getattr(self, name) is not None:
                finite(name, getattr(self, name))
        velocity = tuple(
            finite(f"start_ee_velocity[{i}]", v) for i, v in enumerate(self.start_ee_velocity)
        )
        if len(velocity) != 3:
            raise ScenarioError(
                f"start_ee_velocity must be [vx, vy, vz], got {self.start_ee_velocity!r}"
            )
        object.__setattr__(self, "start_ee_velocity", velocity)
        acceleration = tuple(
            finite(f"start_ee_acceleration[{i}]", v)
            for i, v in enumerate(self.start_ee_acceleration)
        )
        if len(acceleration) != 3:
            raise ScenarioError(
                f"start_ee_acceleration must be [ax, ay, az], got {self.start_ee_acceleration!r}"
            )
        object.__setattr__(self, "start_ee_acceleration", acceleration)
        for name in ("eps", "lam", "safety_margin"):
            finite(name, getattr(self, name))
        for name in ("eps", "lam", "safety_margin"):
            if getattr(self, name) < 0:
                raise ScenarioError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.eps == 0 and self.lam == 0:
            raise ScenarioError("eps and lam are both 0: the cost would be constant")
        for name in ("heading_acceleration", "shoulder_acceleration"):
            lo, hi = (finite(f"{name}[{i}]", v) for i, v in enumerate(getattr(self, name)))
            if not lo < hi:
                raise ScenarioError(f"{name} needs lower < upper, got [{lo}, {hi}]")
            object.__setattr__(self, name, (lo, hi))
        if not isinstance(self.via_points, int) or not 3 <= self.via_points <= 1000:
            raise ScenarioError(
                f"via_points must be an integer in [3, 1000], got {self.via_points!r}"
            )
        positive("output_dt", self.output_dt)
        if self.output_dt > self.duration:
            raise ScenarioError(
                f"output_dt {self.output_dt} s is longer than the duration {self.duration} s"
            )
        if self.output_dt > self.duration / 2.0:
            raise ScenarioError(
                f"output_dt {self.output_dt} s leaves fewer than 3 samples in the duration "
                f"{self.duration} s; expected at most half the duration"
            )
        if self.duration > MAX_DURATION_S:
            raise ScenarioError(f"duration {self.duration} s exceeds {MAX_DURATION_S:g} s")
        if self.duration / self.output_dt > MAX_OUTPUT_SAMPLES:
            raise ScenarioError(
                f"duration {self.duration} s / output_dt {self.output_dt} s gives more than "
                f"{MAX_OUTPUT_SAMPLES} samples; expected a larger output_dt"
            )
        for name in (
            "x",
            "y",
            "heading",
            "heading_rate",
            "shoulder_rate",
            "heading_acceleration",
            "shoulder_acceleration",
        ):
            finite(f"start.{name}", getattr(self.start, name))
        for name in ("x", "y"):
            if abs(getattr(self.start, name)) > MAX_COORDINATE_M:
                raise ScenarioError(
                    f"start.{name} {getattr(self.start, name):.3g} m is beyond "
                    f"+-{MAX_COORDINATE_M:g} m"
                )
        if self.start.elbow not in ("up", "down"):
            raise ScenarioError(f"start.elbow must be 'up' or 'down', got {self.start.elbow!r}")
        polygons = tuple(
            validate_polygon(p, name=f"obstacle {i}") for i, p in enumerate(self.obstacles)
        )
        object.__setattr__(self, "obstacles", polygons)

    def _check_join(self, points: np.ndarray, times: np.ndarray | None) -> None:
        join = finite("path.join_duration", self.join_duration)
        object.__setattr__(self, "join_duration", join)
        if join == 0.0:
            return
        if join < 0.0 or self.method != "general":
            raise ScenarioError(
                f"path.join_duration must be >= 0 and needs method 'general', got {join} with "
                f"method {self.method!r}"
            )
        if points.shape[0] < 3:
            raise ScenarioError(
                "a joined path needs the end effector's start and at least 2 path waypoints"
            )
        if times is not None and abs(times[1] - join) > 1e-9 * max(1.0, join):
            raise ScenarioError(f"path.times[1] must be the join's end, {join} s, got {times[1]} s")
        if join >= self.duration:
            raise ScenarioError(
                f"path.join_duration {join} s leaves no time of the duration {self.duration} s"
            )

    @property
    def path(self) -> EndEffectorPath:
        """The end-effector path with its timing (the method's; see EndEffectorPath)."""
        velocity = np.asarray(self.start_ee_velocity) if any(self.start_ee_velocity) else None
        acceleration = (
            np.asarray(self.start_ee_acceleration) if any(self.start_ee_acceleration) else None
        )
        return EndEffectorPath(
            self.waypoints,
            self.duration,
            self.times,
            velocity,
            acceleration,
            method=self.method,
            join_duration=self.join_duration,
        )

    def with_changes(self, **changes: Any) -> Scenario:
        """A copy with some fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form, the inverse of :func:`scenario_from_dict`."""
        path: dict[str, Any] = {"waypoints": self.waypoints.tolist(), "duration": self.duration}
        if self.times is not None:
            path["times"] = self.times.tolist()
        if self.join_duration:
            path["join_duration"] = self.join_duration
        return {
            "name": self.name,
            "method": self.method,
            "path": path,
            "start": dataclasses.asdict(self.start),
            "goal": {"heading": self.goal_heading, "shoulder": self.goal_shoulder},
            "start_ee_velocity": list(self.start_ee_velocity),
            "start_ee_acceleration": list(self.start_ee_acceleration),
            "acceleration_bounds": {
                "heading": list(self.heading_acceleration),
                "shoulder": list(self.shoulder_acceleration),
            },
            "weights": {"eps": self.eps, "lam": self.lam},
            "via_points": self.via_points,
            "output_dt": self.output_dt,
            "safety_margin": self.safety_margin,
            "obstacles": [p.tolist() for p in self.obstacles],
            "robot": self.robot.to_dict(),
            "ga": self.ga.to_dict(),
            "regeneration": dataclasses.asdict(self.regeneration),
        }
