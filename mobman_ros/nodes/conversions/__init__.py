"""Every conversion between ROS messages and the core's objects (the nodes' one such home),
one module per message family; every public name is re-exported here, so callers write
``from mobman_ros.nodes import conversions as cv`` and ``cv.path_msg(...)``.

- :mod:`.stamps`: ``Time``, ``Duration``, ``Header``; a plan's stamp as text.
- :mod:`.poses`: yaw quaternions, angle wrapping, planar body twists.
- :mod:`.paths`: the end-effector path (``nav_msgs/Path`` on ``ee_path``) in and out.
- :mod:`.obstacles`: obstacle polygons (``PolygonInstanceStamped``) and Nav2's string form.
- :mod:`.plans`: a ``Plan`` out as its arm, wheel and base trajectories and planned path.
- :mod:`.trajectory_arrays`: those messages back to the checked sample arrays of a
  ``TrajectorySet`` (mobman_ros.core.trajectory_set).
- :mod:`.state`: ``odom``, ``joint_states`` and ``ee_pose``.
- :mod:`.diagnostics`: ``DiagnosticStatus`` and its ``KeyValue`` pairs.
- :mod:`.markers`: RViz markers of obstacles, plans and the robot.

Frames: positions in the planning frame (``frame_id``, default ``map``), m; angles rad; the
base twist in the platform (body) frame ``base_link``: x along the heading, y to the left.
Times: plan stamps are integer nanoseconds of the ROS clock (``stamp_ns``), so equal stamps
compare exactly; ``time_from_start`` and sample times are float seconds.

Trajectory layout (msg_docs/trajectories.md): one plan is published as an arm
``JointTrajectory`` (theta4..6), a wheel ``JointTrajectory`` (right_wheel, left_wheel) and a
base ``MultiDOFJointTrajectory`` (joint ``base``) with the same ``header.stamp``, the time
the plan starts, and the same ``time_from_start`` grid, the plan's samples. Every
``JointTrajectoryPoint`` carries positions, velocities, accelerations and effort.
"""

from __future__ import annotations

from mobman_ros.core.inverse_kinematics import wrap_angle  # the core's, re-exported
from mobman_ros.nodes.conversions.diagnostics import (
    diagnostic_array,
    diagnostic_status,
    status_outcome,
    status_values,
)
from mobman_ros.nodes.conversions.markers import (
    arm_outline,
    deleted_markers,
    footprint_outline,
    obstacle_markers,
    plan_markers,
    robot_markers,
)
from mobman_ros.nodes.conversions.obstacles import parse_polygons, polygon_msg, polygon_points
from mobman_ros.nodes.conversions.paths import path_msg, path_waypoints
from mobman_ros.nodes.conversions.plans import (
    BASE_JOINT_NAME,
    arm_trajectory_msg,
    base_trajectory_msg,
    base_twist,
    planned_path_msg,
    restamp,
    wheel_motion,
    wheel_trajectory_msg,
)
from mobman_ros.nodes.conversions.poses import (
    quaternion_yaw,
    twist_msg,
    twist_values,
    yaw_pitch_quaternion,
    yaw_quaternion,
)
from mobman_ros.nodes.conversions.stamps import (
    duration_msg,
    duration_seconds,
    header_msg,
    stamp_text,
    time_msg,
    time_ns,
)
from mobman_ros.nodes.conversions.state import (
    ee_pose_msg,
    joint_positions,
    joint_state_msg,
    odometry_msg,
    odometry_pose,
    robot_state,
)
from mobman_ros.nodes.conversions.trajectory_arrays import (
    base_trajectory_arrays,
    joint_trajectory_arrays,
    planned_path_arrays,
    whole_body_motion,
)

__all__ = [
    # stamps
    "duration_msg",
    "duration_seconds",
    "header_msg",
    "stamp_text",
    "time_msg",
    "time_ns",
    # poses
    "quaternion_yaw",
    "twist_msg",
    "twist_values",
    "wrap_angle",
    "yaw_pitch_quaternion",
    "yaw_quaternion",
    # paths and obstacles
    "parse_polygons",
    "path_msg",
    "path_waypoints",
    "polygon_msg",
    "polygon_points",
    # plans out and back
    "BASE_JOINT_NAME",
    "arm_trajectory_msg",
    "base_trajectory_arrays",
    "base_trajectory_msg",
    "base_twist",
    "joint_trajectory_arrays",
    "planned_path_arrays",
    "planned_path_msg",
    "restamp",
    "wheel_motion",
    "wheel_trajectory_msg",
    "whole_body_motion",
    # robot state
    "ee_pose_msg",
    "joint_positions",
    "joint_state_msg",
    "odometry_msg",
    "odometry_pose",
    "robot_state",
    # diagnostics
    "diagnostic_array",
    "diagnostic_status",
    "status_outcome",
    "status_values",
    # markers
    "arm_outline",
    "deleted_markers",
    "footprint_outline",
    "obstacle_markers",
    "plan_markers",
    "robot_markers",
]
