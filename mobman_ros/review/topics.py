"""The topics the recorder records (names without namespace) and what each one missing from
a bag costs the review (printed by ``mobman-review``, one line each)."""

from __future__ import annotations

TOPIC_EE_PATH = "/ee_path"
TOPIC_OBSTACLES = "/obstacles"
TOPIC_ODOM = "/odom"
TOPIC_JOINT_STATES = "/joint_states"
TOPIC_EE_POSE = "/ee_pose"
TOPIC_ARM = "/arm_trajectory"
TOPIC_WHEEL = "/wheel_trajectory"
TOPIC_BASE = "/base_trajectory"
TOPIC_PLANNED_PATH = "/planned_path"
TOPIC_MARKERS = "/markers"
TOPIC_DIAGNOSTICS = "/diagnostics"

MISSING_EFFECTS: dict[str, str] = {
    TOPIC_EE_PATH: "scene.png without the requested end-effector paths",
    TOPIC_OBSTACLES: "obstacles only from /markers (none if that is missing too)",
    TOPIC_ODOM: "no executed platform path (scene.png, joints.png x/y/heading), no slip "
    "from odometry; tracking error only with /ee_pose",
    TOPIC_JOINT_STATES: "no executed joint angles (joints.png), torques (torques.png) or "
    "manipulability (manipulability.png); tracking error only with /ee_pose",
    TOPIC_EE_POSE: "tracking error from forward kinematics of /odom + /joint_states instead",
    TOPIC_ARM: "no planned arm: no plan figures from samples, no tracking error, no planned "
    "curves in joints.png, torques.png, manipulability.png",
    TOPIC_WHEEL: "no planned wheel torques: no torque from samples, torques.png arm only",
    TOPIC_BASE: "planned platform from /planned_path (linear), no slip asked by the plan "
    "unless it is there",
    TOPIC_PLANNED_PATH: "platform reference from /base_trajectory only",
    TOPIC_MARKERS: "obstacles only from /obstacles",
    TOPIC_DIAGNOSTICS: "no planner figures (request, planning time, generations, plan cost, "
    "outcome), no cost-vs-generation figures, no robot-reported tracking figures",
}
EXPECTED_TOPICS = tuple(MISSING_EFFECTS)
