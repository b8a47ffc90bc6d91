"""Message <-> core conversions, without a ROS graph (mobman_ros.nodes.conversions)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from mobman_ros.core.errors import MessageError, PolygonError
from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.plan import Plan
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES, RobotParams
from mobman_ros.core.scenario import load_scenario
from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol.levels import Level

STAMP = 1_700_000_123_456_789_012
PAPER_LINE = np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]])


@pytest.fixture(scope="module")
def paper(config_dir):
    scenario = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")
    return scenario, plan_scenario(scenario).plan


def constant_twist_plan(v: float, w: float, duration: float = 1.0, samples: int = 11) -> Plan:
    """A platform driving an arc at forward speed v and yaw rate w, arm still."""
    t = np.linspace(0.0, duration, samples)
    heading = 0.3 + w * t
    q = np.zeros((samples, 6))
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    q[:, 2], qd[:, 2] = heading, w
    qd[:, 0], qd[:, 1] = v * np.cos(heading), v * np.sin(heading)
    qdd[:, 0], qdd[:, 1] = -v * w * np.sin(heading), v * w * np.cos(heading)
    return Plan(
        t, q, qd, qdd, np.zeros((samples, 5)), np.zeros((samples, 3)), np.zeros(samples), {}
    )


# -- time ---------------------------------------------------------------------------------


def test_stamps_round_trip_exactly_and_print_as_sec_nanosec():
    assert cv.time_ns(cv.time_msg(STAMP)) == STAMP
    assert cv.stamp_text(STAMP) == "1700000123.456789012"
    assert cv.duration_seconds(cv.duration_msg(2.35)) == pytest.approx(2.35, abs=1e-9)


def test_yaw_quaternion_round_trip_and_wrap():
    for yaw in (0.0, 1.0, -2.5, 3.1):
        assert cv.quaternion_yaw(cv.yaw_quaternion(yaw)) == pytest.approx(yaw, abs=1e-12)
    assert cv.quaternion_yaw(cv.yaw_quaternion(2 * math.pi + 0.5)) == pytest.approx(0.5)
    assert cv.wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


# -- ee path --------------------------------------------------------------------------------


def test_untimed_path_gives_waypoints_and_no_times():
    points, times = cv.path_waypoints(cv.path_msg(PAPER_LINE, "map", STAMP), "map")
    np.testing.assert_array_equal(points, PAPER_LINE)
    assert times is None


def test_strictly_increasing_pose_stamps_give_the_timing_from_the_first():
    line = np.array([[2.0, 0.0, 1.0], [0.0, 1.0, 1.5], [-2.0, 2.0, 2.0]])
    msg = cv.path_msg(line, "map", STAMP, times=np.array([0.0, 1.5, 4.0]))
    points, times = cv.path_waypoints(msg, "map")
    np.testing.assert_array_equal(points, line)
    np.testing.assert_allclose(times, [0.0, 1.5, 4.0], atol=1e-9)
    msg.poses[2].header.stamp = msg.poses[1].header.stamp  # not strictly increasing
    assert cv.path_waypoints(msg, "map")[1] is None


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (lambda m: setattr(m.header, "frame_id", "odom"), "frame 'odom'; expected the planning"),
        (lambda m: m.poses.clear(), "no poses"),
        (lambda m: setattr(m.poses[1].pose.position, "y", math.nan), "pose 1 has a non-finite"),
    ],
)
def test_bad_paths_raise_scenario_errors_that_say_why(edit, expected):
    msg = cv.path_msg(PAPER_LINE, "map")
    edit(msg)
    with pytest.raises(MessageError, match=expected):
        cv.path_waypoints(msg, "map")


# -- obstacles ------------------------------------------------------------------------------


def test_polygon_message_round_trip_and_removal_by_short_polygon():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    obstacle_id, points = cv.polygon_points(cv.polygon_msg(square, 7, "map"), "map")
    assert obstacle_id == 7
    np.testing.assert_allclose(points, square)
    assert cv.polygon_points(cv.polygon_msg(square[:2], 7, "map"), "map") == (7, None)
    assert cv.polygon_points(cv.polygon_msg(np.zeros((0, 2)), 3, "map"), "map") == (3, None)


def test_degenerate_polygons_and_wrong_frames_are_refused_naming_the_id():
    bow_tie = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(PolygonError, match="id 4"):
        cv.polygon_points(cv.polygon_msg(bow_tie, 4, "map"), "map")
    collinear = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    with pytest.raises(PolygonError, match="id 5.*collinear"):
        cv.polygon_points(cv.polygon_msg(collinear, 5, "map"), "map")
    with pytest.raises(PolygonError, match="id 6 is in frame 'odom'"):
        cv.polygon_points(cv.polygon_msg(bow_tie, 6, "odom"), "map")


def test_nav2_polygon_strings_parse_to_validated_polygons():
    text = "[[[0.5, 0.5], [0.5, -0.5], [-0.5, -0.5], [-0.5, 0.5]], [[3, 3], [4, 3], [4, 4]]]"
    polygons = cv.parse_polygons(text)
    assert len(polygons) == 2
    assert polygons[1].shape == (3, 2)
    assert {tuple(p) for p in polygons[0]} == {(0.5, 0.5), (0.5, -0.5), (-0.5, -0.5), (-0.5, 0.5)}
    assert cv.parse_polygons("") == () and cv.parse_polygons("[]") == ()


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("[[[0, 0], [1, 0], [1, 1]]", "not a list of polygons"),
        ("[[0, 0], [1, 0], [1, 1]]", r"static_obstacles\[0\] must be a list of \[x, y\]"),
        ("[[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [2, 2]]]", r"static_obstacles\[1\]"),
        ('"a string"', "must be a list of polygons"),
    ],
)
def test_malformed_polygon_strings_raise_polygon_errors(text, expected):
    with pytest.raises(PolygonError, match=expected):
        cv.parse_polygons(text)


# -- wheels ---------------------------------------------------------------------------------


def test_wheel_rates_match_hand_values_for_an_arc():
    robot = RobotParams()  # r = 0.05 m, track 1 m
    plan = constant_twist_plan(v=1.0, w=0.5)
    angles, rates, accelerations = cv.wheel_motion(plan, robot, start_angles=(1.0, -2.0))
    # w_r = (v + w track / 2) / r = (1 + 0.25) / 0.05, w_l = (1 - 0.25) / 0.05
    np.testing.assert_allclose(rates, np.tile([25.0, 15.0], (11, 1)), atol=1e-12)
    np.testing.assert_allclose(accelerations, 0.0, atol=1e-12)
    np.testing.assert_allclose(angles[-1], [1.0 + 25.0, -2.0 + 15.0], atol=1e-12)


def test_wheels_reproduce_the_plans_twist_and_integrate_consistently(paper):
    scenario, plan = paper
    robot = scenario.robot
    angles, rates, accelerations = cv.wheel_motion(plan, robot)
    twist, rate = cv.base_twist(plan)
    r, track = robot.wheel_radius, robot.track
    np.testing.assert_allclose(r * (rates[:, 0] + rates[:, 1]) / 2, twist[:, 0], atol=1e-12)
    np.testing.assert_allclose(r * (rates[:, 0] - rates[:, 1]) / track, plan.qd[:, 2], atol=1e-12)
    assert np.max(np.abs(twist[:, 1])) < 1e-9  # a valid plan does not slip
    # accelerations and angles agree with numerical derivatives of rates and angles
    scale = np.max(np.abs(accelerations)) + 1e-3
    numeric = np.gradient(rates, plan.t, axis=0, edge_order=2)
    assert np.max(np.abs(numeric - accelerations)[1:-1]) < 0.02 * scale
    np.testing.assert_allclose(
        np.gradient(angles, plan.t, axis=0, edge_order=2)[1:-1],
        rates[1:-1],
        atol=0.01 * np.max(np.abs(rates)),
    )
    # total rolled distance equals the path length of P along the heading
    distance = r * (angles[-1, 0] + angles[-1, 1]) / 2
    assert distance == pytest.approx(np.trapezoid(twist[:, 0], plan.t), rel=1e-3)
    assert rate[:, 2] == pytest.approx(plan.qdd[:, 2])


# -- trajectories ---------------------------------------------------------------------------


def test_plan_to_trajectories_and_back(paper):
    scenario, plan = paper
    arm_msg = cv.arm_trajectory_msg(plan, STAMP, "map")
    wheel_msg = cv.wheel_trajectory_msg(plan, scenario.robot, STAMP, "map", (0.5, 0.25))
    base_msg = cv.base_trajectory_msg(plan, STAMP, "map")
    for msg in (arm_msg, wheel_msg, base_msg):
        assert cv.time_ns(msg.header.stamp) == STAMP and len(msg.points) == plan.t.size
    for msg, joints in ((arm_msg, 3), (wheel_msg, 2)):  # every array filled (shared notes §8)
        for point in msg.points:
            sizes = {len(point.positions), len(point.velocities), len(point.accelerations)}
            assert sizes | {len(point.effort)} == {joints}
    arm = cv.joint_trajectory_arrays(arm_msg, ARM_JOINT_NAMES)
    wheels = cv.joint_trajectory_arrays(wheel_msg, WHEEL_JOINT_NAMES)
    base = cv.base_trajectory_arrays(base_msg)
    np.testing.assert_allclose(arm.t, plan.t, atol=1e-9)
    np.testing.assert_array_equal(arm.positions, plan.q[:, 3:])
    np.testing.assert_array_equal(arm.effort, plan.tau[:, 2:])
    np.testing.assert_array_equal(wheels.effort, plan.tau[:, :2])
    np.testing.assert_allclose(wheels.positions[0], [0.5, 0.25])
    q, qd, qdd = cv.whole_body_motion(base, arm)
    np.testing.assert_allclose(q, plan.q, atol=1e-12)
    np.testing.assert_allclose(qd, plan.qd, atol=1e-12)
    np.testing.assert_allclose(qdd, plan.qdd, atol=1e-12)
    path = cv.planned_path_msg(plan, STAMP, "map")
    assert cv.time_ns(path.poses[-1].header.stamp) - STAMP == round(plan.duration * 1e9)
    assert path.poses[7].pose.position.x == plan.q[7, 0]


def test_the_planned_path_comes_back_as_the_platform_samples(paper):
    _, plan = paper
    path = cv.planned_path_arrays(cv.planned_path_msg(plan, STAMP, "map"))
    np.testing.assert_allclose(path.t, plan.t, atol=1e-9)
    np.testing.assert_allclose(path.pose, plan.q[:, :3], atol=1e-12)
    short = cv.planned_path_msg(plan, STAMP, "map")
    short.poses = short.poses[:1]
    with pytest.raises(MessageError, match="2\\+ poses"):
        cv.planned_path_arrays(short)
    backwards = cv.planned_path_msg(plan, STAMP, "map")
    backwards.poses = backwards.poses[::-1]
    with pytest.raises(MessageError, match="increasing stamps"):
        cv.planned_path_arrays(backwards)


def test_joint_order_in_the_message_does_not_matter(paper):
    _, plan = paper
    msg = cv.arm_trajectory_msg(plan, STAMP, "map")
    msg.joint_names = ["theta6", "theta4", "theta5"]
    for point in msg.points:
        point.positions = [point.positions[2], point.positions[0], point.positions[1]]
    arm = cv.joint_trajectory_arrays(msg, ARM_JOINT_NAMES)
    np.testing.assert_array_equal(arm.positions, plan.q[:, 3:])


def _two_point_trajectory(names=ARM_JOINT_NAMES, times=(0.0, 1.0), value=0.0, velocities=True):
    msg = JointTrajectory(joint_names=list(names))
    for t in times:
        n = len(names)
        msg.points.append(
            JointTrajectoryPoint(
                positions=[value] * n,
                velocities=[0.0] * n if velocities else [],
                accelerations=[0.0] * n,
                time_from_start=cv.duration_msg(t),
            )
        )
    return msg


@pytest.mark.parametrize(
    ("msg", "expected"),
    [
        (_two_point_trajectory(names=("theta4", "theta5", "elbow")), "has joints"),
        (_two_point_trajectory(times=(0.0, 0.0)), "increase strictly"),
        (_two_point_trajectory(times=(1.0, 0.5)), "increase strictly"),
        (_two_point_trajectory(value=math.inf), "non-finite positions"),
        (_two_point_trajectory(velocities=False), "3 velocities"),
        (JointTrajectory(joint_names=list(ARM_JOINT_NAMES)), "no points"),
    ],
)
def test_bad_trajectories_are_refused(msg, expected):
    with pytest.raises(MessageError, match=expected):
        cv.joint_trajectory_arrays(msg, ARM_JOINT_NAMES)


def test_published_messages_decode_with_rosbags(paper):
    """All arrays filled, so rosbags decodes what rclpy serialises (shared notes §8)."""
    from rosbags.typesys import Stores, get_typestore

    scenario, plan = paper
    store = get_typestore(Stores.ROS2_JAZZY)
    for msg, name in (
        (cv.arm_trajectory_msg(plan, STAMP, "map"), "trajectory_msgs/msg/JointTrajectory"),
        (
            cv.wheel_trajectory_msg(plan, scenario.robot, STAMP, "map"),
            "trajectory_msgs/msg/JointTrajectory",
        ),
        (cv.base_trajectory_msg(plan, STAMP, "map"), "trajectory_msgs/msg/MultiDOFJointTrajectory"),
        (cv.joint_state_msg(STAMP, ["a"], [1.0], [2.0], [3.0]), "sensor_msgs/msg/JointState"),
    ):
        decoded = store.deserialize_cdr(serialize_message(msg), name)
        assert decoded.header.stamp.sec == STAMP // 10**9


# -- robot state ----------------------------------------------------------------------------


def test_robot_state_from_odometry_and_joint_states():
    odom = cv.odometry_msg(STAMP, "map", "base_link", [3.0, -0.5, 2.6779], [0.4, 0.1])
    assert odom.twist.twist.linear.x == 0.4 and odom.twist.twist.angular.z == 0.1
    joints = cv.joint_state_msg(
        STAMP,
        ["left_wheel", "theta6", "theta4", "right_wheel", "theta5"],
        [2.0, -1.7, 0.1, 1.0, 0.86],
        [0.0] * 5,
        [0.0] * 5,
    )
    q, wheels = cv.robot_state(odom, joints)
    np.testing.assert_allclose(q, [3.0, -0.5, 2.6779, 0.1, 0.86, -1.7], atol=1e-12)
    np.testing.assert_array_equal(wheels, [1.0, 2.0])
    with pytest.raises(MessageError, match="theta5"):
        cv.robot_state(Odometry(), JointState(name=["theta4", "theta6"], position=[0.0, 0.0]))


def test_ee_pose_is_forward_kinematics_with_x_along_the_forearm():
    robot = RobotParams()
    q = np.array([1.0, 2.0, 0.4, 0.3, 0.7, -1.2])
    pose = cv.ee_pose_msg(robot, q, STAMP, "map").pose
    ee = forward_kinematics(robot, q)
    np.testing.assert_allclose([pose.position.x, pose.position.y, pose.position.z], ee)
    o = pose.orientation
    x_axis = np.array(
        [1 - 2 * (o.y**2 + o.z**2), 2 * (o.x * o.y + o.w * o.z), 2 * (o.x * o.z - o.w * o.y)]
    )
    elbow = cv.arm_outline(robot, q)[2]
    np.testing.assert_allclose(x_axis, (ee - elbow) / robot.forearm_length, atol=1e-12)


# -- diagnostics and markers ----------------------------------------------------------------


def test_diagnostic_values_are_text():
    status = cv.diagnostic_status("x: y", Level.ERROR, "bad", {"a": 1.23456789, "b": 3, "c": "s"})
    assert status.level == status.ERROR
    assert cv.status_values(status) == {"a": "1.23457", "b": "3", "c": "s"}


def test_markers_outline_footprints_obstacles_and_arm(paper):
    scenario, plan = paper
    robot = scenario.robot
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    (obstacle,) = cv.obstacle_markers({"id 1": square}, "map", STAMP)
    assert len(obstacle.points) == 4 and obstacle.points[0] == obstacle.points[-1]
    markers = cv.plan_markers(plan, robot, "map", STAMP)
    assert len({(m.ns, m.id) for m in markers}) == len(markers)
    ee_path = next(m for m in markers if m.ns == "plan_ee_path")
    assert len(ee_path.points) == plan.t.size
    assert ee_path.points[0].x == pytest.approx(2.0, abs=1e-6)
    footprint, arm = cv.robot_markers(robot, plan.q[0], "map", STAMP)
    side = np.hypot(
        footprint.points[1].x - footprint.points[0].x, footprint.points[1].y - footprint.points[0].y
    )
    assert side == pytest.approx(robot.platform_width)
    assert arm.points[-1].z == pytest.approx(1.0, abs=1e-6)
    deleted = cv.deleted_markers({("plan_arm", 0), ("gone", 3)}, markers, "map", STAMP)
    assert [(m.ns, m.id, m.action) for m in deleted] == [("gone", 3, 2)]


def test_restamping_moves_the_path_poses_with_the_plan(paper):
    scenario, plan = paper
    path = cv.planned_path_msg(plan, 0, "map")
    arm = cv.arm_trajectory_msg(plan, 0, "map")
    for msg in (path, arm):
        cv.restamp(msg, STAMP)
        assert cv.time_ns(msg.header.stamp) == STAMP
    expected = cv.planned_path_msg(plan, STAMP, "map")
    assert [p.header.stamp for p in path.poses] == [p.header.stamp for p in expected.poses]
