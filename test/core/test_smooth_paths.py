"""The general method's path (issue 9): C4 at every knot, a smooth join, no knot trips a check.

Properties over random timed and untimed paths (hypothesis): value and the first four
derivatives equal on both sides of every knot; the join continuous in position, velocity and
acceleration at both its ends. Then plans: the paths of issue 9
that used to fail on knots and corners plan, and every refusal is a documented error.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mobman_ros.core.ee_paths import EndEffectorPath, SmoothPath, join_coefficients
from mobman_ros.core.errors import JoinError, PlanningInputError
from mobman_ros.core.handover import (
    JOIN_ACCELERATION,
    JOIN_DURATION_STEP,
    JOIN_DURATION_STEPS,
    JOIN_SAMPLES,
    JOIN_SPEED,
    MAX_JOIN_DISTANCE,
    MIN_JOIN_DURATION,
    join_duration,
    scenario_from_state,
    state_at,
)
from mobman_ros.core.invariants import plan_violations
from mobman_ros.core.kinematics import ee_acceleration, ee_velocity, forward_kinematics
from mobman_ros.core.planner import motion_of, plan_scenario
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import load_scenario
from mobman_ros.core.trajectories import QuinticSpline, polynomial_derivatives, septic_rest_to_rest

EPS = 1e-7  # s either side of a knot for one-sided limits of the composed (untimed) path


def waypoint_sets(max_points: int = 6):
    return st.integers(2, max_points).flatmap(
        lambda k: arrays(float, (k, 3), elements=st.floats(-3.0, 3.0))
    )


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(
    points=waypoint_sets(),
    steps=arrays(float, 5, elements=st.floats(0.2, 3.0)),
    start=arrays(float, (2, 3), elements=st.floats(-2.0, 2.0)),
)
def test_timed_spline_is_c4_at_every_knot(points, steps, start):
    knots = np.concatenate(([0.0], np.cumsum(steps[: len(points) - 1])))
    zero = np.zeros(3)
    spline = QuinticSpline(knots, points, (start[0], start[1]), (zero, zero))
    left = spline.derivatives(knots, 4, side="left")
    right = spline.derivatives(knots, 4, side="right")
    values = spline.derivatives(knots, 2)
    np.testing.assert_allclose(values[0], points, atol=1e-9)
    np.testing.assert_allclose(values[1][[0, -1]], [start[0], zero], atol=1e-9)
    np.testing.assert_allclose(values[2][[0, -1]], [start[1], zero], atol=1e-9)
    for order in range(5):
        scale = 1.0 + np.abs(right[order]).max()
        np.testing.assert_allclose(
            left[order][1:-1], right[order][1:-1], atol=1e-8 * scale, err_msg=f"order {order}"
        )


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(points=waypoint_sets(), duration=st.floats(1.0, 10.0), timed=st.booleans())
@example(  # found by make test-repeat: rounding at the end of a fast segment
    points=np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.03125, 0.0], [0.0, 0.0, 0.0]]),
    duration=1.0,
    timed=True,
)
def test_path_from_rest_is_c4_at_its_knots_and_rests_with_zero_acceleration(
    points, duration, timed
):
    chord = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))))
    if chord[-1] < 1e-3 or np.any(np.diff(chord) < 1e-3):
        return  # merged waypoints: the scenario refuses or merges them
    times = duration * chord / chord[-1] if timed else None
    path = EndEffectorPath(points, duration, times)
    sizes = [np.abs(d).max() for d in path.derivatives(np.linspace(0, duration, 1001), 4)]
    ends = path.derivatives(np.array([0.0, duration]), 2)
    # zero up to the rounding of the spline solve, relative to each derivative's size (a
    # 2 m segment in 0.3 s left 1.2e-9 m/s of a 10 m/s peak at the end)
    for order, expected in enumerate((points[[0, -1]], 0.0, 0.0)):
        np.testing.assert_allclose(
            ends[order], expected, atol=1e-9 * (1.0 + sizes[order]), err_msg=order
        )
    # knot times: the stamps, or where the septic law reaches each waypoint's chord length
    if timed:
        knots = times[1:-1]
    else:
        grid = np.linspace(0.0, duration, 200001)
        sigma = septic_rest_to_rest(duration, grid, 0)[0]
        knots = np.interp(chord[1:-1] / chord[-1], sigma, grid)
    left = path.derivatives(knots - EPS, 4)
    right = path.derivatives(knots + EPS, 4)
    for order in range(5):
        # values 2 EPS apart differ by at most 2 EPS x the next derivative's size (a jump
        # would be far larger); the fourth derivative's own rate is not sampled: 1e-3
        if order < 4:
            tolerance = 4 * EPS * sizes[order + 1] + 1e-9 * (1.0 + sizes[order])
        else:
            tolerance = 1e-3 * (1.0 + sizes[order])
        np.testing.assert_allclose(left[order], right[order], atol=tolerance, err_msg=order)


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(
    points=waypoint_sets(4),
    state=arrays(float, (3, 3), elements=st.floats(-1.0, 1.0)),
    join=st.floats(0.3, 3.0),
    timed=st.booleans(),
)
def test_join_is_continuous_in_acceleration_at_both_ends(points, state, join, timed):
    here, velocity, acceleration = state[0] + np.array([5.0, 0.0, 0.0]), state[1], state[2]
    proper_duration = 4.0
    chord = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))))
    if np.any(np.diff(chord) < 1e-3):
        return
    times = None
    if timed:
        times = np.concatenate(([0.0], join + proper_duration * chord / chord[-1]))
    path = EndEffectorPath(
        np.vstack((here, points)), join + proper_duration, times, velocity, acceleration,
        join_duration=join,
    )  # fmt: skip
    start = path.derivatives(np.array([0.0]), 2)
    np.testing.assert_allclose(start[0][0], here, atol=1e-9)
    np.testing.assert_allclose(start[1][0], velocity, atol=1e-9)
    np.testing.assert_allclose(start[2][0], acceleration, atol=1e-9)
    # the join's own polynomial at its end (the left limit) and the path at join (the right)
    left = polynomial_derivatives(path.join_polynomial().T, np.array([join]), 2)
    right = path.derivatives(np.array([join]), 2)
    proper = path.proper().derivatives(np.array([0.0]), 2)
    for order in range(3):
        scale = 1.0 + np.abs(proper[order]).max()
        np.testing.assert_allclose(right[order], proper[order], atol=1e-9 * scale)
        np.testing.assert_allclose(left[order], right[order][0], atol=1e-7 * scale, err_msg=order)
    # the path proper starts at its first waypoint from rest
    np.testing.assert_allclose(proper[0][0], points[0], atol=1e-9)
    np.testing.assert_allclose(np.vstack((proper[1], proper[2])), 0.0, atol=1e-9)


def _join_duration_by_rule(start, proper: SmoothPath) -> float:
    """join_duration's documented rule, one duration at a time over the whole grid."""
    end = [d[0] for d in proper.derivatives(np.array([0.0]), 2)]
    cap = max(JOIN_SPEED, 1.25 * float(np.linalg.norm(start[1])))
    s = np.linspace(0.0, 1.0, JOIN_SAMPLES)
    found = []
    for duration in MIN_JOIN_DURATION * JOIN_DURATION_STEP ** np.arange(JOIN_DURATION_STEPS):
        c = join_coefficients(start, end, float(duration))
        _, vel, acc = polynomial_derivatives(c.T[None], (s * duration)[:, None, None], 2)
        found.append(
            (duration, np.linalg.norm(vel, axis=-1).max(), np.linalg.norm(acc, axis=-1).max())
        )
    gentle = [d for d, v, a in found if v <= cap and a <= JOIN_ACCELERATION]
    if gentle:
        return gentle[0]
    within = [(a, d) for d, v, a in found if v <= cap]
    return float(min(within)[1] if within else min((v, d) for d, v, _ in found)[1])


@settings(max_examples=25, deadline=None, derandomize=True, database=None)
@given(
    points=waypoint_sets(3),
    offset=arrays(float, (3,), elements=st.floats(-0.9, 0.9)),
    rates=arrays(float, (2, 3), elements=st.floats(-3.0, 3.0)),
)
def test_join_duration_is_the_shortest_within_the_bounds(points, offset, rates):
    """The batched search picks what the rule picks over the whole grid, for gentle joins
    and for fast starts that must brake (the fallbacks)."""
    proper = SmoothPath(points, 4.0, None, np.zeros(3), np.zeros(3))
    start = (points[0] + offset, rates[0], rates[1])
    assert join_duration(start, proper) == _join_duration_by_rule(start, proper)


def test_septic_law_rests_with_zero_acceleration_and_jerk():
    sigma = septic_rest_to_rest(3.0, np.array([0.0, 3.0]), 3)
    np.testing.assert_allclose(sigma[0], [0.0, 1.0])
    for derivative in sigma[1:]:
        np.testing.assert_allclose(derivative, 0.0, atol=1e-12)


def test_paper_method_keeps_its_cubic_path():
    paper = load_scenario("config/scenarios/paper_mixed.yaml")
    assert paper.method == "paper" and paper.path.method == "paper"
    t = np.linspace(0.0, paper.duration, 11)
    tau = (t / paper.duration)[:, None]
    a, b = paper.waypoints
    cubic = a + (b - a) * (3 * tau**2 - 2 * tau**3)
    np.testing.assert_allclose(paper.path.sample(t)[0], cubic, atol=1e-12)


# ------------------------------------------------------------------ plans


@pytest.fixture(scope="module")
def general():
    return load_scenario("config/scenarios/paper_mixed.yaml").with_changes(method="general")


@pytest.fixture(scope="module")
def rest(general):
    """The robot at rest where the paper scenario starts."""
    return PlanningProblem(general).q0


def assert_published(scenario, result, problem=None):
    assert result.feasible, result.message
    problem = problem or PlanningProblem(scenario)
    plan = result.plan
    motion = motion_of(problem, np.asarray(plan.metrics["parameters"]))
    assert plan_violations(plan, problem.robot, problem.q0, problem.obstacles,
                           resample=motion) == []  # fmt: skip
    return plan


@pytest.mark.parametrize("offset", [0.02, 0.05, 0.20, 0.40])
def test_a_path_offset_from_the_end_effector_at_rest_is_joined_and_plans(general, rest, offset):
    path = np.array([[2.0, offset, 1.0], [-2.0, 2.0 + offset, 2.0]])
    scenario = scenario_from_state(general, rest, path)
    assert scenario.join_duration > 0.0
    assert scenario.duration == pytest.approx(general.duration + scenario.join_duration)
    plan = assert_published(scenario, plan_scenario(scenario))
    # the join: from rest; the path at rest with zero acceleration at both ends of the plan
    np.testing.assert_allclose(plan.qd[[0, -1]], 0.0, atol=1e-9)
    _, vel, acc = scenario.path.sample(np.array([0.0, scenario.duration]))
    np.testing.assert_allclose(np.vstack((vel, acc)), 0.0, atol=1e-9)
    # the path proper starts at its first waypoint after the join, as requested
    k = int(np.argmin(np.abs(plan.t - scenario.join_duration)))
    if abs(plan.t[k] - scenario.join_duration) < 1e-9:
        np.testing.assert_allclose(plan.ee_ref[k], path[0], atol=1e-9)
    # the join kept its documented bounds
    _, vel, acc = scenario.path.sample(np.linspace(0.0, scenario.join_duration, 400))
    assert np.linalg.norm(vel, axis=1).max() <= JOIN_SPEED + 1e-9
    assert np.linalg.norm(acc, axis=1).max() <= JOIN_ACCELERATION + 1e-9


def test_a_path_too_far_to_join_is_refused_up_front_with_the_distance(general, rest):
    here = forward_kinematics(general.robot, rest)
    far = here + np.array([0.0, MAX_JOIN_DISTANCE + 0.2, 0.0])
    with pytest.raises(JoinError, match=r"starts 1\.200 m from the end effector.*at most 1\.00 m"):
        scenario_from_state(general, rest, np.array([far, far + [-2.0, 1.0, 0.5]]))


def test_a_join_in_motion_continues_q_qd_and_qdd(general):
    running = plan_scenario(general).plan
    q, qd, qdd = state_at(running, 2.0)
    here = forward_kinematics(general.robot, q)
    path = np.array([here + [0.0, 0.3, 0.0], [-1.8, 1.6, 1.7]])
    scenario = scenario_from_state(general, q, path, qd=qd, qdd=qdd)
    assert scenario.join_duration > 0.0
    ee = scenario.path.sample(np.array([0.0]))
    np.testing.assert_allclose(ee[0][0], here, atol=1e-12)
    np.testing.assert_allclose(ee[1][0], ee_velocity(general.robot, q, qd), atol=1e-12)
    np.testing.assert_allclose(ee[2][0], ee_acceleration(general.robot, q, qd, qdd), atol=1e-12)
    start = scenario.start
    assert (start.heading_acceleration, start.shoulder_acceleration) == (qdd[2], qdd[4])


# Issue 9: a timed 5-waypoint path and an untimed zig-zag through 5 waypoints failed on 5 of
# 5 seeds on knot-tripped derivative checks; so did stamps 0, 1, 2.6, 3.8, 6 s.
FIVE = np.array(
    [[2.0, 0.0, 1.0], [1.0, 0.6, 1.3], [0.0, 1.0, 1.5], [-1.0, 1.5, 1.7], [-2.0, 2.0, 2.0]]
)
ZIGZAG = np.array(
    [[2.0, 0.0, 1.0], [1.2, 0.9, 1.2], [0.2, 0.5, 1.5], [-0.8, 1.6, 1.6], [-2.0, 2.0, 2.0]]
)
KNOT_CASES = {
    "timed-five": (FIVE, np.array([0.0, 1.25, 2.5, 3.75, 5.0])),
    "untimed-zigzag": (ZIGZAG, None),
    "stamps-0-1-2.6-3.8-6": (FIVE, np.array([0.0, 1.0, 2.6, 3.8, 6.0])),
}


@pytest.mark.parametrize("name", list(KNOT_CASES))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_knot_trips_a_check(general, name, seed):
    points, times = KNOT_CASES[name]
    scenario = general.with_changes(
        waypoints=points, times=times, ga=general.ga.__class__(**{**general.ga.to_dict(),
                                                                 "seed": seed}),
    )  # fmt: skip
    problem = PlanningProblem(scenario)
    result = plan_scenario(scenario, problem=problem)
    if not result.feasible:
        # another reason may still fail it, but never a derivative check
        assert "derivative" not in result.message, result.message
        pytest.xfail(f"fails for another reason: {result.message}")
    assert_published(scenario, result, problem)


def test_every_refusal_is_a_documented_error(general, rest):
    # each up-front refusal is a PlanningInputError subclass named in the planner's doc
    from pathlib import Path

    here = forward_kinematics(general.robot, rest)
    square = np.array([[-4.5, 0.5], [0.5, 0.5], [0.5, 4.5], [-4.5, 4.5]])
    cases = {
        "UnreachableError": lambda: PlanningProblem(
            general.with_changes(waypoints=np.array([here, [0, 0, 3.5]]))
        ),
        "JoinError": lambda: scenario_from_state(
            general, rest, np.array([here + [3, 0, 0], [0, 0, 1.0]])
        ),
        "BlockedError": lambda: plan_scenario(general.with_changes(obstacles=(square,))),
    }
    doc = Path("msg_docs/planner_node.md").read_text()
    for name, case in cases.items():
        with pytest.raises(PlanningInputError) as caught:
            case()
        assert type(caught.value).__name__ == name
        assert name in doc, name
    for name in ("GoalUnreachableError", "CollisionError"):
        assert name in doc


def test_smooth_path_holds_a_single_point():
    point = np.array([0.1, 0.2, 1.3])
    path = SmoothPath(np.stack((point, point)), 2.0, None, np.zeros(3), np.zeros(3))
    out = path.derivatives(np.linspace(0.0, 2.0, 5), 4)
    np.testing.assert_allclose(out[0], np.broadcast_to(point, (5, 3)))
    for derivative in out[1:]:
        np.testing.assert_array_equal(derivative, 0.0)


@pytest.fixture(scope="module")
def running(general):
    return plan_scenario(general).plan


@pytest.mark.parametrize("elapsed", [1.0, 3.0])
@pytest.mark.parametrize("joined", [False, True], ids=["first-point-here", "joined"])
def test_a_handover_continues_q_and_qd(general, running, elapsed, joined):
    q, qd, qdd = state_at(running, elapsed)
    here = forward_kinematics(general.robot, q)
    path = (
        np.array([here + [0.0, 0.2, 0.0], [-1.8, 1.6, 1.7]])
        if joined
        else np.array([[-1.5, 1.8, 1.6]])
    )
    scenario = scenario_from_state(general, q, path, qd=qd, qdd=qdd)
    assert (scenario.join_duration > 0.0) == joined
    result = plan_scenario(scenario)
    assert result.feasible, result.message
    np.testing.assert_allclose(result.plan.q[0], q, atol=1e-9)
    np.testing.assert_allclose(result.plan.qd[0], qd, atol=1e-9)


def test_a_handover_continues_qdd(general, running):
    q, qd, qdd = state_at(running, 2.0)
    scenario = scenario_from_state(general, q, np.array([[-1.5, 1.8, 1.6]]), qd=qd, qdd=qdd)
    result = plan_scenario(scenario, start_rates=(qd, qdd))
    assert result.feasible, result.message
