"""Property-based tests of the core: hostile input is refused only with the documented errors,
and every plan the core calls feasible satisfies every MODEL.md invariant.

Inputs are drawn by hypothesis: paths (NaN, inf, huge, tiny, duplicated points, a single
point, zero length), polygons (clockwise, self-intersecting, collinear, repeated vertices,
non-finite), scenario parameters and whole scenario mappings of any JSON shape, and genomes
(in the search box, outside it, NaN and inf). "Refused" means a ``PlanningInputError``
(``ScenarioError``, ``PolygonError``, ``UnreachableError``, ``CollisionError``); anything else
raised is a bug. Feasible plans are checked with ``plan_violations`` and, independently, with
this file's own arithmetic: forward kinematics from eqs 43-45, the nonholonomic constraint of
eq 46, rest at both ends, joint bounds, numerical derivatives, the footprint against the
obstacles by vertex containment, and the actuator torques by the power balance (the power of
the five actuators equals the rate of change of kinetic plus potential energy, per sample).

Profiles (environment ``MOBMAN_PROPERTY_PROFILE``): ``fast`` (default, ``make test``: few
examples, derandomized so the suite is reproducible) and ``thorough`` (``make stress``: more
examples, fresh random draws each run).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mobman_ros.core.dynamics import kinetic_energy, potential_energy
from mobman_ros.core.errors import PlanningInputError, PolygonError
from mobman_ros.core.geometry import ObstacleSet, footprint_corners, validate_polygon
from mobman_ros.core.invariants import plan_violations
from mobman_ros.core.optimizers.genetic import GeneticSettings, decode
from mobman_ros.core.planner import motion_of, plan_scenario
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.scenario import (
    RENAMED_KEYS,
    SCENARIO_KEYS,
    Scenario,
    StartState,
    scenario_from_dict,
)

# Hostile genomes and paths overflow inside numpy on their way to "infeasible": expected.
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

settings.register_profile(
    "fast",
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
settings.register_profile(
    "thorough",
    max_examples=300,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
settings.load_profile(os.environ.get("MOBMAN_PROPERTY_PROFILE", "fast"))

ROBOT = RobotParams()
PAPER_START = StartState(x=3.163, y=-0.581, heading=2.6779, elbow="up")
PAPER_LINE = ((2.0, 0.0, 1.0), (-2.0, 2.0, 2.0))
SMALL_GA = GeneticSettings(population_size=10, generations=3)

# -- strategies ------------------------------------------------------------------------------

SPECIAL = (0.0, -0.0, math.nan, math.inf, -math.inf, 1e300, -1e300, 1e15, 1e-300, 5e-324, 1e-12)
hostile_float = st.one_of(
    st.sampled_from(SPECIAL),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-10.0, 10.0),
)
finite_small = st.floats(-5.0, 5.0, allow_nan=False, allow_infinity=False)


@st.composite
def hostile_paths(draw) -> np.ndarray:
    """(K, 3) waypoints: near the paper line, or with special values, repeats, one point."""
    k = draw(st.integers(0, 6))
    base = np.array(PAPER_LINE[0]) + draw(
        arrays(float, (k, 3), elements=st.floats(-3.0, 3.0, allow_nan=False))
    )
    mask = draw(arrays(bool, (k, 3)))
    specials = draw(arrays(float, (k, 3), elements=hostile_float))
    points = np.where(mask & draw(st.booleans()), specials, base)
    if k and draw(st.booleans()):
        points = np.repeat(points, draw(st.integers(1, 3)), axis=0)  # duplicated points
    if k and draw(st.booleans()):
        points = np.repeat(points[:1], draw(st.integers(1, 4)), axis=0)  # zero length
    return points


@st.composite
def star_polygons(draw, min_vertices: int = 3, max_vertices: int = 8) -> np.ndarray:
    """A simple polygon (k, 2), counter-clockwise: vertices at increasing angles around a
    centre, consecutive ones between 0.2 rad and pi apart (so the polygon is star-shaped
    about the centre and no two edges cross), radii 0.3..2 m."""
    k = draw(st.integers(min_vertices, max_vertices))
    gaps = np.array(draw(st.lists(st.floats(0.5, 1.0), min_size=k, max_size=k)))
    angles = np.cumsum(gaps) * (2 * math.pi - 0.2 * k) / gaps.sum() + 0.2 * np.arange(k)
    angles += draw(st.floats(0.0, 2 * math.pi))
    radii = np.array(draw(st.lists(st.floats(0.3, 2.0), min_size=k, max_size=k)))
    centre = np.array([draw(st.floats(-5.0, 6.0)), draw(st.floats(-4.0, 5.0))])
    return centre + radii[:, None] * np.column_stack((np.cos(angles), np.sin(angles)))


@st.composite
def hostile_polygons(draw) -> np.ndarray:
    """Arbitrary (k, 2) point lists, special values included."""
    k = draw(st.integers(0, 7))
    return draw(arrays(float, (k, 2), elements=st.one_of(hostile_float, finite_small)))


def shoelace(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def same_cycle(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether b lists a's vertices in the same cyclic order (any starting vertex)."""
    return len(a) == len(b) and any(np.array_equal(np.roll(a, s, axis=0), b) for s in range(len(a)))


# -- independent arithmetic ----------------------------------------------------------------


def fk(q: np.ndarray) -> np.ndarray:
    """Eqs 43-45 written out again: end-effector (S, 3) of q (S, 6), z_p = 0."""
    r = ROBOT
    rho = r.upper_arm_length * np.cos(q[:, 4]) + r.forearm_length * np.cos(q[:, 4] + q[:, 5])
    z = (
        r.column_length
        + r.upper_arm_length * np.sin(q[:, 4])
        + r.forearm_length * np.sin(q[:, 4] + q[:, 5])
    )
    direction = q[:, 2] + q[:, 3]
    return np.column_stack(
        (q[:, 0] + np.cos(direction) * rho, q[:, 1] + np.sin(direction) * rho, z)
    )


def inside_convex_box(points: np.ndarray, centre, heading, half_length, half_width) -> np.ndarray:
    """Points (M, 2) strictly inside the rectangle (1e-6 m inside its edges)."""
    c, s = math.cos(heading), math.sin(heading)
    rel = points - np.asarray(centre)
    along = rel[:, 0] * c + rel[:, 1] * s
    across = -rel[:, 0] * s + rel[:, 1] * c
    return (np.abs(along) < half_length - 1e-6) & (np.abs(across) < half_width - 1e-6)


def strictly_inside_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Crossing number for points (M, 2), counting only points more than 1e-6 m from every
    edge (so the answer does not depend on boundary conventions)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    px, py = points[:, 0:1], points[:, 1:2]
    straddle = (a[:, 1] > py) != (b[:, 1] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    inside = np.sum(straddle & (px < x_cross), axis=1) % 2 == 1
    edge = b - a
    t = np.clip(
        ((px - a[:, 0]) * edge[:, 0] + (py - a[:, 1]) * edge[:, 1]) / np.sum(edge * edge, axis=1),
        0.0,
        1.0,
    )
    distance = np.hypot(a[:, 0] + t * edge[:, 0] - px, a[:, 1] + t * edge[:, 1] - py)
    return inside & (distance.min(axis=1) > 1e-6)


def check_rates_on_a_resampling(plan, problem: PlanningProblem) -> None:
    """qd and qdd are the true derivatives of the plan's motion (MODEL.md): the plan's rows
    are the problem's motion of the plan's parameters at the same times, and on a resampling
    ten times finer the motion's rates agree with central differences of its positions."""
    x = np.asarray(plan.metrics["parameters"], dtype=float)
    again = problem.sample(x, plan.t)
    for row, same in ((plan.q, again.q), (plan.qd, again.qd), (plan.qdd, again.qdd)):
        scale = np.max(np.abs(same), axis=0) + 1e-3
        assert np.max(np.abs(row - same) / scale) <= 1e-3
    fine = np.linspace(0.0, plan.t[-1], 10 * (plan.t.size - 1) + 1)
    motion = problem.sample(x, fine)
    h = fine[1] - fine[0]
    for value, rate in ((motion.q, motion.qd), (motion.qd, motion.qdd)):
        numeric = (value[2:] - value[:-2]) / (2 * h)
        scale = np.max(np.abs(rate), axis=0) + 1e-3
        assert np.max(np.abs(numeric - rate[1:-1]) / scale) <= 0.05


def check_plan_independently(
    plan, q0: np.ndarray, scenario: Scenario, problem: PlanningProblem
) -> None:
    """MODEL.md's invariants, each with this file's own arithmetic."""
    t, q, qd, qdd, tau = plan.t, plan.q, plan.qd, plan.qdd, plan.tau
    for array in (t, q, qd, qdd, tau, plan.ee_ref):
        assert np.all(np.isfinite(array))
    assert t[0] == 0.0 and np.all(np.diff(t) > 0) and t[-1] == pytest.approx(scenario.duration)
    np.testing.assert_allclose(q[0], q0, atol=1e-9)  # starts at the start state
    np.testing.assert_allclose(plan.ee_ref[0], scenario.waypoints[0], atol=1e-9)
    np.testing.assert_allclose(plan.ee_ref[-1], scenario.waypoints[-1], atol=1e-9)
    assert np.max(np.abs(qd[0])) <= 1e-9 and np.max(np.abs(qd[-1])) <= 1e-9  # rest to rest
    assert np.max(np.linalg.norm(fk(q) - plan.ee_ref, axis=1)) <= 1e-3  # FK within 1 mm
    lateral = -qd[:, 0] * np.sin(q[:, 2]) + qd[:, 1] * np.cos(q[:, 2])  # eq 46
    assert np.max(np.abs(lateral)) <= 1e-3 * np.max(np.hypot(qd[:, 0], qd[:, 1])) + 1e-12
    for joint, (lo, hi) in zip((3, 4, 5), ROBOT.arm_joint_limits, strict=True):
        assert lo <= q[:, joint].min() and q[:, joint].max() <= hi
    check_rates_on_a_resampling(plan, problem)
    half_length, half_width = ROBOT.platform_length / 2, ROBOT.platform_width / 2
    for poly in scenario.obstacles:
        for k in range(t.size):
            assert not inside_convex_box(poly, q[k, :2], q[k, 2], half_length, half_width).any()
            corners = footprint_corners(
                q[k, :2], q[k, 2], ROBOT.platform_length, ROBOT.platform_width
            )
            assert not strictly_inside_polygon(np.vstack((corners, q[k : k + 1, :2])), poly).any()
    # Torques: the actuators' power equals d(kinetic + potential)/dt at every sample (the
    # ground's lateral force does no work without slip); dE/dt by a central difference of the
    # energy along the motion, (E(q + h qd, qd + h qdd) - E(q - h qd, qd - h qdd)) / 2h.
    v = qd[:, 0] * np.cos(q[:, 2]) + qd[:, 1] * np.sin(q[:, 2])
    w = qd[:, 2]
    half_track, r = ROBOT.track / 2, ROBOT.wheel_radius
    wheel_rates = np.column_stack(((v + w * half_track) / r, (v - w * half_track) / r))
    power = np.sum(tau[:, :2] * wheel_rates, axis=1) + np.sum(tau[:, 2:] * qd[:, 3:], axis=1)

    def energy(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return kinetic_energy(ROBOT, a, b) + potential_energy(ROBOT, a)

    h = 1e-6
    rate = (energy(q + h * qd, qd + h * qdd) - energy(q - h * qd, qd - h * qdd)) / (2 * h)
    assert np.max(np.abs(power - rate)) <= 1e-3 * np.max(np.abs(power)) + 1e-6


def on_numpy(problem: PlanningProblem) -> PlanningProblem:
    """The same problem on the numpy reference backend."""
    return PlanningProblem(problem.scenario, backend="numpy")


# -- scenarios -----------------------------------------------------------------------------


@given(
    waypoints=hostile_paths(),
    duration=hostile_float,
    times=st.one_of(st.none(), arrays(float, st.integers(0, 6), elements=hostile_float)),
    output_dt=st.one_of(hostile_float, st.floats(1e-4, 1.0)),
    via_points=st.one_of(st.integers(-2, 1200), st.sampled_from([3.0, True, "20"])),
    weights=st.tuples(hostile_float, hostile_float),
    safety_margin=hostile_float,
    start=st.tuples(hostile_float, hostile_float, hostile_float),
    elbow=st.sampled_from(["up", "down", "sideways", None]),
    accelerations=st.tuples(hostile_float, hostile_float),
    obstacles=st.lists(st.one_of(hostile_polygons(), star_polygons()), max_size=3),
)
def test_a_scenario_is_built_or_refused_with_a_documented_error(
    waypoints,
    duration,
    times,
    output_dt,
    via_points,
    weights,
    safety_margin,
    start,
    elbow,
    accelerations,
    obstacles,
):
    try:
        scenario = Scenario(
            waypoints,
            duration=duration,
            times=times,
            output_dt=output_dt,
            via_points=via_points,
            eps=weights[0],
            lam=weights[1],
            safety_margin=safety_margin,
            start=StartState(*start, elbow=elbow),
            heading_acceleration=accelerations,
            obstacles=tuple(obstacles),
        )
    except PlanningInputError as exc:
        assert str(exc)  # the message says what was wrong
        return
    # what a built scenario promises the rest of the core
    points = scenario.waypoints
    assert points.ndim == 2 and points.shape[1] == 3 and points.shape[0] >= 2
    assert np.all(np.isfinite(points))
    assert math.isfinite(scenario.duration) and scenario.duration > 0
    assert 0 < scenario.output_dt <= scenario.duration / 2  # at least 3 samples
    assert 3 <= scenario.via_points <= 1000
    for poly in scenario.obstacles:
        assert poly.shape[1] == 2 and len(poly) >= 3 and shoelace(poly) > 0
    # and its path can be sampled: finite, from the first waypoint to the last, at rest
    t = np.linspace(0.0, scenario.duration, 7)
    pos, vel, acc = scenario.path.sample(t)
    assert np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)) and np.all(np.isfinite(acc))
    np.testing.assert_allclose(pos[0], points[0], atol=1e-9 * (1 + np.abs(points[0]).max()))
    np.testing.assert_allclose(pos[-1], points[-1], atol=1e-9 * (1 + np.abs(points[-1]).max()))
    assert np.all(vel[0] == 0.0) and np.all(np.abs(vel[-1]) <= 1e-9 * (1 + np.abs(vel).max()))


json_leaf = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70), hostile_float, st.text(max_size=5)
)
json_tree = st.recursive(
    json_leaf,
    lambda children: st.one_of(
        st.lists(children, max_size=4),
        st.dictionaries(
            st.sampled_from(
                [
                    "waypoints",
                    "duration",
                    "times",
                    "x",
                    "heading",
                    "elbow",
                    "eps",
                    "lam",
                    "population_size",
                    "generations",
                    "seed",
                    "wheel_radius",
                    "yaw_limits",
                    "torque_limits",
                    "heading_step",
                    "attempts",
                    "shoulder",
                    "other",
                ]
            ),
            children,
            max_size=4,
        ),
    ),
    max_leaves=12,
)
# every key a scenario mapping may have (former names too), and one it may not
SECTIONS = [*sorted(SCENARIO_KEYS), *sorted(RENAMED_KEYS), "bogus"]


@given(
    sections=st.dictionaries(st.sampled_from(SECTIONS), json_tree, max_size=6),
    waypoints=st.one_of(json_tree, hostile_paths().map(lambda a: a.tolist())),
)
def test_any_scenario_mapping_is_loaded_or_refused_with_a_documented_error(sections, waypoints):
    data = dict(sections)
    if isinstance(data.get("path"), dict) or "path" not in data:
        data["path"] = {**(data.get("path") or {}), "waypoints": waypoints}
    try:
        scenario = scenario_from_dict(data)
    except PlanningInputError as exc:
        assert str(exc)
        return
    assert np.all(np.isfinite(scenario.waypoints)) and scenario.duration > 0


# -- polygons ------------------------------------------------------------------------------


@given(points=hostile_polygons())
def test_any_point_list_is_a_counter_clockwise_polygon_or_a_polygon_error(points):
    try:
        poly = validate_polygon(points)
    except PolygonError as exc:
        assert str(exc)
        return
    assert poly.dtype == np.float64 and poly.ndim == 2 and poly.shape[1] == 2
    assert len(poly) >= 3 and np.all(np.isfinite(poly)) and shoelace(poly) > 0
    kept = points[:-1] if len(points) > len(poly) else points  # closing vertex dropped
    assert same_cycle(kept, poly) or same_cycle(kept[::-1], poly)


@given(poly=star_polygons(), clockwise=st.booleans(), closed=st.booleans())
def test_a_simple_polygon_is_accepted_in_either_orientation(poly, clockwise, closed):
    given_points = poly[::-1] if clockwise else poly
    if closed:
        given_points = np.vstack((given_points, given_points[:1]))
    out = validate_polygon(given_points)
    assert same_cycle(poly, out)  # counter-clockwise, the same vertices
    assert shoelace(out) == pytest.approx(abs(shoelace(poly)))


@given(poly=star_polygons(min_vertices=4), data=st.data())
def test_swapping_two_neighbouring_vertices_of_a_convex_polygon_is_refused(poly, data):
    # A convex polygon: the star polygon's convex hull order with equal radii.
    centre = poly.mean(axis=0)
    angles = np.sort(np.arctan2(*(poly - centre).T[::-1]))
    convex = centre + np.column_stack((np.cos(angles), np.sin(angles)))
    i = data.draw(st.integers(0, len(convex) - 1))
    j = (i + 1) % len(convex)
    crossed = convex.copy()
    crossed[[i, j]] = crossed[[j, i]]  # edges (i-1, j) and (i, j+1): diagonals that cross
    with pytest.raises(PolygonError, match="intersect|fold"):
        validate_polygon(crossed)


@given(
    polys=st.lists(star_polygons(), min_size=1, max_size=3),
    centre=st.tuples(st.floats(-6.0, 7.0), st.floats(-5.0, 6.0)),
    heading=st.one_of(st.floats(-10.0, 10.0), st.sampled_from([math.nan, math.inf])),
    margin=st.floats(0.0, 0.3),
)
def test_footprint_collisions_agree_with_vertex_containment_and_separation(
    polys, centre, heading, margin
):
    obstacles = ObstacleSet(polys)
    length, width = ROBOT.platform_length, ROBOT.platform_width
    hit = obstacles.collides(np.array(centre), np.array(heading), length, width, margin)
    assert hit.shape == () and hit.dtype == bool
    if not math.isfinite(heading):
        assert hit  # a non-finite pose counts as colliding
        return
    a, b = length / 2 + margin, width / 2 + margin
    corners = footprint_corners(np.array(centre), heading, length, width, margin)
    for poly in obstacles.polygons:
        if inside_convex_box(poly, centre, heading, a, b).any():
            assert hit  # an obstacle vertex inside the footprint
        if strictly_inside_polygon(np.vstack((corners, [centre])), poly).any():
            assert hit  # a footprint corner or its centre inside the obstacle
    c, s = math.cos(heading), math.sin(heading)
    separated = True
    for poly in obstacles.polygons:
        rel = poly - np.array(centre)
        along, across = rel @ [c, s], rel @ [-s, c]
        box_axes = (
            along.min() > a + 1e-6
            or along.max() < -a - 1e-6
            or across.min() > b + 1e-6
            or across.max() < -b - 1e-6
        )
        world_axes = (
            poly[:, 0].min() > corners[:, 0].max() + 1e-6
            or poly[:, 0].max() < corners[:, 0].min() - 1e-6
            or poly[:, 1].min() > corners[:, 1].max() + 1e-6
            or poly[:, 1].max() < corners[:, 1].min() - 1e-6
        )
        separated &= box_axes or world_axes
    if separated:
        assert not hit  # a separating axis: nothing touches


# -- the problem and the genomes -------------------------------------------------------------


@st.composite
def reachable_scenarios(draw, obstacles: bool = True) -> Scenario:
    """A scenario from the paper start whose first waypoint is near the paper's, so the
    start is usually reachable: either the paper line with its ends moved (up to 0.2 m and
    0.5 m) and maybe a bent middle point, or up to 4 more waypoints anywhere in a box around
    the paper line; maybe with obstacles anywhere near."""
    first = np.array(PAPER_LINE[0]) + draw(arrays(float, 3, elements=st.floats(-0.2, 0.2)))
    if draw(st.booleans()):
        last = np.array(PAPER_LINE[1]) + draw(arrays(float, 3, elements=st.floats(-0.5, 0.5)))
        middle = (first + last) / 2 + draw(arrays(float, (1, 3), elements=st.floats(-0.3, 0.3)))
        rest = np.vstack((middle, last)) if draw(st.booleans()) else last[None, :]
    else:
        k = draw(st.integers(1, 4))
        rest = draw(arrays(float, (k, 3), elements=st.floats(0.0, 1.0)))
        rest = np.array([-2.5, -0.5, 0.5]) + rest * np.array([5.0, 3.0, 1.7])
    polys = draw(st.lists(star_polygons(), max_size=2)) if obstacles else []
    goals = draw(st.sampled_from([(2.6779, 0.9), (None, None), (2.6779, None)]))
    return Scenario(
        np.vstack((first, rest)),
        duration=draw(st.floats(3.0, 8.0)),
        start=PAPER_START,
        goal_heading=goals[0],
        goal_shoulder=goals[1],
        eps=draw(st.sampled_from([0.0, 1.0])),
        lam=1.0,
        obstacles=tuple(polys),
        ga=GeneticSettings(population_size=10, generations=3, seed=draw(st.integers(0, 99))),
        method=draw(st.sampled_from(["paper", "general"])),
    )


def genomes_for(problem: PlanningProblem, draw) -> np.ndarray:
    count = draw(st.integers(1, 6))
    unit = draw(arrays(float, (count, problem.lower.size), elements=st.floats(0.0, 1.0)))
    return problem.lower + unit * (problem.upper - problem.lower)


@given(scenario=reachable_scenarios(), data=st.data())
def test_evaluate_is_total_and_the_kernels_agree_with_the_numpy_reference(scenario, data):
    try:
        problem = PlanningProblem(scenario)
    except PlanningInputError:
        return  # unreachable start or start in collision: documented refusals
    x = genomes_for(problem, data.draw)
    fast = problem.evaluate(x)
    reference = on_numpy(problem).evaluate(x)
    for figures in (fast, reference):
        assert figures.cost.shape == figures.valid.shape == (len(x),)
        assert np.all(np.isfinite(figures.cost[figures.valid]))
        assert np.all(np.isinf(figures.cost[~figures.valid]))
        assert not np.any(figures.torque_ok & ~figures.valid)
        assert np.all(figures.regenerated >= 0)
    np.testing.assert_array_equal(fast.valid, reference.valid)
    np.testing.assert_array_equal(fast.regenerated, reference.regenerated)
    np.testing.assert_allclose(fast.cost[fast.valid], reference.cost[fast.valid], rtol=1e-9)
    # the GA's genomes decode into the search box, and evaluate there like any x
    bits = SMALL_GA.bits_per_parameter
    genes = problem.lower.size
    genomes = data.draw(arrays(np.uint8, (3, genes * bits), elements=st.integers(0, 1)))
    decoded = decode(genomes, problem.lower, problem.upper, bits)
    assert np.all((problem.lower <= decoded) & (decoded <= problem.upper))
    assert problem.evaluate(decoded).cost.shape == (3,)


@given(
    scenario=reachable_scenarios(obstacles=False),
    x=arrays(float, (3, 8), elements=st.one_of(hostile_float, st.floats(-1e6, 1e6))),
)
def test_hostile_genomes_are_infeasible_never_a_crash(scenario, x):
    try:
        problem = PlanningProblem(scenario)
    except PlanningInputError:
        return
    x = x[:, : problem.lower.size]  # 4 genes for the paper's method, 8 for the general one
    for on_backend in (problem, on_numpy(problem)):
        figures = on_backend.evaluate(x)
        assert figures.valid.shape == (3,)
        bad = ~np.all(np.isfinite(x), axis=1)
        assert not np.any(figures.valid & bad)  # a NaN or inf genome is never feasible
        assert np.all(np.isfinite(figures.cost[figures.valid]))


# -- plans ---------------------------------------------------------------------------------


@settings(max_examples=30)
@given(scenario=reachable_scenarios())
def test_every_feasible_plan_satisfies_every_invariant(scenario):
    try:
        problem = PlanningProblem(scenario)
        result = plan_scenario(scenario, problem=problem)
    except PlanningInputError as exc:
        event(f"refused: {type(exc).__name__}")
        return
    if not result.feasible:
        event("infeasible")
        assert result.message  # says why
        return
    event("feasible")
    plan = result.plan
    motion = motion_of(problem, np.asarray(plan.metrics["parameters"]))
    obstacles = ObstacleSet(scenario.obstacles)
    assert plan_violations(plan, ROBOT, problem.q0, obstacles, resample=motion) == []
    check_plan_independently(plan, problem.q0, scenario, problem)


LINE = np.array(PAPER_LINE)
NEAR_ORIGIN = np.array([[0.0, 0.0, 0.5], [1e-300, 0.0, 0.5], [1.0, 0.0, 0.5]])


@given(
    waypoints=hostile_paths(),
    polys=st.lists(st.one_of(star_polygons(), hostile_polygons()), max_size=2),
    duration=st.one_of(st.floats(0.5, 10.0), hostile_float),
    output_dt=st.one_of(st.just(0.05), hostile_float),
)
# Bugs these found, kept as fixed examples (fixed in core/scenario/model.py): huge coordinates made
# the spline singular (LinAlgError), a huge duration overflowed (OverflowError), a tiny
# output_dt asked for 1e301 samples (ValueError), points 1e-300 m apart made a NaN path
# (refused, but as "start end-effector [nan, nan, nan] is out of reach").
@example(waypoints=LINE * [1.0, 1.0, 1e200], polys=[], duration=5.0, output_dt=0.05)
@example(waypoints=LINE * 1e300, polys=[], duration=5.0, output_dt=0.05)
@example(waypoints=LINE, polys=[], duration=1e300, output_dt=0.05)
@example(waypoints=LINE, polys=[], duration=5.0, output_dt=1e-300)
@example(waypoints=NEAR_ORIGIN, polys=[], duration=5.0, output_dt=0.05)
@example(waypoints=LINE[:1], polys=[], duration=1.0, output_dt=1.0)  # 2 samples: ValueError
def test_hostile_scenarios_plan_or_are_refused_with_a_documented_error(
    waypoints, polys, duration, output_dt
):
    try:
        scenario = Scenario(
            waypoints,
            duration=duration,
            output_dt=output_dt,
            start=PAPER_START,
            goal_heading=2.6779,
            goal_shoulder=0.9,
            obstacles=tuple(polys),
            ga=SMALL_GA,
        )
        problem = PlanningProblem(scenario)
        result = plan_scenario(scenario, problem=problem)
    except PlanningInputError as exc:
        event(f"refused: {type(exc).__name__}")
        assert str(exc)
        return
    event("feasible" if result.feasible else "infeasible")
    if not result.feasible:
        assert result.message
        return
    motion = motion_of(problem, np.asarray(result.plan.metrics["parameters"]))
    assert plan_violations(result.plan, ROBOT, problem.q0, problem.obstacles, resample=motion) == []
    check_plan_independently(result.plan, problem.q0, scenario, problem)


@pytest.mark.parametrize(
    "corrupt",
    [
        pytest.param(lambda p: p.tau.__imul__(1.1), id="torques"),
        pytest.param(lambda p: p.q[:, 4].__iadd__(1e-3), id="shoulder"),
        pytest.param(lambda p: p.qd[:, 1].__iadd__(0.05), id="slip"),
        pytest.param(lambda p: p.qd[-1].__iadd__(1e-6), id="not-at-rest"),
        pytest.param(lambda p: p.qdd.__imul__(1.2), id="accelerations"),
    ],
)
def test_the_independent_checks_catch_a_corrupted_plan(corrupt):
    scenario = Scenario(
        np.array(PAPER_LINE), start=PAPER_START, goal_heading=2.6779, goal_shoulder=0.9, ga=SMALL_GA
    )
    problem = PlanningProblem(scenario)
    plan = plan_scenario(scenario, problem=problem).plan
    check_plan_independently(plan, problem.q0, scenario, problem)  # the good plan passes
    corrupt(plan)
    with pytest.raises(AssertionError):
        check_plan_independently(plan, problem.q0, scenario, problem)


def test_the_independent_footprint_check_catches_an_obstacle_on_the_path():
    scenario = Scenario(
        np.array(PAPER_LINE), start=PAPER_START, goal_heading=2.6779, goal_shoulder=0.9, ga=SMALL_GA
    )
    problem = PlanningProblem(scenario)
    plan = plan_scenario(scenario, problem=problem).plan
    middle = plan.q[len(plan.t) // 2, :2]
    square = middle + 0.1 * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    with pytest.raises(AssertionError):
        check_plan_independently(
            plan, problem.q0, scenario.with_changes(obstacles=(square,)), problem
        )


@pytest.mark.parametrize("timed", [False, True])
def test_a_path_of_ten_thousand_poses_is_refused_before_any_work(timed):
    # Found by the node fuzz: the path spline is solved densely, so 10k waypoints asked for
    # two 800 MB matrices and minutes of the planning thread (fixed in core/scenario/model.py).
    points = np.linspace(PAPER_LINE[0], PAPER_LINE[1], 10_000)
    times = np.linspace(0.0, 5.0, 10_000) if timed else None
    with pytest.raises(PlanningInputError, match="10000 waypoints; expected at most"):
        Scenario(points, times=times, start=PAPER_START)
