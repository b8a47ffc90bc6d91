"""The stop plan: the running plan re-timed along its own path down to rest."""

from __future__ import annotations

import numpy as np
import pytest

from mobman_ros.core.dynamics import actuator_torques
from mobman_ros.core.handover import state_at
from mobman_ros.core.invariants import lateral_speed
from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import load_scenario
from mobman_ros.core.stopping import hold_plan, stop_plan, stop_time_law
from mobman_ros.core.trajectories import interpolate_quintic


@pytest.fixture(scope="module")
def paper(config_dir):
    scenario = load_scenario(config_dir / "scenarios" / "paper_obstacle.yaml")
    result = plan_scenario(scenario)
    assert result.plan is not None
    return scenario, result.plan


def test_time_law_starts_at_full_rate_and_ends_at_rest():
    d = 0.4
    tau = np.linspace(0.0, d, 4001)
    advance, rate, accel = stop_time_law(d, tau)
    assert advance[0] == 0.0 and rate[0] == 1.0 and accel[0] == 0.0
    assert rate[-1] == pytest.approx(0.0, abs=1e-12) and accel[-1] == pytest.approx(0.0, abs=1e-12)
    assert advance[-1] == pytest.approx(d / 2)
    # rate and accel are the derivatives of advance
    np.testing.assert_allclose(np.gradient(advance, tau), rate, atol=1e-6)
    np.testing.assert_allclose(np.gradient(rate, tau)[1:-1], accel[1:-1], atol=1e-4)
    assert np.all(np.diff(advance) >= 0.0)


@pytest.mark.parametrize("t0", [0.3, 1.0, 2.2, 3.1, 4.6])
def test_stop_plan_is_continuous_at_rest_within_bounds_and_on_the_path(paper, t0):
    scenario, plan = paper
    robot = scenario.robot
    stop = stop_plan(plan, robot, t0, scenario.output_dt, torque_fraction=0.9)
    s = stop.plan
    # continuous with the running plan at t0: q, qd, qdd
    q0, qd0, qdd0 = state_at(plan, t0)
    np.testing.assert_allclose(s.q[0], q0, atol=1e-12)
    np.testing.assert_allclose(s.qd[0], qd0, atol=1e-12)
    np.testing.assert_allclose(s.qdd[0], qdd0, atol=1e-12)
    # at rest at the end
    assert np.all(s.qd[-1] == 0.0) and np.all(s.qdd[-1] == 0.0)
    assert stop.duration == pytest.approx(s.t[-1])
    np.testing.assert_allclose(stop.rest_pose, s.q[-1])
    # bounds: joints, and the torques (inverse dynamics of every sample) within 90 %
    limits = robot.arm_joint_limits
    assert np.all((s.q[:, 3:] >= limits[:, 0]) & (s.q[:, 3:] <= limits[:, 1]))
    tau = actuator_torques(robot, s.q, s.qd, s.qdd)
    np.testing.assert_allclose(s.tau, tau, atol=1e-9)
    assert np.all(np.abs(tau) <= 0.9 * np.asarray(robot.torque_limits) + 1e-9)
    # on the path: FK(q) is the running plan's end effector at s(t) (the true motion of the
    # plan's parameters, sampled by the problem at those times), within the 1 mm invariant
    advance, _, _ = stop_time_law(stop.duration, s.t)
    path_time = t0 + advance if stop.retimed else np.minimum(t0 + s.t, plan.duration)
    problem = PlanningProblem(scenario)
    before = plan.t[plan.t < path_time[0]]  # the problem steps the platform from t = 0
    truth = problem.sample(np.asarray(plan.metrics["parameters"]), np.r_[before, path_time])
    ee_truth = forward_kinematics(robot, truth.q[before.size :])
    assert np.max(np.linalg.norm(forward_kinematics(robot, s.q) - ee_truth, axis=1)) < 1e-3
    assert np.max(np.linalg.norm(s.ee_ref - ee_truth, axis=1)) < 1e-3
    # nonholonomic: the lateral speed is the running plan's, scaled by sdot <= 1
    peak = np.max(np.hypot(plan.qd[:, 0], plan.qd[:, 1]))
    assert np.max(np.abs(lateral_speed(s.q, s.qd))) <= 1e-3 * peak
    # qd and qdd are the time derivatives of the sampled motion (quintic interpolant)
    fine = np.linspace(0.0, s.t[-1], 2001)
    q, qd, qdd = interpolate_quintic(s.t, s.q, s.qd, s.qdd, fine)
    np.testing.assert_allclose(np.gradient(q, fine, axis=0)[1:-1], qd[1:-1], atol=2e-3)


def test_stop_is_much_shorter_than_the_rest_of_the_plan(paper):
    scenario, plan = paper
    stop = stop_plan(plan, scenario.robot, 2.5, scenario.output_dt)
    assert stop.retimed
    assert stop.duration < 1.0
    assert stop.path_time_at_rest == pytest.approx(2.5 + stop.duration / 2)
    speed = np.hypot(*state_at(plan, 2.5)[1][:2])
    assert speed > 0.5  # it was really moving


def test_a_stuck_torque_bound_falls_back_to_the_rest_of_the_plan(paper):
    scenario, plan = paper
    # a torque fraction below what the running plan itself uses: no re-timing fits
    stop = stop_plan(plan, scenario.robot, 1.0, scenario.output_dt, torque_fraction=0.05)
    assert not stop.retimed
    assert stop.path_time_at_rest == plan.duration
    np.testing.assert_allclose(stop.rest_pose, plan.q[-1], atol=1e-9)
    np.testing.assert_allclose(stop.plan.q[0], state_at(plan, 1.0)[0], atol=1e-12)


def test_hold_plan_is_at_rest(paper):
    scenario, plan = paper
    hold = hold_plan(scenario.robot, plan.q[0], 0.05)
    assert np.all(hold.qd == 0.0) and np.all(hold.q == plan.q[0])
    rest = np.zeros(6)
    np.testing.assert_allclose(hold.tau[0], actuator_torques(scenario.robot, plan.q[0], rest, rest))
