"""The planning problem (section 3): vectorised evaluation, the cost of eq 21, refusals.

The paper's mixed scenario (eps = lam = 1) is the subject; the population is drawn
uniformly inside the optimizer's box, which gives valid, invalid and eq-41-regenerated
individuals together (asserted, so the comparisons below cover all three).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from mobman_ros.core.dynamics import actuator_torques
from mobman_ros.core.errors import CollisionError, UnreachableError
from mobman_ros.core.invariants import lateral_speed
from mobman_ros.core.kinematics import forward_kinematics, manipulability_of
from mobman_ros.core.problem import PARAMETER_NAMES, PlanningProblem
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.scenario import StartState, load_scenario

SCENARIOS = "config/scenarios"
FIELDS = ("cost", "valid", "torque_ok", "total_torque", "manipulability_sum", "regenerated")


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(f"{SCENARIOS}/paper_mixed.yaml")


@pytest.fixture(scope="module")
def problem(scenario):
    return PlanningProblem(scenario)


@pytest.fixture(scope="module")
def population(problem):
    x = np.random.default_rng(1).uniform(problem.lower, problem.upper, (30, 4))
    return x, problem.evaluate(x)


def assert_same(a, b, rows=slice(None)):
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(a, name)[rows], getattr(b, name), err_msg=name)


# ------------------------------------------------------------------ set-up


def test_problem_starts_from_the_scenarios_pose_and_path(problem, scenario):
    q0 = problem.q0
    start = scenario.start
    np.testing.assert_allclose(q0[:3], [start.x, start.y, start.heading], atol=0)
    np.testing.assert_allclose(forward_kinematics(problem.robot, q0), [2.0, 0.0, 1.0], atol=1e-9)
    assert q0[5] <= 0  # elbow "up"
    assert problem.via_times.shape == (20,)
    np.testing.assert_allclose(problem.via_times, np.arange(20) * 5.0 / 19, atol=1e-12)
    assert (problem.goal_heading, problem.goal_shoulder) == (2.6779, 0.9)
    assert problem.max_manipulability == problem.robot.max_manipulability()
    assert len(PARAMETER_NAMES) == 4
    np.testing.assert_array_equal(problem.lower, [-1.0, -1.0, -1.0, -1.0])
    np.testing.assert_array_equal(problem.upper, [1.0, 1.0, 1.0, 1.0])


def test_automatic_goals(scenario):
    # no goals: heading of the path's ground travel (-4, 2), shoulder kept from the start
    moved = scenario.with_changes(
        start=dataclasses.replace(scenario.start, heading=2.0),
        goal_heading=None,
        goal_shoulder=None,
    )
    problem = PlanningProblem(moved)
    assert problem.goal_heading == pytest.approx(math.atan2(2.0, -4.0))
    assert problem.goal_shoulder == problem.q0[4]


# ------------------------------------------------------------------ vectorisation


def test_population_covers_valid_invalid_and_regenerated_individuals(population):
    _, ev = population
    assert 0 < ev.valid.sum() < 30
    assert np.any(ev.valid & (ev.regenerated > 0))
    assert np.all(np.isinf(ev.cost[~ev.valid]))
    assert not np.any(ev.torque_ok & ~ev.valid)


def test_evaluate_on_a_population_equals_row_by_row(problem, population):
    x, ev = population
    for i in range(len(x)):
        one = problem.evaluate(x[i : i + 1])
        for name in FIELDS:
            got, want = getattr(one, name)[0], getattr(ev, name)[i]
            if name in ("valid", "torque_ok", "regenerated") or not np.isfinite(want):
                assert got == want, (name, i)
            else:
                assert got == pytest.approx(want, rel=1e-12), (name, i)


def test_evaluate_does_not_depend_on_the_neighbours(problem, population):
    x, ev = population
    order = np.random.default_rng(2).permutation(len(x))
    shuffled = problem.evaluate(x[order])
    for name in ("valid", "torque_ok", "regenerated"):
        np.testing.assert_array_equal(getattr(shuffled, name), getattr(ev, name)[order])
    for name in ("cost", "total_torque", "manipulability_sum"):
        np.testing.assert_allclose(getattr(shuffled, name), getattr(ev, name)[order], rtol=1e-12)


def test_evaluate_is_deterministic_including_regenerations(problem, scenario, population):
    x, ev = population
    assert_same(problem.evaluate(x), ev)
    assert_same(PlanningProblem(scenario).evaluate(x), ev)  # a fresh problem too
    doubled = problem.evaluate(np.concatenate((x, x)))
    assert_same(doubled, ev, slice(0, 30))
    assert_same(doubled, ev, slice(30, 60))


def test_regenerations_depend_on_the_regeneration_seed(scenario, population):
    # the eq-41 draws are keyed: another regeneration seed changes some regenerated individual,
    # so the determinism above is not the absence of randomness
    x, ev = population
    other = PlanningProblem(
        scenario.with_changes(regeneration=dataclasses.replace(scenario.regeneration, seed=1))
    )
    again = other.evaluate(x)
    regenerated = (ev.regenerated > 0) | (again.regenerated > 0)
    unregenerated = (ev.regenerated == 0) & (again.regenerated == 0)
    np.testing.assert_array_equal(again.cost[unregenerated], ev.cost[unregenerated])
    assert np.any(again.cost[regenerated] != ev.cost[regenerated])


def test_a_regeneration_seed_evaluates_without_warnings(scenario):
    problem = PlanningProblem(
        scenario.with_changes(regeneration=dataclasses.replace(scenario.regeneration, seed=7))
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        problem.evaluate(np.zeros((2, 4)))


# ------------------------------------------------------------------ the cost, eq 21


def test_cost_is_eq_21_recomputed_from_the_sampled_motion(problem, scenario, population):
    x, ev = population
    times = problem.via_times
    w_m = problem.robot.max_manipulability()
    checked = 0
    for i in np.flatnonzero(ev.valid):
        motion = problem.sample(x[i], times)
        q, qd, qdd, tau = motion.q, motion.qd, motion.qdd, motion.tau
        # the sampled motion at the via times is the evaluated one: same IK, same torques
        np.testing.assert_allclose(
            forward_kinematics(problem.robot, q), problem.via_ee[0], atol=1e-9
        )
        np.testing.assert_allclose(tau, actuator_torques(problem.robot, q, qd, qdd), atol=1e-9)
        assert np.all(motion.valid)
        effort = np.trapezoid(np.sum(tau**2, axis=1), times)
        w = manipulability_of(problem.robot, q[:, 4], q[:, 5])
        deficit = np.trapezoid(w_m - w, times)
        assert ev.total_torque[i] == pytest.approx(effort, rel=1e-12)
        assert ev.manipulability_sum[i] == pytest.approx(w.sum(), rel=1e-12)
        assert ev.cost[i] == pytest.approx(
            scenario.eps * effort + scenario.lam * deficit, rel=1e-12
        )
        limits = np.asarray(problem.robot.torque_limits)
        assert ev.torque_ok[i] == bool(np.all(np.abs(tau) <= limits))
        checked += 1
    assert checked == ev.valid.sum()


def test_cost_weights(population):
    # eps = 1, lam = 0 (paper_torque): the cost is the total torque alone
    x, _ = population
    torque_only = PlanningProblem(load_scenario(f"{SCENARIOS}/paper_torque.yaml"))
    ev = torque_only.evaluate(x)
    np.testing.assert_array_equal(ev.cost[ev.valid], ev.total_torque[ev.valid])
    manip = PlanningProblem(load_scenario(f"{SCENARIOS}/paper_manipulability.yaml"))
    ev = manip.evaluate(x)
    n = manip.via_times
    # eps = 0, lam = 1: T w_m - trapezoid(w); trapezoid(w) = h (sum w - (w_0 + w_N)/2)
    for i in np.flatnonzero(ev.valid)[:3]:
        q = manip.sample(x[i], n).q
        w = manipulability_of(manip.robot, q[:, 4], q[:, 5])
        h = n[1] - n[0]
        expected = 5.0 * manip.max_manipulability - h * (w.sum() - (w[0] + w[-1]) / 2)
        assert ev.cost[i] == pytest.approx(expected, rel=1e-12)


def test_tight_torque_limits_flag_without_invalidating(scenario, population):
    x, ev = population
    tight = scenario.with_changes(
        robot=dataclasses.replace(scenario.robot, torque_limits=(1.0, 1.0, 1.0, 1.0, 1.0))
    )
    flagged = PlanningProblem(tight).evaluate(x)
    np.testing.assert_array_equal(flagged.valid, ev.valid)
    assert not np.any(flagged.torque_ok)
    assert np.any(ev.torque_ok)


# ------------------------------------------------------------------ the sampled motion


def _unregenerated(population):
    x, ev = population
    return x[np.flatnonzero(ev.valid & (ev.regenerated == 0))[0]]


def test_sample_realises_the_encoded_quintics_of_eq_40(problem, population):
    # x = [heading acc at 0, at T, shoulder acc at 0, at T]; both joints start at the start
    # state and end at their goals at rest (eqs 30-39)
    x = _unregenerated(population)
    motion = problem.sample(x, np.array([0.0, 2.5, 5.0]))
    q, qd, qdd = motion.q, motion.qd, motion.qdd
    np.testing.assert_allclose(q[0], problem.q0, atol=1e-9)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)
    np.testing.assert_allclose(q[-1, [2, 4]], [problem.goal_heading, problem.goal_shoulder])
    np.testing.assert_allclose(qdd[[0, -1], 2], x[:2], atol=1e-12)
    np.testing.assert_allclose(qdd[[0, -1], 4], x[2:], atol=1e-12)


def test_sample_keeps_the_constraint_and_the_path_on_a_fine_grid(problem, population):
    x = _unregenerated(population)
    fine = np.linspace(0.0, 5.0, 381)  # 20 samples per via-point interval
    motion = problem.sample(x, fine)
    assert np.all(motion.valid)
    np.testing.assert_allclose(
        forward_kinematics(problem.robot, motion.q), problem.path.sample(fine)[0], atol=1e-9
    )
    peak = np.max(np.hypot(motion.qd[:, 0], motion.qd[:, 1]))
    assert np.max(np.abs(lateral_speed(motion.q, motion.qd))) <= 1e-6 * peak
    # at the via times it is the via-point motion up to the platform's finer stepping
    coarse = problem.sample(x, problem.via_times)
    at_via = motion.q[::20]
    np.testing.assert_allclose(at_via[:, [2, 4, 5]], coarse.q[:, [2, 4, 5]], atol=1e-12)
    assert np.max(np.abs(at_via[:, :2] - coarse.q[:, :2])) < 5e-3
    assert np.max(np.abs(at_via[:, 3] - coarse.q[:, 3])) < 5e-3


# ------------------------------------------------------------------ refusals


def test_start_in_an_obstacle_raises_collision_error(scenario):
    start = scenario.start
    box = [[start.x - 0.2, start.y - 0.2], [start.x + 0.2, start.y - 0.2],
           [start.x + 0.2, start.y + 0.2], [start.x - 0.2, start.y + 0.2]]  # fmt: skip
    with pytest.raises(CollisionError, match="footprint"):
        PlanningProblem(scenario.with_changes(obstacles=(np.array(box),)))
    # an obstacle the footprint only touches at its front-left corner collides too
    u = np.array([math.cos(start.heading), math.sin(start.heading)])
    n = np.array([-u[1], u[0]])
    corner = np.array([start.x, start.y]) + 0.7 * u + 0.5 * n
    touching = corner + np.array([[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]]) @ np.stack((u, n))
    with pytest.raises(CollisionError):
        PlanningProblem(scenario.with_changes(obstacles=(touching,)))
    # and moved 1 cm away along the heading it does not
    PlanningProblem(scenario.with_changes(obstacles=(touching + 0.01 * u,)))


def test_start_out_of_reach_raises_unreachable_error(scenario):
    far = scenario.with_changes(waypoints=np.array([[9.0, 0.0, 1.0], [-2.0, 2.0, 2.0]]))
    with pytest.raises(UnreachableError, match="reach"):
        PlanningProblem(far)
    behind = scenario.with_changes(start=StartState(x=3.163, y=-0.581, heading=-0.4637))
    with pytest.raises(UnreachableError, match="yaw"):
        PlanningProblem(behind)


def test_path_out_of_vertical_reach_raises_unreachable_error(scenario):
    high = scenario.with_changes(waypoints=np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 3.5]]))
    with pytest.raises(UnreachableError):
        PlanningProblem(high)


def test_start_with_a_back_pointing_forearm_samples_from_the_start_state():
    target = forward_kinematics(RobotParams(), np.array([0, 0, 0, 0, 0, -2.5]))
    scenario = load_scenario(f"{SCENARIOS}/paper_mixed.yaml").with_changes(
        waypoints=np.stack((target, target + [1.2, 0.3, -0.05])),
        start=StartState(0.0, 0.0, 0.0, "up"),
        goal_heading=0.0,
        goal_shoulder=0.0,
    )
    problem = PlanningProblem(scenario)
    assert problem.q0[5] == pytest.approx(-2.5)
    np.testing.assert_allclose(problem.sample(np.zeros(4), np.array([0.0])).q[0], problem.q0)
