"""A plan's trajectory messages back to checked arrays (what the fake robot and the review
execute and read; the inverse of :mod:`mobman_ros.nodes.conversions.plans`).

Times ``t`` are float seconds from the message's stamp (``stamp_ns``, integer ns); poses in
the planning frame (m, rad), twists in the body frame (m/s, rad/s).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from mobman_ros.core.errors import MessageError
from mobman_ros.nodes.conversions.plans import BASE_JOINT_NAME
from mobman_ros.nodes.conversions.poses import quaternion_yaw, twist_values
from mobman_ros.nodes.conversions.stamps import duration_seconds, time_ns


@dataclass
class JointTrajectoryArrays:
    """A checked ``JointTrajectory``: t (S,) [s from the stamp]; positions, velocities,
    accelerations, effort (S, D) in the order of ``joint_names``."""

    stamp_ns: int
    joint_names: tuple[str, ...]
    t: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    effort: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1])


def joint_trajectory_arrays(
    msg: JointTrajectory, joint_names: Sequence[str], label: str = "trajectory"
) -> JointTrajectoryArrays:
    """Arrays of a trajectory for exactly ``joint_names`` (any order in the message).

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
    return JointTrajectoryArrays(time_ns(msg.header.stamp), tuple(joint_names), t, *columns)


@dataclass
class BaseTrajectoryArrays:
    """A checked base ``MultiDOFJointTrajectory``: t (S,); pose (S, 3) ``[x, y, heading]``
    (heading unwrapped along the trajectory); twist and twist_rate (S, 3) ``[v, lateral,
    yaw rate]`` in the body frame and their time derivatives."""

    stamp_ns: int
    t: np.ndarray
    pose: np.ndarray
    twist: np.ndarray
    twist_rate: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def world_motion(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``[x, y, heading]`` positions, rates and accelerations (S, 3) in the world frame."""
        c, s = np.cos(self.pose[:, 2]), np.sin(self.pose[:, 2])
        (v, lat, w), (vd, latd, wd) = self.twist.T, self.twist_rate.T
        rates = np.stack((v * c - lat * s, v * s + lat * c, w), axis=-1)
        accelerations = np.stack(
            (
                vd * c - v * w * s - latd * s - lat * w * c,
                vd * s + v * w * c + latd * c - lat * w * s,
                wd,
            ),
            axis=-1,
        )
        return self.pose.copy(), rates, accelerations


def base_trajectory_arrays(
    msg: MultiDOFJointTrajectory, label: str = "base_trajectory"
) -> BaseTrajectoryArrays:
    """Arrays of the base trajectory; raises MessageError for another joint than ``base``,
    no points, non-increasing times, missing velocities/accelerations or non-finite values."""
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
    return BaseTrajectoryArrays(time_ns(msg.header.stamp), t, pose, twist, rate)


def whole_body_motion(
    base: BaseTrajectoryArrays, arm: JointTrajectoryArrays
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q, qd, qdd`` (S, 6) of a plan from its base and arm trajectories (same time grid)."""
    if base.t.shape != arm.t.shape or np.max(np.abs(base.t - arm.t)) > 1e-9:
        raise MessageError("base and arm trajectories must share their time_from_start grid")
    pose, rates, accelerations = base.world_motion()
    return (
        np.hstack((pose, arm.positions)),
        np.hstack((rates, arm.velocities)),
        np.hstack((accelerations, arm.accelerations)),
    )
