"""A plan's trajectory messages back to checked sample arrays, the parts of a
:class:`~mobman_ros.core.trajectory_set.TrajectorySet` (what the fake robot executes and the
review reads; the inverse of :mod:`mobman_ros.nodes.conversions.plans`).

Times ``t`` are float seconds from the message's stamp (integer ns); poses in the planning
frame (m, rad). The base trajectory's body-frame twists (m/s, rad/s) become world-frame
rates and accelerations here, once. Decoded bag messages (the review's) convert the same.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from nav_msgs.msg import Path
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from mobman_ros.core.errors import MessageError
from mobman_ros.core.trajectory_set import NS, JointSamples, MotionSamples, PathSamples
from mobman_ros.nodes.conversions.plans import BASE_JOINT_NAME
from mobman_ros.nodes.conversions.poses import quaternion_yaw, twist_values
from mobman_ros.nodes.conversions.stamps import duration_seconds, time_ns


def joint_trajectory_arrays(
    msg: JointTrajectory, joint_names: Sequence[str], label: str = "trajectory"
) -> JointSamples:
    """Samples of a trajectory for exactly ``joint_names`` (any order in the message):
    t (S,) s; positions, velocities, accelerations, effort (S, D) in ``joint_names`` order.

    Raises MessageError for other joint names, no points, time_from_start not strictly
    increasing, missing positions, velocities or accelerations (effort may be empty: zeros),
    or non-finite values.
    """
    names = list(msg.joint_names)
    if sorted(names) != sorted(joint_names) or len(set(names)) != len(names):
        raise MessageError(f"{label} has joints {names}; expected {list(joint_names)}")
    if not msg.points:
        raise MessageError(f"{label} has no points")
    order = [names.index(n) for n in joint_names]
    t = np.array([duration_seconds(p.time_from_start) for p in msg.points])
    if t[0] < 0 or np.any(np.diff(t) <= 0):
        raise MessageError(f"{label} time_from_start must start >= 0 and increase strictly")
    columns = []
    for field in ("positions", "velocities", "accelerations", "effort"):
        rows = [list(getattr(p, field)) for p in msg.points]
        if field == "effort" and all(len(r) == 0 for r in rows):
            rows = [[0.0] * len(names) for _ in rows]
        lengths = {len(r) for r in rows}
        if lengths != {len(names)}:
            raise MessageError(
                f"{label} points must each have {len(names)} {field}; got lengths {sorted(lengths)}"
            )
        array = np.array(rows, dtype=float)[:, order]
        if not np.all(np.isfinite(array)):
            raise MessageError(f"{label} has non-finite {field}")
        columns.append(array)
    return JointSamples(t, *columns, tuple(joint_names))


def base_trajectory_arrays(
    msg: MultiDOFJointTrajectory, label: str = "base_trajectory"
) -> MotionSamples:
    """World-frame platform samples of the base trajectory: t (S,) s; ``[x, y, heading]``
    positions (S, 3) (heading unwrapped), rates and accelerations (S, 3) from the body-frame
    twists ``[v, lateral, yaw rate]`` and their rates. Raises MessageError for another joint
    than ``base``, no points, non-increasing times, missing velocities/accelerations or
    non-finite values."""
    if list(msg.joint_names) != [BASE_JOINT_NAME]:
        raise MessageError(
            f"{label} has joints {list(msg.joint_names)}; expected ['{BASE_JOINT_NAME}']"
        )
    if not msg.points:
        raise MessageError(f"{label} has no points")
    if any(
        len(p.transforms) != 1 or len(p.velocities) != 1 or len(p.accelerations) != 1
        for p in msg.points
    ):
        raise MessageError(
            f"{label} points must each have one transform, one velocity and one acceleration"
        )
    t = np.array([duration_seconds(p.time_from_start) for p in msg.points])
    if t[0] < 0 or np.any(np.diff(t) <= 0):
        raise MessageError(f"{label} time_from_start must start >= 0 and increase strictly")
    pose = np.array(
        [
            [
                p.transforms[0].translation.x,
                p.transforms[0].translation.y,
                quaternion_yaw(p.transforms[0].rotation),
            ]
            for p in msg.points
        ]
    )
    twist = np.array([twist_values(p.velocities[0]) for p in msg.points])
    rate = np.array([twist_values(p.accelerations[0]) for p in msg.points])
    if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(twist)) and np.all(np.isfinite(rate))):
        raise MessageError(f"{label} has non-finite values")
    pose[:, 2] = np.unwrap(pose[:, 2])
    return MotionSamples(t, pose, *_world_rates(pose[:, 2], twist, rate))


def _world_rates(
    heading: np.ndarray, twist: np.ndarray, twist_rate: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World-frame ``[x, y, heading]`` rates and accelerations (S, 3) of body-frame twists
    and twist rates (S, 3) ``[v, lateral, yaw rate]`` at headings (S,)."""
    c, s = np.cos(heading), np.sin(heading)
    (v, lat, w), (vd, latd, wd) = twist.T, twist_rate.T
    rates = np.stack((v * c - lat * s, v * s + lat * c, w), axis=-1)
    accelerations = np.stack(
        (
            vd * c - v * w * s - latd * s - lat * w * c,
            vd * s + v * w * c + latd * c - lat * w * s,
            wd,
        ),
        axis=-1,
    )
    return rates, accelerations


def planned_path_arrays(msg: Path) -> PathSamples:
    """The planned path's poses ``[x, y, heading]`` (P, 3) (heading unwrapped) at t (P,) s
    from the header stamp; MessageError unless there are 2+ poses, their stamps increase
    and they are finite."""
    stamp = time_ns(msg.header.stamp)
    t = np.array([(time_ns(p.header.stamp) - stamp) / NS for p in msg.poses])
    pose = np.array(
        [
            [p.pose.position.x, p.pose.position.y, quaternion_yaw(p.pose.orientation)]
            for p in msg.poses
        ]
    ).reshape(-1, 3)
    if t.size < 2 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(pose)):
        raise MessageError(
            "planned_path needs 2+ poses with increasing stamps and finite positions"
        )
    pose[:, 2] = np.unwrap(pose[:, 2])
    return PathSamples(t, pose)


def whole_body_motion(
    base: MotionSamples, arm: JointSamples
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q, qd, qdd`` (S, 6) of a plan from its base and arm trajectories (same time grid)."""
    if base.t.shape != arm.t.shape or np.max(np.abs(base.t - arm.t)) > 1e-9:
        raise MessageError("base and arm trajectories must share their time_from_start grid")
    return (
        np.hstack((base.positions, arm.positions)),
        np.hstack((base.velocities, arm.velocities)),
        np.hstack((base.accelerations, arm.accelerations)),
    )
