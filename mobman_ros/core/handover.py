"""Starting a new plan from the robot's current state, at rest or in motion.

A plan normally starts at rest (MODEL.md). When a new path arrives while the robot is
executing, the new plan starts at a *handover* time in the near future, from the state the
running plan will have then: its positions, velocities and accelerations (``q, qd, qdd``),
so positions, velocities and torques are continuous across the switch.

Where the path's first point is away from the end effector, the general method *joins* it:
the plan first runs a smooth blend, the quintic of eqs 29-39 in each coordinate
(:func:`~mobman_ros.core.ee_paths.join_coefficients`), from where the end effector is,
with its velocity and acceleration, onto the path's first point, where the path starts as
requested (from rest, its stamps shifted); position, velocity and acceleration are
continuous at both ends of the join. The join takes :func:`join_duration` seconds, rounded
up to a whole ``output_dt`` (:func:`on_sample_grid`: its end, where the jerk steps, is then
a published sample), added to the path's time. The paper's method keeps its old join: the
current end-effector position is prefixed to the path, and its cubic spline turns a corner
there.
"""

from __future__ import annotations

import math

import numpy as np

from mobman_ros.core.ee_paths import JOIN_MATCHED_ORDER, SmoothPath, join_coefficients
from mobman_ros.core.errors import JoinError
from mobman_ros.core.kinematics import ee_acceleration, ee_velocity, forward_kinematics
from mobman_ros.core.plan import Plan
from mobman_ros.core.scenario import Scenario, StartState
from mobman_ros.core.trajectories import interpolate_quintic, polynomial_derivatives

# A path whose first point is at most this far from the current end effector starts there
# (its first point is replaced by the end effector's position); farther, it is joined, m.
JOIN_TOLERANCE = 0.01
# The farthest first point that is joined; beyond it the request is refused (JoinError), m.
MAX_JOIN_DISTANCE = 1.0
# The join's end-effector speed and acceleration bounds (see join_duration): m/s, m/s^2.
JOIN_SPEED = 0.5
JOIN_ACCELERATION = 1.0
# The join's duration is one of MIN_JOIN_DURATION * JOIN_DURATION_STEP^k, k = 0..
# JOIN_DURATION_STEPS - 1 (s), the bounds checked on JOIN_SAMPLES samples of the join.
MIN_JOIN_DURATION = 0.5
JOIN_DURATION_STEP = 1.05
JOIN_DURATION_STEPS = 120
JOIN_SAMPLES = 200
# Durations whose bounds are checked at once (join_duration stops at the first gentle batch).
JOIN_BATCH = 16


def state_at(plan: Plan, elapsed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q, qd, qdd`` (6,) of a plan ``elapsed`` seconds after its start (clamped to its end)."""
    q, qd, qdd = interpolate_quintic(plan.t, plan.q, plan.qd, plan.qdd, np.array([elapsed]))
    return q[0], qd[0], qdd[0]


def join_duration(start: tuple[np.ndarray, np.ndarray, np.ndarray], proper: SmoothPath) -> float:
    """Seconds of the join from ``start`` (position, velocity, acceleration (3,)) onto
    ``proper``'s start, on the grid MIN_JOIN_DURATION * JOIN_DURATION_STEP^k.

    The shortest whose peak end-effector speed stays within the speed cap (JOIN_SPEED, or
    1.25 x the start speed in motion when that is larger) and whose peak acceleration stays
    within JOIN_ACCELERATION; if none keeps both (a fast start must brake onto the path's
    first point), the one of least peak acceleration among those within the speed cap, else
    the one of least peak speed. Whether the whole-body motion is feasible is the planner's
    to find: this never refuses.
    """
    end = [d[0] for d in proper.derivatives(np.array([0.0]), JOIN_MATCHED_ORDER)]
    speed_cap = max(JOIN_SPEED, 1.25 * float(np.linalg.norm(start[1])))
    durations = MIN_JOIN_DURATION * JOIN_DURATION_STEP ** np.arange(JOIN_DURATION_STEPS)
    speeds, accelerations = np.empty(durations.size), np.empty(durations.size)
    # shortest first, a batch at a time: most joins are gentle within the first batch
    for first in range(0, durations.size, JOIN_BATCH):
        batch = slice(first, first + JOIN_BATCH)
        speeds[batch], accelerations[batch] = _join_peaks(start, end, durations[batch])
        gentle = (speeds[batch] <= speed_cap) & (accelerations[batch] <= JOIN_ACCELERATION)
        if np.any(gentle):
            return float(durations[first + int(np.argmax(gentle))])
    speed_ok = speeds <= speed_cap
    if not np.any(speed_ok):
        return float(durations[int(np.argmin(speeds))])
    return float(durations[int(np.argmin(np.where(speed_ok, accelerations, np.inf)))])


def on_sample_grid(duration: float, template: Scenario) -> float:
    """``duration`` (s) rounded up to a whole number of the template's ``output_dt``: the
    join's end, where the joined path is continuous only to its acceleration (its jerk
    steps), then falls on a published sample, so the samples resolve the motion on both
    sides of it (a step inside a sample interval is a kink the interval's quintic cannot
    follow: 5 to 9 % of the arm yaw's peak acceleration, README, Benchmarks 6e)."""
    step = template.output_dt
    return math.ceil(duration / step - 1e-9) * step


def _join_peaks(
    start: tuple[np.ndarray, np.ndarray, np.ndarray], end: list[np.ndarray], durations: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Peak end-effector speed (m/s) and acceleration (m/s^2) (M,) of the joins of
    ``durations`` (M,) s, on JOIN_SAMPLES equally spaced samples of each."""
    coefficients = join_coefficients(start, end, durations)  # (M, 6, 3)
    times = (np.linspace(0.0, 1.0, JOIN_SAMPLES)[None, :] * durations[:, None])[..., None]
    _, vel, acc = polynomial_derivatives(np.swapaxes(coefficients, -1, -2)[:, None], times, 2)
    return np.linalg.norm(vel, axis=-1).max(axis=-1), np.linalg.norm(acc, axis=-1).max(axis=-1)


def scenario_from_state(
    template: Scenario,
    q: np.ndarray,
    waypoints: np.ndarray,
    times: np.ndarray | None = None,
    qd: np.ndarray | None = None,
    duration: float | None = None,
    qdd: np.ndarray | None = None,
) -> Scenario:
    """A scenario that starts at robot state ``q`` (6,) with rates ``qd`` and ``qdd`` (6,)
    (default: at rest). The elbow branch is the current one.

    The path is ``waypoints`` (K, 3) with optional stamps ``times`` (K,) (or the template's
    duration, or ``duration``, s). A first point within JOIN_TOLERANCE of the end effector is
    replaced by its position. Farther: the general method joins the path (module docstring;
    the scenario's ``join_duration``, added to the path's time; JoinError beyond
    MAX_JOIN_DISTANCE), the paper's method prefixes the end-effector position (stamps, when
    given, shifted so that the prefix takes the time of one average segment). A single
    waypoint is the straight line to it from the end effector, in the path's time.
    """
    q = np.asarray(q, dtype=float)
    qd = np.zeros(6) if qd is None else np.asarray(qd, dtype=float)
    qdd = np.zeros(6) if qdd is None else np.asarray(qdd, dtype=float)
    moving = bool(np.any(np.abs(qd) > 1e-9))
    if not moving:
        qd, qdd = np.zeros(6), np.zeros(6)
    points = np.atleast_2d(np.asarray(waypoints, dtype=float))
    times = None if times is None or len(times) == 0 else np.asarray(times, dtype=float)
    duration = template.duration if duration is None else duration
    robot = template.robot
    here = forward_kinematics(robot, q)
    velocity = ee_velocity(robot, q, qd)
    acceleration = ee_acceleration(robot, q, qd, qdd)
    join = 0.0
    far = points.size == 0 or np.linalg.norm(points[0] - here) > JOIN_TOLERANCE
    if template.method == "paper" or points.shape[0] < 2:
        if far:
            if times is not None:
                step = (times[-1] - times[0]) / max(len(times) - 1, 1) if len(times) > 1 else 1.0
                times = np.concatenate(([times[0] - step], times))
            points = np.vstack((here, points)) if points.size else here[None, :]
        else:
            points = points.copy()
            points[0] = here
    elif far:
        distance = float(np.linalg.norm(points[0] - here))
        if distance > MAX_JOIN_DISTANCE:
            raise JoinError(
                f"the path starts {distance:.3f} m from the end effector at "
                f"{np.round(here, 3).tolist()}; at most {MAX_JOIN_DISTANCE:.2f} m can be "
                "joined: start the path nearer the end effector"
            )
        proper_times = None if times is None else times - times[0]
        proper_duration = duration if times is None else float(proper_times[-1])
        proper = SmoothPath(points, proper_duration, proper_times, np.zeros(3), np.zeros(3))
        join = on_sample_grid(join_duration((here, velocity, acceleration), proper), template)
        points = np.vstack((here, points))
        if times is not None:
            times = np.concatenate(([0.0], join + proper_times))
        duration = join + proper_duration
    else:
        points = points.copy()
        points[0] = here
    start = StartState(
        x=float(q[0]),
        y=float(q[1]),
        heading=float(q[2]),
        elbow="up" if q[5] <= 0 else "down",
        heading_rate=float(qd[2]),
        shoulder_rate=float(qd[4]),
        heading_acceleration=float(qdd[2]),
        shoulder_acceleration=float(qdd[4]),
    )
    return template.with_changes(
        waypoints=points,
        times=times,
        duration=duration,
        start=start,
        start_ee_velocity=tuple(velocity.tolist()),
        start_ee_acceleration=tuple(acceleration.tolist()),
        join_duration=join,
    )
