"""The general method: what is optimised is what is published, and handovers continue.

The general method (core/general.py) evaluates every individual on the published sample
grid with every publication gate scored inside the search. These tests hold: the
published plan's cost equals the optimiser's and eq 21 over the published samples; the
compiled kernel equals the numpy rollout; the shape bumps leave the start state and the
rest at the end untouched; a handover continues the running plan in q, qd and the encoded
joints' qdd; the violation grades infeasibility and the GA ranks by it.
"""

from __future__ import annotations

import numpy as np
import pytest

from mobman_ros.core import kernels
from mobman_ros.core.dynamics import actuator_torques
from mobman_ros.core.general import shape_basis
from mobman_ros.core.handover import scenario_from_state, state_at
from mobman_ros.core.invariants import plan_violations
from mobman_ros.core.kinematics import ee_acceleration, ee_velocity, manipulability
from mobman_ros.core.optimizers.base import Evaluation
from mobman_ros.core.optimizers.genetic import fitness
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.robot import RobotParams
from mobman_ros.core.scenario import load_scenario


@pytest.fixture(scope="module", params=["paper_mixed", "paper_obstacle"])
def scenario(request):
    paper = load_scenario(f"config/scenarios/{request.param}.yaml")
    return paper.with_changes(method="general")


@pytest.fixture(scope="module")
def planned(scenario):
    problem = PlanningProblem(scenario)
    result = plan_scenario(scenario, problem=problem)
    assert result.feasible, result.message
    return problem, result


def _eq21(problem, plan):
    s = problem.scenario
    effort = np.einsum("sk,sk->s", plan.tau, plan.tau)
    w = manipulability(problem.robot, plan.q)
    return s.eps * np.trapezoid(effort, plan.t) + s.lam * np.trapezoid(
        problem.max_manipulability - w, plan.t
    )


def test_published_cost_is_the_optimisers_and_eq_21_over_the_published_samples(planned):
    problem, result = planned
    plan = result.plan
    published = np.array(plan.metrics["parameters"])
    assert plan.metrics["cost"] == pytest.approx(problem.evaluate(published).cost[0], rel=1e-12)
    assert plan.metrics["cost"] == pytest.approx(_eq21(problem, plan), rel=1e-9)
    if result.rejected == 0:  # the search's best was published
        assert plan.metrics["cost"] == pytest.approx(result.optimizer.best.cost, rel=1e-12)
    assert plan_violations(plan, problem.robot, problem.q0, problem.obstacles) == []


def test_published_cost_never_exceeds_the_historys_best(planned):
    _, result = planned
    if result.rejected:
        pytest.skip("the publication check rejected the best")
    best = min(r.best_so_far for r in result.optimizer.history if np.isfinite(r.best_so_far))
    assert result.plan.metrics["cost"] <= best * (1 + 1e-12)


def test_the_general_plan_holds_its_torque_bounds_at_every_sample(planned):
    problem, result = planned
    assert np.all(np.abs(result.plan.tau) <= np.asarray(problem.robot.torque_limits))


@pytest.mark.skipif(not kernels.AVAILABLE, reason="numba not installed")
def test_the_kernel_equals_the_numpy_rollout(planned):
    problem, result = planned
    general = PlanningProblem(problem.scenario, backend="numpy").general
    compiled = PlanningProblem(problem.scenario, backend="compiled").general
    rng = np.random.default_rng(3)
    x = rng.uniform(general.lower, general.upper, size=(64, general.lower.size))
    x[0] = 0.5 * (general.lower + general.upper)
    x[1:6] = [c.x for c in result.optimizer.candidates[:5]]
    reference = general.rollout(x)
    cost, valid, violation, total, w_sum = compiled.figures(x)
    assert valid.any() and not valid.all()  # both kinds are compared
    np.testing.assert_array_equal(valid, reference.valid)
    np.testing.assert_allclose(cost[valid], reference.cost[valid], rtol=1e-10)
    assert np.all(np.isinf(cost[~valid]))
    assert np.all((violation == 0) == valid)
    # an invalid individual's violation may pass near a guard's threshold (forearm vertical,
    # arm across the heading), where a 1-ulp difference (arcsin: see kernels) flips the
    # guard and the size of the violation at that sample: most agree to rounding
    close = np.isclose(violation, reference.violation, rtol=1e-6, atol=1e-9)
    assert close.mean() >= 0.9, np.flatnonzero(~close)
    np.testing.assert_allclose(total[valid], reference.total_torque[valid], rtol=1e-10)
    np.testing.assert_allclose(w_sum, reference.manipulability_sum, rtol=1e-10)


def test_violation_is_zero_exactly_for_valid_individuals(scenario):
    general = PlanningProblem(scenario).general
    rng = np.random.default_rng(4)
    x = rng.uniform(general.lower, general.upper, size=(64, general.lower.size))
    m = general.rollout(x)
    assert np.all((m.violation == 0) == m.valid)
    assert np.all(m.violation[~m.valid] > 0)


def test_shape_bumps_vanish_with_their_derivatives_at_both_ends():
    T = 4.0
    pos, vel, acc = shape_basis(T, np.array([0.0, T]), terms=3)
    for a in (pos, vel, acc):
        np.testing.assert_array_equal(a, 0.0)
    # and they are the derivatives of each other (central differences on a fine grid)
    t = np.linspace(0.0, T, 4001)
    pos, vel, acc = shape_basis(T, t, terms=3)
    np.testing.assert_allclose(np.gradient(pos, t, axis=1), vel, atol=2e-4)
    np.testing.assert_allclose(np.gradient(vel, t, axis=1), acc, atol=5e-3)


def test_graded_fitness_ranks_invalid_below_valid_and_by_violation():
    evaluation = Evaluation(
        cost=np.array([10.0, 20.0, np.inf, np.inf]),
        valid=np.array([True, True, False, False]),
        torque_ok=np.array([True, True, False, False]),
        violation=np.array([0.0, 0.0, 1.0, 5.0]),
    )
    f = fitness(evaluation, 0.05)
    assert f[0] > f[1] > f[2] > f[3] > 0
    plain = Evaluation(cost=evaluation.cost, valid=evaluation.valid, torque_ok=evaluation.torque_ok)
    assert np.all(fitness(plain, 0.05)[2:] == 0)  # the paper's rule without a violation


def test_ee_acceleration_is_the_derivative_of_ee_velocity():
    robot = RobotParams()
    rng = np.random.default_rng(5)
    for _ in range(5):
        q, qd, qdd = rng.normal(size=(3, 6))
        h = 1e-6
        ahead = ee_velocity(robot, q + h * qd, qd + h * qdd)
        behind = ee_velocity(robot, q - h * qd, qd - h * qdd)
        np.testing.assert_allclose(
            ee_acceleration(robot, q, qd, qdd), (ahead - behind) / (2 * h), atol=1e-6
        )


@pytest.mark.parametrize("elapsed", [0.7, 1.9, 2.6, 3.4])
def test_handover_continues_q_qd_and_the_encoded_accelerations(elapsed):
    template = load_scenario("config/scenarios/paper_mixed.yaml").with_changes(method="general")
    running = plan_scenario(template).plan
    q, qd, qdd = state_at(running, elapsed)
    target = np.array([[-1.5, 1.8, 1.6]])
    scenario = scenario_from_state(template, q, target, qd=qd, qdd=qdd, duration=4.0)
    assert scenario.start.heading_acceleration == pytest.approx(qdd[2])
    assert scenario.start.shoulder_acceleration == pytest.approx(qdd[4])
    np.testing.assert_allclose(
        scenario.start_ee_acceleration, ee_acceleration(template.robot, q, qd, qdd), atol=1e-12
    )

    problem = PlanningProblem(scenario)
    result = plan_scenario(scenario, problem=problem)
    assert result.feasible, result.message
    plan = result.plan
    np.testing.assert_allclose(plan.q[0], q, atol=1e-9)
    np.testing.assert_allclose(plan.qd[0], qd, atol=1e-9)
    # every joint continues in acceleration (the path starts with start_ee_acceleration),
    # and so the actuator torques do not step at the switch
    np.testing.assert_allclose(plan.qdd[0], qdd, atol=1e-8)
    torque_step = np.abs(plan.tau[0] - actuator_torques(template.robot, q, qd, qdd)).max()
    assert torque_step < 1e-8  # N m


def test_the_footprint_swept_between_samples_stays_clear(planned):
    problem, result = planned
    if not problem.obstacles.polygons:
        pytest.skip("no obstacle in this scenario")
    s = problem.scenario
    fine = np.linspace(0.0, s.duration, int(round(s.duration / s.output_dt)) * 20 + 1)
    motion = problem.sample(np.array(result.plan.metrics["parameters"]), fine)
    r = problem.robot
    hits = problem.obstacles.collides(
        motion.q[:, :2], motion.q[:, 2], r.platform_length, r.platform_width
    )
    assert not hits.any()


def test_a_hits_depth_is_the_footprints_overlap_with_the_obstacle():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    obstacles = kernels.obstacle_edges([square])
    a, b = 0.7, 0.5  # half extents of the footprint, m
    for centre_x, depth in ((-0.8, 0.0), (-0.6, 0.1), (-0.4, 0.3), (0.2, 0.9)):
        # heading 0: the footprint spans [x - a, x + a] over the square's left edge
        found = kernels.overlap_depth(centre_x, 0.5, 0.0, a, b, obstacles.edges)
        hit = kernels.footprint_hits(centre_x, 0.5, 0.0, a, b, obstacles.edges, 1.0)
        assert found == pytest.approx(depth, abs=1e-12)
        assert hit == (depth > 0)
    # turned by 90 degrees the footprint's half width spans x: 0.5 from the centre
    assert kernels.overlap_depth(-0.3, 0.5, np.pi / 2, a, b, obstacles.edges) == (
        pytest.approx(0.2, abs=1e-12)
    )


def test_distinct_rows_match_numpys_unique():
    from mobman_ros.core.backends import distinct_rows as _distinct_rows

    rng = np.random.default_rng(6)
    for _ in range(50):
        x = rng.integers(0, 3, size=(int(rng.integers(1, 30)), 3)).astype(float)
        rows, inverse = _distinct_rows(x)
        expected, expected_inverse = np.unique(x, axis=0, return_inverse=True)
        np.testing.assert_array_equal(rows, expected)
        np.testing.assert_array_equal(inverse, expected_inverse.ravel())
