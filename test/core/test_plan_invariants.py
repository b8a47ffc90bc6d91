"""Every invariant of MODEL.md's plan file, at every sample, on the four paper scenarios.

Each invariant is checked here independently of ``plan_violations`` (with its own
arithmetic), then ``plan_violations`` is shown to pass the good plans and to name the
broken invariant of a plan corrupted on purpose, one corruption per invariant. Last, the
plan file's round trip.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re

import numpy as np
import pytest

from mobman_ros.core.dynamics import actuator_torques
from mobman_ros.core.errors import ScenarioError
from mobman_ros.core.geometry import ObstacleSet
from mobman_ros.core.invariants import piecewise_gradient, plan_violations
from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.plan import Plan
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.robot import ACTUATOR_NAMES, JOINT_NAMES, RobotParams
from mobman_ros.core.scenario import load_scenario, scenario_from_dict

NAMES = ("torque", "manipulability", "mixed", "obstacle")
SEEDS = (0, 1, 2)
CASES = [(name, seed) for name in NAMES for seed in SEEDS]
IDS = [f"{name}-seed{seed}" for name, seed in CASES]


@dataclasses.dataclass
class Planned:
    scenario: object
    problem: PlanningProblem
    plan: Plan


@pytest.fixture(scope="module")
def planned() -> dict[tuple[str, int], Planned]:
    out = {}
    for name, seed in CASES:
        base = load_scenario(f"config/scenarios/paper_{name}.yaml")
        scenario = base.with_changes(ga=dataclasses.replace(base.ga, seed=seed))
        problem = PlanningProblem(scenario)
        result = plan_scenario(scenario, problem=problem)
        assert result.feasible, (name, seed, result.message)
        out[name, seed] = Planned(scenario, problem, result.plan)
    return out


@pytest.fixture(params=CASES, ids=IDS)
def case(request, planned) -> Planned:
    return planned[request.param]


# ------------------------------------------------------------------ independent checks


def test_sample_times(case):
    t, s = case.plan.t, case.scenario
    assert t[0] == 0.0 and t[-1] == s.duration
    assert np.all(np.diff(t) > 0)
    np.testing.assert_allclose(np.diff(t), s.output_dt, rtol=1e-9)
    n = t.size
    for name, width in (("q", 6), ("qd", 6), ("qdd", 6), ("tau", 5), ("ee_ref", 3)):
        assert getattr(case.plan, name).shape == (n, width), name
    assert case.plan.manipulability.shape == (n,)


def test_q_starts_at_the_start_state(case):
    q0, s, robot = case.plan.q[0], case.scenario, case.scenario.robot
    np.testing.assert_allclose(q0, case.problem.q0, atol=1e-9)
    # and that state is the scenario's: its base pose, its first waypoint, its elbow
    np.testing.assert_allclose(q0[:3], [s.start.x, s.start.y, s.start.heading], atol=1e-9)
    np.testing.assert_allclose(forward_kinematics(robot, q0), s.waypoints[0], atol=1e-9)
    assert (q0[5] <= 0) == (s.start.elbow == "up")


def test_qd_is_zero_at_both_ends(case):
    np.testing.assert_allclose(case.plan.qd[[0, -1]], 0.0, atol=1e-9)


def test_fk_follows_the_path_within_1_mm(case):
    plan, s = case.plan, case.scenario
    # ee_ref is the path itself, from the scenario (not taken on trust from the plan)
    np.testing.assert_allclose(plan.ee_ref, s.path.sample(plan.t)[0], atol=1e-12)
    np.testing.assert_allclose(plan.ee_ref[[0, -1]], s.waypoints[[0, -1]], atol=1e-12)
    error = np.linalg.norm(forward_kinematics(s.robot, plan.q) - plan.ee_ref, axis=1)
    assert error.max() <= 1e-3


def test_lateral_velocity_is_at_most_1e3_of_the_peak_speed(case):
    q, qd = case.plan.q, case.plan.qd
    heading = q[:, 2]
    sideways = np.abs(-qd[:, 0] * np.sin(heading) + qd[:, 1] * np.cos(heading))  # eq 46
    peak = np.max(np.hypot(qd[:, 0], qd[:, 1]))
    assert peak > 0.1  # the platform does move
    assert sideways.max() <= 1e-3 * peak


def test_rates_agree_with_numerical_derivatives(case):
    # Integral forms with O(h^4) error: q by the Hermite-corrected trapezoid of qd and qdd,
    # qd by Simpson's rule over qdd. Both must hold within 0.5 % of the peak rate.
    t, q, qd, qdd = case.plan.t, case.plan.q, case.plan.qd, case.plan.qdd
    h = np.diff(t)[:, None]
    predicted = h / 2 * (qd[1:] + qd[:-1]) + h**2 / 12 * (qdd[:-1] - qdd[1:])
    q_error = np.abs(np.diff(q, axis=0) - predicted) / h / (np.abs(qd).max(0) + 1e-3)
    assert q_error.max() < 5e-3
    span = t[2:] - t[:-2]
    simpson = span[:, None] / 6 * (qdd[:-2] + 4 * qdd[1:-1] + qdd[2:])
    qd_error = np.abs(qd[2:] - qd[:-2] - simpson) / span[:, None] / (np.abs(qdd).max(0) + 1e-3)
    assert qd_error.max() < 5e-3


def test_joint_bounds_hold_at_every_sample(case):
    robot, q = case.scenario.robot, case.plan.q
    for column, (lo, hi) in zip((3, 4, 5), robot.arm_joint_limits, strict=True):
        assert np.all((q[:, column] >= lo) & (q[:, column] <= hi)), JOINT_NAMES[column]


def test_footprint_touches_no_obstacle(case):
    robot, q = case.scenario.robot, case.plan.q
    obstacles = ObstacleSet(case.scenario.obstacles)
    hits = obstacles.collides(q[:, :2], q[:, 2], robot.platform_length, robot.platform_width)
    assert not np.any(hits)


def test_obstacle_lies_where_the_obstacle_free_plans_pass(planned):
    # the obstacle scenario is a real test: every obstacle-free mixed plan drives through it
    robot = RobotParams()
    obstacle = ObstacleSet(planned["obstacle", 0].scenario.obstacles)
    assert len(obstacle) == 1
    for seed in SEEDS:
        q = planned["mixed", seed].plan.q
        assert np.any(obstacle.collides(q[:, :2], q[:, 2], robot.platform_length, 1.0))


def test_tau_is_the_inverse_dynamics_of_each_row(case):
    plan = case.plan
    expected = actuator_torques(case.scenario.robot, plan.q, plan.qd, plan.qdd)
    np.testing.assert_allclose(plan.tau, expected, atol=1e-9)
    # and it is not trivially zero: the arm holds itself up against gravity
    assert np.all(np.abs(plan.tau[:, 3]) > 10.0)


def test_manipulability_column_is_eq_20(case):
    robot, q = case.scenario.robot, case.plan.q
    rho = np.cos(q[:, 4]) + np.cos(q[:, 4] + q[:, 5])  # l5 = l6 = 1
    np.testing.assert_allclose(case.plan.manipulability, np.abs(np.sin(q[:, 5]) * rho))
    assert robot.upper_arm_length == robot.forearm_length == 1.0


def test_metrics_are_the_via_point_figures(case):
    metrics, s = case.plan.metrics, case.scenario
    assert metrics["feasible"] is True
    assert (metrics["eps"], metrics["lam"]) == (s.eps, s.lam)
    x = np.asarray(metrics["parameters"])
    figures = case.problem.evaluate(x[None, :])
    assert metrics["total_torque"] == figures.total_torque[0]
    assert metrics["manipulability_sum"] == figures.manipulability_sum[0]
    assert metrics["cost"] == figures.cost[0]
    assert len(case.plan.history) == s.ga.generations
    assert [h["generation"] for h in case.plan.history] == list(range(s.ga.generations))


def test_plan_violations_passes_every_good_plan(case):
    problem = case.problem
    assert plan_violations(case.plan, problem.robot, problem.q0, problem.obstacles) == []
    assert plan_violations(case.plan, problem.robot) == []  # obstacles from the plan itself


# ------------------------------------------------------------------ the checker can fail


@pytest.fixture(scope="module")
def reference(planned) -> Planned:
    return planned["mixed", 0]


def corrupted(plan: Plan) -> Plan:
    return copy.deepcopy(plan)


def recompute_tau(plan: Plan, robot: RobotParams) -> Plan:
    plan.tau = actuator_torques(robot, plan.q, plan.qd, plan.qdd)
    return plan


def violations(reference: Planned, plan: Plan, **overrides) -> list[str]:
    kwargs = dict(
        robot=reference.problem.robot,
        start=reference.problem.q0,
        obstacles=reference.problem.obstacles,
    )
    kwargs.update(overrides)
    return plan_violations(plan, **kwargs)


def assert_only(problems: list[str], pattern: str) -> None:
    assert len(problems) == 1, problems
    assert re.search(pattern, problems[0]), problems[0]


def test_detects_a_plan_not_at_the_start_state(reference):
    start = reference.problem.q0 + np.array([0, 0, 0, 0, 1e-6, 0])
    assert_only(violations(reference, reference.plan, start=start), r"q\[0\] .* is not the start")


def test_detects_a_shifted_plan(reference):
    plan = corrupted(reference.plan)
    plan.q[:, 0] += 0.01
    problems = violations(reference, plan)
    assert any(re.search(r"q\[0\] .* is not the start", p) for p in problems)
    assert any(re.search(r"FK\(q\) is 10\.000 mm from ee_ref", p) for p in problems)


@pytest.mark.parametrize("end", ["start", "end"])
def test_detects_motion_at_an_end(reference, end):
    plan = corrupted(reference.plan)
    plan.qd[0 if end == "start" else -1, 3] = 1e-6
    recompute_tau(plan, reference.problem.robot)
    assert_only(violations(reference, plan), rf"qd at the {end} is not zero")


def test_detects_the_end_effector_off_the_path(reference):
    plan = corrupted(reference.plan)
    plan.ee_ref[60, 2] += 0.002
    assert_only(violations(reference, plan), r"FK\(q\) is 2\.000 mm from ee_ref at t = 3\.000 s")


def test_detects_slip(reference):
    plan = corrupted(reference.plan)
    # a smooth sideways velocity of 0.2 % of the peak speed (twice the bound), zero at the ends
    peak = np.max(np.hypot(plan.qd[:, 0], plan.qd[:, 1]))
    side = 2e-3 * peak * np.sin(np.pi * plan.t / plan.t[-1])
    heading = plan.q[:, 2]
    plan.qd[:, 0] += -np.sin(heading) * side
    plan.qd[:, 1] += np.cos(heading) * side
    recompute_tau(plan, reference.problem.robot)
    assert_only(violations(reference, plan), r"lateral speed .* \(platform slips\)")


def test_detects_a_rate_that_is_not_the_derivative(reference):
    plan = corrupted(reference.plan)
    plan.qd[50, 3] += 0.1 * np.abs(plan.qd[:, 3]).max()
    recompute_tau(plan, reference.problem.robot)
    problems = violations(reference, plan)
    assert any(re.search(r"qd\[theta4\] disagrees .* at t = 2\.500 s", p) for p in problems)


def test_detects_an_acceleration_that_is_not_the_derivative(reference):
    plan = corrupted(reference.plan)
    plan.qdd[50, 4] += 0.1 * np.abs(plan.qdd[:, 4]).max()
    recompute_tau(plan, reference.problem.robot)
    assert_only(violations(reference, plan), r"qdd\[theta5\] disagrees .* at t = 2\.500 s")


def test_detects_a_joint_out_of_its_bounds(reference):
    q = reference.plan.q
    # a robot whose elbow bounds exclude the elbow's range in this plan
    lo, hi = q[:, 5].min(), q[:, 5].max()
    tight = dataclasses.replace(reference.problem.robot, elbow_limits=(lo + 0.01, hi + 0.5))
    assert_only(violations(reference, reference.plan, robot=tight), r"theta6 leaves its bounds")


def test_detects_the_footprint_on_an_obstacle(reference):
    x, y = reference.plan.q[50, :2]
    box = np.array([[x - 0.1, y - 0.1], [x + 0.1, y - 0.1], [x + 0.1, y + 0.1], [x - 0.1, y + 0.1]])
    pattern = r"the footprint touches an obstacle at t = 2\.[0-9]+ s"
    assert_only(violations(reference, reference.plan, obstacles=ObstacleSet([box])), pattern)
    # the same obstacle written into the plan file is found when none is passed
    plan = corrupted(reference.plan)
    plan.obstacles = [box.tolist()]
    assert_only(violations(reference, plan, obstacles=None), pattern)


def test_detects_torques_that_are_not_the_inverse_dynamics(reference):
    plan = corrupted(reference.plan)
    plan.tau[10, 2] += 1e-3
    assert_only(violations(reference, plan), r"tau is not the inverse dynamics")


def test_detects_non_finite_values_and_bad_times(reference):
    plan = corrupted(reference.plan)
    plan.q[5, 3] = np.nan
    assert_only(violations(reference, plan), r"q has non-finite values")
    plan = corrupted(reference.plan)
    plan.t = plan.t + 0.01
    assert_only(violations(reference, plan), r"t must start at 0")


def test_detects_a_start_velocity_that_is_not_the_handovers(reference):
    problems = violations(reference, reference.plan, start_ee_velocity=np.array([0.1, 0, 0]))
    assert_only(problems, r"start end-effector velocity .* is not the handover's")


# ------------------------------------------------------------------ the plan file

MODEL_KEYS = {
    "joint_names",
    "actuator_names",
    "t",
    "q",
    "qd",
    "qdd",
    "tau",
    "ee_ref",
    "manipulability",
    "metrics",
    "history",
    "robot",
    "obstacles",
    "ga",
}


@pytest.fixture(scope="module")
def saved(planned, tmp_path_factory):
    plan = planned["obstacle", 0].plan
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    plan.save(path)
    return plan, path


def test_plan_file_has_the_model_keys(saved):
    _, path = saved
    data = json.loads(path.read_text())
    assert MODEL_KEYS <= set(data)
    assert data["joint_names"] == ["base_x", "base_y", "base_yaw", "theta4", "theta5", "theta6"]
    assert data["actuator_names"] == ["right_wheel", "left_wheel", "theta4", "theta5", "theta6"]
    n = len(data["t"])
    for key, width in (("q", 6), ("qd", 6), ("qdd", 6), ("tau", 5), ("ee_ref", 3)):
        assert len(data[key]) == n and all(len(row) == width for row in data[key]), key
    assert len(data["manipulability"]) == n
    for key in ("total_torque", "manipulability_sum", "cost", "eps", "lam", "feasible"):
        assert key in data["metrics"], key
    assert data["metrics"]["feasible"] is True
    assert all({"generation", "best_cost", "mean_cost"} <= set(h) for h in data["history"])
    assert len(data["obstacles"]) == 1 and len(data["obstacles"][0]) == 4
    assert RobotParams.from_dict(data["robot"]) == RobotParams()
    assert data["ga"]["population_size"] == 50 and data["ga"]["generations"] == 40


def test_plan_file_round_trip(saved):
    plan, path = saved
    loaded = Plan.load(path)
    for key in ("t", "q", "qd", "qdd", "tau", "ee_ref", "manipulability"):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(plan, key), err_msg=key)
    assert loaded.metrics == plan.metrics
    assert loaded.history == plan.history
    assert loaded.robot == plan.robot and loaded.ga == plan.ga
    assert loaded.obstacles == plan.obstacles
    assert loaded.joint_names == JOINT_NAMES and loaded.actuator_names == ACTUATOR_NAMES
    # the file alone is enough to check it: robot and obstacles from the file
    assert plan_violations(loaded, RobotParams.from_dict(loaded.robot)) == []


def test_plan_file_alone_reproduces_the_plan(saved):
    plan, path = saved
    loaded = Plan.load(path)
    again = plan_scenario(scenario_from_dict(loaded.scenario)).plan
    np.testing.assert_array_equal(again.q, plan.q)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        pytest.param(lambda d: d.pop("tau"), r"lacks \['tau'\]", id="missing-tau"),
        pytest.param(lambda d: d.pop("metrics"), r"lacks \['metrics'\]", id="missing-metrics"),
        pytest.param(
            lambda d: d.update(q=[row[:5] for row in d["q"]]), r"q must have rows of 6", id="q-5"
        ),
        pytest.param(
            lambda d: d.update(tau=[row + [0.0] for row in d["tau"]]),
            r"tau must have rows of 5",
            id="tau-6",
        ),
    ],
)
def test_malformed_plan_files_are_refused_by_name(saved, change, match):
    plan, _ = saved
    data = plan.to_dict()
    change(data)
    with pytest.raises(ScenarioError, match=match):
        Plan.from_dict(data)


def test_unreadable_plan_files_are_refused(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read plan file"):
        Plan.load(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ScenarioError, match="cannot read plan file"):
        Plan.load(bad)


def test_non_finite_metrics_are_written_as_null(saved, tmp_path):
    plan, _ = saved
    odd = copy.deepcopy(plan)
    odd.metrics = dict(odd.metrics, cost=math.inf)
    path = tmp_path / "odd.json"
    odd.save(path)
    assert json.loads(path.read_text())["metrics"]["cost"] is None


# ------------------------------------------------------------------ issue 9 invariants


def test_rates_are_checked_on_the_problems_resampling(reference):
    from mobman_ros.core.planner import motion_of

    plan = reference.plan
    motion = motion_of(reference.problem, np.asarray(plan.metrics["parameters"]))
    assert violations(reference, plan, resample=motion) == []
    corrupt = corrupted(plan)
    corrupt.qd[50, 3] += 0.1 * np.abs(corrupt.qd[:, 3]).max()
    recompute_tau(corrupt, reference.problem.robot)
    problems = violations(reference, corrupt, resample=motion)
    assert any(re.search(r"qd\[theta4\] disagrees .* at t = 2\.500 s", p) for p in problems)

    def wrong_rates(times):  # a motion whose qdd is not the derivative of its qd
        q, qd, qdd = motion(times)
        return q, qd, qdd * 1.1

    problems = violations(reference, plan, resample=wrong_rates)
    assert any(re.search(r"qdd\[.*\] disagrees with the derivative of the motion", p)
               for p in problems)  # fmt: skip


def test_torque_bounds_are_hard(reference):
    tau = reference.plan.tau
    peak = float(np.abs(tau[:, 0]).max())
    limits = list(reference.problem.robot.torque_limits)
    limits[0] = peak - 1.0
    tight = dataclasses.replace(reference.problem.robot, torque_limits=tuple(limits))
    problems = violations(reference, reference.plan, robot=tight)
    assert_only(problems, r"tau\[right_wheel\] reaches .* beyond its bound .* by 1\.000 N m")


def test_handover_continuity_of_q_qd_and_qdd(reference):
    plan = reference.plan
    rates = (plan.qd[0].copy(), plan.qdd[0].copy())
    assert violations(reference, plan, start_rates=rates) == []
    stepped = (rates[0], rates[1] + np.array([0.0, 0.0, 0.0, 0.0, 0.5, 0.0]))
    assert_only(violations(reference, plan, start_rates=stepped),
                r"qdd\[theta5\] steps by 0\.5 at the handover")  # fmt: skip


def test_samples_that_do_not_resolve_the_motion_are_caught(reference):
    from mobman_ros.core.planner import motion_of

    plan = reference.plan
    motion = motion_of(reference.problem, np.asarray(plan.metrics["parameters"]))
    dt = plan.t[1] - plan.t[0]
    omega = np.pi / dt
    # A sin^3(omega t): zero value, rate and acceleration at every sample, not between them
    amplitude = 0.1 * np.abs(plan.qdd[:, 3]).max() / (1.5 * omega**2)

    def wiggling(times):
        q, qd, qdd = motion(times)
        x = omega * times
        s, c = np.sin(x), np.cos(x)
        q, qd, qdd = q.copy(), qd.copy(), qdd.copy()
        q[:, 3] += amplitude * s**3
        qd[:, 3] += amplitude * 3 * s**2 * c * omega
        qdd[:, 3] += amplitude * (6 * s * c**2 - 3 * s**3) * omega**2
        return q, qd, qdd

    problems = violations(reference, plan, resample=wiggling)
    assert problems and all("the samples do not resolve it" in p for p in problems), problems
    assert any(p.startswith("qdd[theta4]") for p in problems)


# ------------------------------------------------------------------ differences at a join knot


@pytest.mark.parametrize("knot", [0.5, 0.505, 0.2345])
def test_differences_taken_on_each_side_of_a_knot_are_exact_where_central_ones_are_not(knot):
    """A rate whose own second derivative steps at a knot (the joined path's jerk at the join's
    end): a central difference across the knot is off by h/4 times the step, first order;
    the one-sided differences on each side are exact for these quadratics."""
    t = np.linspace(0.0, 1.0, 201)
    left = t < knot
    value = np.where(left, t**2, knot**2 + 2 * knot * (t - knot) + 2 * (t - knot) ** 2)
    rate = np.where(left, 2 * t, 2 * knot + 4 * (t - knot))
    h = t[1] - t[0]
    central = np.gradient(value, t, edge_order=2)
    if knot in t:  # on a sample: the central difference there is off by h/4 x the step of 2
        assert np.max(np.abs(central - rate)) == pytest.approx(h / 4 * 2, rel=1e-6)
    before, after = piecewise_gradient(value, t, (knot,))
    np.testing.assert_allclose(before, rate, atol=1e-10)
    np.testing.assert_allclose(after, rate, atol=1e-10)
    k = int(np.argmin(np.abs(t - knot)))
    if abs(t[k] - knot) < 1e-12:  # a sample on the knot: backward and forward differences
        assert before[k] == pytest.approx(after[k])  # the rate is continuous there


def test_without_knots_the_differences_are_central():
    t = np.linspace(0.0, 2.0, 41)
    value = np.sin(t)[:, None] * np.array([1.0, 2.0])
    before, after = piecewise_gradient(value, t)
    np.testing.assert_array_equal(before, np.gradient(value, t, axis=0, edge_order=2))
    np.testing.assert_array_equal(after, before)
    # a knot with fewer than 3 samples on one side is not cut at
    np.testing.assert_array_equal(piecewise_gradient(value, t, (0.04,))[0], before)
