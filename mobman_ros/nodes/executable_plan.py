"""A plan as the fake robot executes it: the arm and wheel trajectories of one stamp, the base
reference (base_trajectory, else planned_path), its start (stamp plus the late-delivery
shift) and its reference at a time into it (mobman_ros/nodes/execution.py runs it)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mobman_ros.core.errors import MessageError
from mobman_ros.core.trajectories import interpolate_quintic
from mobman_ros.nodes.conversions import (
    BaseTrajectoryArrays,
    JointTrajectoryArrays,
    stamp_text,
)

NS = 1_000_000_000
REST_RATE = 1e-9  # rad/s: a first point with every rate at most this is a start from rest


@dataclass
class PathReference:
    """Platform poses (S, 3) ``[x, y, heading]`` at times t (S,) s from the plan's stamp,
    from a planned_path (linear interpolation)."""

    t: np.ndarray
    pose: np.ndarray


@dataclass
class ExecutablePlan:
    """Checked arm and wheel trajectories of one stamp, plus the tracking reference."""

    stamp_ns: int
    arm: JointTrajectoryArrays
    wheels: JointTrajectoryArrays
    base: BaseTrajectoryArrays | None = None
    path: PathReference | None = None
    shift_ns: int = 0  # how far behind its stamps the robot runs it (late delivery), ns
    stop: bool = False  # a stop plan (the planner announced its stamp on stop_plans)

    @property
    def duration(self) -> float:
        return max(self.arm.duration, self.wheels.duration)

    @property
    def start_ns(self) -> int:
        """When the robot starts it: its stamp, plus the shift of a late delivery."""
        return self.stamp_ns + self.shift_ns

    @property
    def end_ns(self) -> int:
        return self.start_ns + int(self.duration * NS)

    @property
    def from_rest(self) -> bool:
        """Whether it starts at rest: every arm and wheel rate of its first point is zero."""
        rates = np.concatenate((self.arm.velocities[0], self.wheels.velocities[0]))
        return bool(np.all(np.abs(rates) <= REST_RATE))

    @property
    def name(self) -> str:
        return stamp_text(self.stamp_ns)

    def arm_at(self, elapsed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Arm positions, rates (3,) and efforts (3,) at ``elapsed`` s."""
        a = self.arm
        pos, vel, _ = interpolate_quintic(
            a.t, a.positions, a.velocities, a.accelerations, np.array([elapsed])
        )
        effort = np.array([np.interp(elapsed, a.t, a.effort[:, j]) for j in range(3)])
        return pos[0], vel[0], effort

    def wheels_at(self, elapsed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Wheel angles and rates (M, 2) at times (M,) and the efforts (2,) at the last."""
        w = self.wheels
        angles, rates, _ = interpolate_quintic(
            w.t, w.positions, w.velocities, w.accelerations, elapsed
        )
        last = float(np.clip(elapsed[-1], w.t[0], w.t[-1]))
        effort = np.array([np.interp(last, w.t, w.effort[:, j]) for j in range(2)])
        return angles, rates, effort

    @cached_property
    def _base_motion(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        assert self.base is not None
        return self.base.world_motion()

    def attach_base(self, base: BaseTrajectoryArrays) -> None:
        """Add the base trajectory (the tracking reference) after the plan was made."""
        self.base = base
        self.__dict__.pop("_base_motion", None)

    def base_at(self, elapsed: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Reference platform pose (3,) and its world rates (3,), or None without one."""
        if self.base is not None:
            pose, rates, accelerations = self._base_motion
            p, v, _ = interpolate_quintic(
                self.base.t, pose, rates, accelerations, np.array([elapsed])
            )
            return p[0], v[0]
        if self.path is not None and self.path.t.size >= 2:
            t, pose = self.path.t, self.path.pose
            e = float(np.clip(elapsed, t[0], t[-1]))
            p = np.array([np.interp(e, t, pose[:, j]) for j in range(3)])
            k = int(np.clip(np.searchsorted(t, e) - 1, 0, t.size - 2))
            return p, (pose[k + 1] - pose[k]) / (t[k + 1] - t[k])
        return None

    def reference_q(self, elapsed: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Reference ``q`` (6,) and base world rates (3,) at ``elapsed``, or None."""
        base = self.base_at(elapsed)
        if base is None:
            return None
        arm, _, _ = self.arm_at(elapsed)
        return np.concatenate((base[0], arm)), base[1]


def check_pairing(arm: JointTrajectoryArrays, wheels: JointTrajectoryArrays) -> None:
    """Arm and wheel trajectories of one plan must share the stamp; MessageError if not."""
    if arm.stamp_ns != wheels.stamp_ns:
        raise MessageError(
            f"arm stamp {stamp_text(arm.stamp_ns)} and wheel stamp "
            f"{stamp_text(wheels.stamp_ns)} differ"
        )
