"""planner_node and fake_robot_node as two processes: plan from the robot, execute, hand over.

The planner plans from the state the fake robot reports; the fake robot executes the plans
on their stamps. The second test sends a path while the robot executes the first one's
successor and checks the handover: the new plan starts at the state the running plan has at
the new stamp (positions and velocities), and joint_states/odom show no jump.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from trajectory_msgs.msg import JointTrajectory

from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES, RobotParams
from mobman_ros.core.scenario import load_scenario
from mobman_ros.core.trajectories import interpolate_quintic
from mobman_ros.nodes import conversions as cv
from mobman_ros.nodes.qos import LATCHED

pytestmark = pytest.mark.integration

PAPER_LINE = np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]])
NS = 1_000_000_000


@pytest.fixture(scope="module")
def graph(planner_and_robot):
    graph = planner_and_robot()
    yield graph
    graph.close()


def plan_now(graph, points) -> tuple[dict, dict]:
    """Publish a path; the planner's outcome values and the plan's four parts."""
    mark = graph.mark()
    graph.path_pub.publish(cv.path_msg(np.asarray(points, float), "map"))
    status = graph.plan_outcome(mark)
    assert status.level == DiagnosticStatus.OK, status.message
    values = cv.status_values(status)
    return values, graph.wait_plan(values["plan"])


def motion(parts) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """t (S,) and q, qd, qdd (S, 6) of a received plan."""
    arm = cv.joint_trajectory_arrays(parts["arm_trajectory"], ARM_JOINT_NAMES)
    q, qd, qdd = cv.whole_body_motion(cv.base_trajectory_arrays(parts["base_trajectory"]), arm)
    return arm.t, q, qd, qdd


def test_the_paper_path_is_planned_from_the_robot_and_executed(graph, config_dir):
    values, parts = plan_now(graph, PAPER_LINE)
    assert values["start"] == "robot state"
    assert len({cv.time_ns(m.header.stamp) for m in parts.values()}) == 1
    paper = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")
    # config/planner.yaml: the paper's mixed scenario, general method, automatic goals
    node_template = paper.with_changes(method="general", goal_heading=None, goal_shoulder=None)
    expected = plan_scenario(node_template).plan
    t, q, qd, _ = motion(parts)
    # the robot's reported state is the paper start up to float rounding in the messages
    np.testing.assert_allclose(t, expected.t, atol=1e-9)
    np.testing.assert_allclose(q, expected.q, atol=1e-6)
    np.testing.assert_allclose(qd, expected.qd, atol=1e-6)
    wheels = cv.joint_trajectory_arrays(parts["wheel_trajectory"], WHEEL_JOINT_NAMES)
    np.testing.assert_allclose(wheels.effort, expected.tau[:, :2], atol=1e-4)
    # the status prints 6 significant digits (1e-5 relative at 10,000 N^2 m^2 s)
    assert float(values["total_torque"]) == pytest.approx(expected.metrics["total_torque"], 1e-5)

    done = cv.status_values(graph.robot_event("done", values["plan"]))
    assert float(done["ee_error_max_m"]) < 0.01
    assert float(done["slip_max_m_s"]) < 1e-3
    # 50 Hz over 5 s is 250; a loaded machine may drop ticks: at least 20 Hz throughout
    assert int(done["tracking_samples"]) > 100


def test_a_path_during_execution_hands_over_without_a_jump(graph):
    first, first_parts = plan_now(graph, [[2.0, 0.0, 1.0]])  # back to the start
    assert first["start"] == "robot state"
    graph.robot_event("executing", first["plan"])
    first_stamp = cv.time_ns(first_parts["arm_trajectory"].header.stamp)
    time.sleep(max(0.0, (first_stamp + NS - time.time_ns()) / NS))
    second, second_parts = plan_now(graph, [[0.5, 0.5, 1.2]])
    assert second["start"] == "handover"
    second_stamp = cv.time_ns(second_parts["arm_trajectory"].header.stamp)
    elapsed = (second_stamp - first_stamp) / NS
    # t_h = request + handover_delay (1 s), or twice that after a retry when planning was slow
    assert 1.0 < elapsed < float(first["duration_s"]) - 0.5

    # the new plan starts at the running plan's state at its stamp, in motion
    t, q, qd, qdd = motion(first_parts)
    at_handover = [a[0] for a in interpolate_quintic(t, q, qd, qdd, np.array([elapsed]))]
    _, q2, qd2, qdd2 = motion(second_parts)
    # headings agree modulo 2 pi: each plan's heading is read from its quaternions, unwrapped
    # from its own first sample, and the running plan may have turned through +-pi by then
    turn = q2[0, 2] - at_handover[0][2]
    assert abs(turn - 2 * np.pi * round(turn / (2 * np.pi))) < 1e-6, (q2[0], at_handover[0])
    np.testing.assert_allclose(np.delete(q2[0], 2), np.delete(at_handover[0], 2), atol=1e-6)
    # velocities agree to the accuracy of interpolating the running plan between its samples
    np.testing.assert_allclose(qd2[0], at_handover[1], atol=1e-3)
    assert np.linalg.norm(qd2[0, :2]) > 0.1  # really in motion at the handover

    preempted = graph.robot_event("preempted", first["plan"])
    assert second["plan"] in preempted.message
    done = cv.status_values(graph.robot_event("done", second["plan"]))
    assert float(done["ee_error_max_m"]) < 0.01 and float(done["slip_max_m_s"]) < 1e-3
    reached = forward_kinematics(RobotParams(), q2[-1])
    np.testing.assert_allclose(reached, [0.5, 0.5, 1.2], atol=1e-6)

    # executed motion: each report follows from the previous one's position and velocity
    peak = np.max(np.abs(np.vstack((qdd, qdd2))), axis=0)
    wheel_peak = np.max(
        np.abs(
            np.vstack(
                [
                    cv.joint_trajectory_arrays(
                        p["wheel_trajectory"], WHEEL_JOINT_NAMES
                    ).accelerations
                    for p in (first_parts, second_parts)
                ]
            )
        ),
        axis=0,
    )
    window = (first_stamp, second_stamp + int(2.0 * NS))
    joints = [m for m in graph.probe.messages("joint_states") if in_window(m, window)]
    odom = [m for m in graph.probe.messages("odom") if in_window(m, window)]
    assert len(joints) > 100 and len(odom) > 100
    assert any(abs(cv.time_ns(m.header.stamp) - second_stamp) < NS // 20 for m in joints)
    joint_peak = np.concatenate((peak[3:], wheel_peak))
    check_continuity([(stamp_s(m), *joint_state(m)) for m in joints], joint_peak)
    check_continuity([(stamp_s(m), *odom_state(m)) for m in odom], peak[:3], angles=(2,))

    # and it starts where the robot really was: its last reports before the handover,
    # carried forward by their velocities, agree with the plan's first point
    # (to 2 mm or 2 mrad, plus what the acceleration adds over the gap since that report: a
    # loaded machine drops ticks)
    pose, rates, odom_gap = state_before(odom, second_stamp, odom_state)
    arm, arm_rates, joints_gap = state_before(joints, second_stamp, joint_state)
    pose_error = pose - q2[0, :3]
    pose_error[2] -= 2 * np.pi * round(pose_error[2] / (2 * np.pi))
    assert np.all(np.abs(pose_error) <= 2e-3 + 0.5 * peak[:3] * odom_gap**2), pose_error
    assert np.all(np.abs(arm[:3] - q2[0, 3:]) <= 2e-3 + 0.5 * peak[3:] * joints_gap**2)
    gaps = np.r_[np.full(3, odom_gap), np.full(3, joints_gap)]
    rate_error = np.abs(np.r_[rates, arm_rates[:3]] - qd2[0])
    assert np.all(rate_error <= 0.1 + peak * gaps), (rate_error, gaps)  # 0.1: one tick of change


def state_before(messages, stamp_ns, state):
    """The last report at or before ``stamp_ns`` carried forward to it by its velocity:
    position, velocity and the gap [s] it was carried over."""
    before = [m for m in messages if cv.time_ns(m.header.stamp) <= stamp_ns][-1]
    position, velocity = state(before)
    gap = (stamp_ns - cv.time_ns(before.header.stamp)) / NS
    return position + velocity * gap, velocity, gap


def joint_state(msg) -> tuple[np.ndarray, np.ndarray]:
    return np.array(msg.position), np.array(msg.velocity)


def test_the_robot_refuses_bad_trajectories_and_keeps_its_state(graph, config_dir):
    scenario = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")
    plan = plan_scenario(scenario).plan
    arm_pub = graph.probe.publisher("arm_trajectory", JointTrajectory, LATCHED)
    wheel_pub = graph.probe.publisher("wheel_trajectory", JointTrajectory, LATCHED)
    graph.robot_state_is("idle", graph.mark())  # at rest, whatever ran before
    before = graph.probe.messages("odom")[-1]

    def send(stamp, arm, wheels):
        mark = graph.mark()
        arm_pub.publish(arm)
        wheel_pub.publish(wheels)
        return mark

    def wheels(stamp):
        return cv.wheel_trajectory_msg(plan, scenario.robot, stamp, "map")

    stamp = time.time_ns() + NS // 2
    arm = cv.arm_trajectory_msg(plan, stamp, "map")
    arm.joint_names = ["shoulder", "theta5", "theta6"]
    mark = send(stamp, arm, wheels(stamp))
    graph.robot_event("refused", cv.stamp_text(stamp), mark)

    stamp += 1000
    arm = cv.arm_trajectory_msg(plan, stamp, "map")
    arm.points[3].time_from_start = arm.points[2].time_from_start
    mark = send(stamp, arm, wheels(stamp))
    status = graph.robot_event("refused", cv.stamp_text(stamp), mark)
    assert "increase strictly" in status.message

    stamp += 1000  # a good plan, but it starts at the paper start, far from the robot
    mark = send(stamp, cv.arm_trajectory_msg(plan, stamp, "map"), wheels(stamp))
    status = graph.robot_event("refused", cv.stamp_text(stamp), mark)
    assert "start_tolerance" in status.message
    heard = len(graph.probe.messages("odom"))  # then 10 more ticks (0.2 s at 50 Hz) of odom
    assert graph.probe.wait_for(lambda: len(graph.probe.messages("odom")) >= heard + 10, 30.0)
    after = graph.probe.messages("odom")[-1]
    np.testing.assert_allclose(cv.odometry_pose(after), cv.odometry_pose(before), atol=1e-12)
    assert all(
        s.level == DiagnosticStatus.ERROR for s in graph.statuses(mark) if "refused" in s.message
    )


def check_continuity(samples, peak_acceleration, angles=()) -> None:
    """|p_k - (p_k-1 + v_k-1 dt)| <= peak_acceleration dt^2 (+ 0.2 mm): a position jump of a
    centimetre, or a velocity jump, breaks it. ``angles``: indices compared modulo 2 pi."""
    for (t0, p0, v0), (t1, p1, _) in zip(samples, samples[1:], strict=False):
        dt = t1 - t0
        error = p1 - (p0 + v0 * dt)
        error[list(angles)] = cv.wrap_angle(error[list(angles)])
        error = np.abs(error)
        bound = peak_acceleration * dt * dt + 2e-4
        assert np.all(error <= bound), (t1, error, bound)


def in_window(msg, window) -> bool:
    return window[0] <= cv.time_ns(msg.header.stamp) <= window[1]


def stamp_s(msg) -> float:
    return cv.time_ns(msg.header.stamp) / NS


def odom_state(msg) -> tuple[np.ndarray, np.ndarray]:
    x, y, heading = cv.odometry_pose(msg)
    v, w = msg.twist.twist.linear.x, msg.twist.twist.angular.z
    return np.array([x, y, heading]), np.array([v * np.cos(heading), v * np.sin(heading), w])
