"""The fake robot refuses every malformed trajectory and does not move.

One fake robot process (config/fake_robot.yaml: at rest at the paper start). The test
process publishes plans made from the core's paper plan (which starts exactly at the
robot's state) with one defect each, every one with its own stamp half a second ahead:

- refused on arrival (one ERROR ``refused plan <stamp>`` each): wrong or duplicated joint
  names, no points, a repeated, decreasing or negative ``time_from_start``, a NaN or
  infinite position, velocity or effort, a point with fewer positions than joints, missing
  accelerations — in the arm or in the wheel trajectory;
- refused when it falls due (one ERROR each): an arm start 0.2 rad from the robot's, a base
  reference 1 m from the robot (start_tolerance is 0.05), a plan already over;
- never executed and not an error: an arm trajectory without its wheel partner, a wheel
  trajectory without its arm partner (a plan is the pair with one stamp).

Throughout, every ``joint_states`` and ``odom`` message equals the first one (no motion).
Last, a well-formed plan is executed and the robot moves: the check can see motion.
The stress version sends 300 random defects.
"""

from __future__ import annotations

import copy
import math
import random
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.scenario import load_scenario
from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol import names as sn
from support.probe import LATCHED_IN

ROBOT = sn.FAKE_ROBOT_NODE
NS = 1_000_000_000
LEAD_NS = NS // 2  # plans are stamped this far ahead
RATE_HZ = 20.0

ON_ARRIVAL = (
    "arm_names", "wheel_names", "duplicate_names", "no_points", "repeated_time",
    "decreasing_time", "negative_time", "nan_position", "inf_velocity", "nan_effort",
    "short_point", "no_accelerations",
)  # fmt: skip
WHEN_DUE = ("arm_far", "base_far", "over")
NOT_A_PLAN = ("arm_alone", "wheels_alone")
KINDS = ON_ARRIVAL + WHEN_DUE + NOT_A_PLAN


def corrupt(kind: str, arm: JointTrajectory, wheels: JointTrajectory, rng: random.Random):
    """Apply defect ``kind`` to copies of a good plan's arm and wheel trajectories; returns
    (arm or None, wheels or None, base offset in m or None)."""
    arm, wheels = copy.deepcopy(arm), copy.deepcopy(wheels)
    target = rng.choice([arm, wheels])
    k = rng.randrange(1, len(arm.points) - 1)
    point = target.points[k]
    if kind == "arm_names":
        arm.joint_names = rng.choice([["shoulder", "theta5", "theta6"], ["theta4", "theta5"]])
    elif kind == "wheel_names":
        wheels.joint_names = ["left_wheel", "right_caster"]
    elif kind == "duplicate_names":
        arm.joint_names = ["theta4", "theta4", "theta6"]
    elif kind == "no_points":
        target.points = []
    elif kind == "repeated_time":
        point.time_from_start = target.points[k - 1].time_from_start
    elif kind == "decreasing_time":
        target.points = target.points[::-1]
    elif kind == "negative_time":
        target.points[0].time_from_start = Duration(sec=-1, nanosec=0)
    elif kind == "nan_position":
        point.positions[rng.randrange(len(point.positions))] = math.nan
    elif kind == "inf_velocity":
        point.velocities[rng.randrange(len(point.velocities))] = rng.choice([-math.inf, math.inf])
    elif kind == "nan_effort":
        point.effort[rng.randrange(len(point.effort))] = math.nan
    elif kind == "short_point":
        point.positions = list(point.positions)[:-1]
    elif kind == "no_accelerations":
        for p in target.points:
            p.accelerations = []
    elif kind == "arm_far":
        for p in arm.points:
            p.positions = [v + 0.2 for v in p.positions]
    elif kind == "base_far":
        return arm, wheels, 1.0
    elif kind == "arm_alone":
        return arm, None, None
    elif kind == "wheels_alone":
        return None, wheels, None
    return arm, wheels, None


def statuses(probe) -> list[DiagnosticStatus]:
    return [s for d in probe.messages("/diagnostics") for s in d.status if sn.is_robot(s.name)]


def run_refusals(kinds, seed, start_node, probe_for, figures, config_dir, name) -> None:
    figure = figures(name)
    robot = start_node(
        "mobman_ros.nodes.fake_robot_node", ["--params-file", str(config_dir / "fake_robot.yaml")]
    )
    probe = probe_for(robot)
    probe.subscribe("/diagnostics", DiagnosticArray)
    probe.subscribe("joint_states", JointState)
    probe.subscribe("odom", Odometry)
    arm_pub = probe.publisher("arm_trajectory", JointTrajectory, LATCHED_IN)
    wheel_pub = probe.publisher("wheel_trajectory", JointTrajectory, LATCHED_IN)
    base_pub = probe.publisher("base_trajectory", MultiDOFJointTrajectory, LATCHED_IN)
    assert probe.wait_for(lambda: probe.messages("odom"), 20.0), "no odom from the robot"
    scenario = load_scenario(config_dir / "scenarios" / "paper_mixed.yaml")
    plan = plan_scenario(scenario).plan
    rng = random.Random(seed)

    expected_errors: dict[str, str] = {}  # plan name -> kind
    silent: dict[str, str] = {}
    stamp = time.time_ns() + LEAD_NS
    for kind in kinds:
        stamp = max(stamp + 1000, time.time_ns() + LEAD_NS)
        at = stamp - 20 * NS if kind == "over" else stamp
        good_arm = cv.arm_trajectory_msg(plan, at, "map")
        good_wheels = cv.wheel_trajectory_msg(plan, scenario.robot, at, "map")
        arm, wheels, base_offset = corrupt(kind, good_arm, good_wheels, rng)
        if base_offset is not None:
            base = cv.base_trajectory_msg(plan, at, "map")
            for p in base.points:
                p.transforms[0].translation.x += base_offset
            base_pub.publish(base)
            time.sleep(0.05)  # the reference is there before the plan
        for pub, msg in ((arm_pub, arm), (wheel_pub, wheels)):
            if msg is not None:
                pub.publish(msg)
        (silent if kind in NOT_A_PLAN else expected_errors)[cv.stamp_text(at)] = kind
        time.sleep(1.0 / RATE_HZ)

    def refusals():
        return [s for s in statuses(probe) if s.level == DiagnosticStatus.ERROR]

    probe.wait_for(lambda: len(refusals()) >= len(expected_errors), 20.0)
    time.sleep(LEAD_NS / NS + 0.5)  # the last queued plan falls due; a late error shows up
    errors = refusals()
    named = {n: [s for s in errors if n in s.message] for n in [*expected_errors, *silent]}
    executing = [s for s in statuses(probe) if cv.status_values(s).get("state") == "executing"]
    joints = [np.array(m.position) for m in probe.messages("joint_states")]
    poses = [cv.odometry_pose(m) for m in probe.messages("odom")]
    joint_motion = max(float(np.max(np.abs(j - joints[0]))) for j in joints)
    pose_motion = max(float(np.max(np.abs(p - poses[0]))) for p in poses)

    # the positive control: a good plan runs and the robot moves
    control = time.time_ns() + LEAD_NS
    arm_pub.publish(cv.arm_trajectory_msg(plan, control, "map"))
    wheel_pub.publish(cv.wheel_trajectory_msg(plan, scenario.robot, control, "map"))
    started = probe.wait_for(
        lambda: [
            s for s in statuses(probe)
            if cv.status_values(s).get("state") == "executing"
            and cv.stamp_text(control) in s.message
        ],
        10.0,
    )  # fmt: skip
    time.sleep(1.0)
    moved = float(np.max(np.abs(cv.odometry_pose(probe.messages("odom")[-1]) - poses[0])))

    figure.update(
        trajectories_tried=len(kinds),
        must_refuse=len(expected_errors),
        refused_error_diagnostics=sum(len(v) for k, v in named.items() if k in expected_errors),
        not_plans=len(silent),
        errors_for_not_plans=sum(len(named[k]) for k in silent),
        by_kind={k: kinds.count(k) for k in KINDS},
        executed_while_refusing=len(executing),
        joint_state_max_change=joint_motion,
        odom_max_change=pose_motion,
        joint_state_messages=len(joints),
        control_plan_moved_m=moved,
        crashes=0 if robot.alive() else 1,
    )
    assert robot.alive(), robot.output()[-3000:]
    missing = {k: v for k, v in expected_errors.items() if len(named[k]) != 1}
    assert not missing, f"not exactly one ERROR for {missing}"
    assert all(not named[k] for k in silent)
    assert len(errors) == len(expected_errors)
    assert not executing
    assert len(joints) > 20 and joint_motion == 0.0 and pose_motion == 0.0
    assert started and moved > 1e-3  # the same check sees a robot that moves


@pytest.mark.integration
def test_the_fake_robot_refuses_each_malformed_trajectory_without_moving(
    start_node, probe_for, figures, config_dir
):
    run_refusals(list(KINDS), 3, start_node, probe_for, figures, config_dir, "fake_robot_fast")


@pytest.mark.stress
def test_the_fake_robot_refuses_300_random_malformed_trajectories_without_moving(
    start_node, probe_for, figures, config_dir
):
    kinds = random.Random(5).choices(KINDS, k=300)
    run_refusals(kinds, 5, start_node, probe_for, figures, config_dir, "fake_robot")
