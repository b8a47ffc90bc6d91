"""One published plan as sample arrays, and its reference at any time: the planner's record
of what it published, the fake robot's executable plan and the review's recorded plan are
all a :class:`TrajectorySet` (msg_docs/trajectories.md).

A set is the arm and wheel joint samples of one stamp, and the platform's: the base
trajectory as world-frame ``[x, y, heading]`` positions, rates and accelerations, else the
planned path (poses only). Between samples the reference is the quintic of eqs 29-39 on
each interval (:func:`~mobman_ros.core.trajectories.interpolate_quintic`: position,
velocity and acceleration match the samples at both ends), except the planned path, which
is linear (its rate is the slope of the segment), and the efforts, which are linear. Times
``elapsed`` are float s from the set's start, clamped to the samples; ``time_ns`` are
integer ns of the ROS clock.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mobman_ros.core.plan import Plan
from mobman_ros.core.robot import ARM_JOINT_NAMES, WHEEL_JOINT_NAMES
from mobman_ros.core.trajectories import Profile, interpolate_quintic

NS = 1_000_000_000


@dataclass
class MotionSamples:
    """Samples of D coordinates: t (S,) s, strictly increasing; positions, velocities and
    accelerations (S, D) in the coordinates' units (m or rad) per s^0, s^-1, s^-2."""

    t: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray

    @property
    def duration(self) -> float:
        """Last sample time, s."""
        return float(self.t[-1])

    def at(self, elapsed: np.ndarray) -> Profile:
        """Positions, velocities and accelerations (M, D) at times (M,) s by the quintic."""
        return interpolate_quintic(
            self.t, self.positions, self.velocities, self.accelerations, elapsed
        )


@dataclass
class JointSamples(MotionSamples):
    """Joint samples with their efforts (S, D) [N m], columns in ``joint_names`` order."""

    effort: np.ndarray
    joint_names: tuple[str, ...] = ()

    def effort_at(self, elapsed: float) -> np.ndarray:
        """Efforts (D,) at ``elapsed`` s, linear between samples, clamped to the samples."""
        e = float(np.clip(elapsed, self.t[0], self.t[-1]))
        return np.array([np.interp(e, self.t, self.effort[:, j]) for j in range(self.width)])

    @property
    def width(self) -> int:
        return int(self.positions.shape[1])


@dataclass
class PathSamples:
    """The planned path: poses (P, 3) ``[x, y, heading]`` (heading unwrapped) at times t
    (P,) s, P >= 2, linear between them."""

    t: np.ndarray
    pose: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def at(self, elapsed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Poses and their rates (M, 3) at times (M,) s: linear, the rate the slope of the
        segment (of the first at a sample time; the end segment's outside the path)."""
        t, pose = self.t, self.pose
        e = np.clip(np.asarray(elapsed, float), t[0], t[-1])
        p = np.stack([np.interp(e, t, pose[:, j]) for j in range(3)], axis=-1)
        k = np.clip(np.searchsorted(t, e) - 1, 0, t.size - 2)
        return p, (pose[k + 1] - pose[k]) / (t[k + 1] - t[k])[:, None]


@dataclass
class TrajectorySet:
    """The sample arrays of one plan stamped ``stamp_ns`` (ns); each part None when absent.

    arm (theta4..6) and wheels (right, left): joint samples; base: world-frame platform
    samples ``[x, y, heading]`` (the base trajectory); path: the planned path, the platform
    reference when there is no base. Subclasses say when the set starts (:attr:`start_ns`).
    """

    stamp_ns: int
    arm: JointSamples | None = None
    wheels: JointSamples | None = None
    base: MotionSamples | None = None
    path: PathSamples | None = None

    @classmethod
    def from_plan(
        cls,
        stamp_ns: int,
        plan: Plan,
        wheel_angles: np.ndarray,
        wheel_rates: np.ndarray,
        wheel_accelerations: np.ndarray,
    ) -> TrajectorySet:
        """The set of a core plan published at ``stamp_ns`` with its wheel motion (S, 2) on
        the plan's samples: what its trajectory messages carry (their platform twists not
        turned to the body frame and back)."""
        t, q, qd, qdd = plan.t, plan.q, plan.qd, plan.qdd
        return cls(
            stamp_ns,
            arm=JointSamples(t, q[:, 3:], qd[:, 3:], qdd[:, 3:], plan.tau[:, 2:], ARM_JOINT_NAMES),
            wheels=JointSamples(
                t,
                wheel_angles,
                wheel_rates,
                wheel_accelerations,
                plan.tau[:, :2],
                WHEEL_JOINT_NAMES,
            ),
            base=MotionSamples(t, q[:, :3], qd[:, :3], qdd[:, :3]),
        )

    # -- when ----------------------------------------------------------------------------
    @property
    def duration(self) -> float:
        """Last sample time of the parts executed (arm, wheels), s; without either the
        platform's (base, else path); 0 without any part."""
        executed = [p.duration for p in (self.arm, self.wheels) if p is not None]
        if executed:
            return max(executed)
        platform = self.base if self.base is not None else self.path
        return platform.duration if platform is not None else 0.0

    @property
    def start_ns(self) -> int:
        """When it starts, ns: its stamp."""
        return self.stamp_ns

    @property
    def end_ns(self) -> int:
        """When it ends, ns: its start plus its duration (to the nearest ns)."""
        return self.start_ns + int(round(self.duration * NS))

    def elapsed(self, time_ns: int | np.ndarray) -> float | np.ndarray:
        """Plan-relative time(s), s, of ROS time(s) ``time_ns`` (integer ns, or an array)."""
        return (time_ns - self.start_ns) / NS

    # -- the reference -------------------------------------------------------------------
    def reference_at(self, elapsed: float | np.ndarray) -> Reference:
        """The reference at ``elapsed`` s from the start ((M,), or a scalar as M = 1)."""
        e = np.atleast_1d(np.asarray(elapsed, float))
        arm = (None,) * 3 if self.arm is None else self.arm.at(e)
        wheels = (None,) * 3 if self.wheels is None else self.wheels.at(e)
        platform = self._platform_at(e) or (None,) * 3
        return Reference(e, *arm, *wheels[:2], *platform)

    def reference_at_ns(self, time_ns: int | np.ndarray) -> Reference:
        """The reference at ROS time(s) ``time_ns`` (ns)."""
        return self.reference_at(self.elapsed(time_ns))

    def platform(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Planned platform samples: t (S,) s and ``[x, y, heading]`` (S, 3), from the base,
        else the path; None without either."""
        if self.base is not None:
            return self.base.t, self.base.positions
        if self.path is not None:
            return self.path.t, self.path.pose
        return None

    def _platform_at(self, elapsed: np.ndarray) -> tuple | None:
        """Platform poses, world rates and accelerations (M, 3) (None from a path), or None."""
        if self.base is not None:
            return self.base.at(elapsed)
        if self.path is not None and self.path.t.size >= 2:
            return (*self.path.at(elapsed), None)
        return None

    # -- the parts one at a time (what the fake robot steps by) ---------------------------
    def arm_at(self, elapsed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Arm positions, rates (3,) and efforts (3,) at ``elapsed`` s."""
        assert self.arm is not None
        pos, vel, _ = self.arm.at(np.array([elapsed]))
        return pos[0], vel[0], self.arm.effort_at(elapsed)

    def wheels_at(self, elapsed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Wheel angles and rates (M, 2) at times (M,) s and the efforts (2,) at the last."""
        assert self.wheels is not None
        angles, rates, _ = self.wheels.at(elapsed)
        return angles, rates, self.wheels.effort_at(float(elapsed[-1]))

    def platform_at(self, elapsed: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Reference platform pose (3,) and its world rates (3,) at ``elapsed``, or None."""
        platform = self._platform_at(np.array([elapsed]))
        return None if platform is None else (platform[0][0], platform[1][0])


@dataclass(frozen=True)
class Reference:
    """What a plan asks for at the times ``elapsed`` (M,) s (see the module docstring); each
    part None when its trajectory set lacks it.

    arm, arm_rates, arm_accelerations: ``theta4..6`` (M, 3) [rad, rad/s, rad/s^2];
    wheel_angles, wheel_rates: ``[right, left]`` (M, 2) [rad, rad/s]; platform,
    platform_rates, platform_accelerations: world-frame ``[x, y, heading]`` (M, 3) [m, rad
    and their rates] (no accelerations from a planned path).
    """

    elapsed: np.ndarray
    arm: np.ndarray | None
    arm_rates: np.ndarray | None
    arm_accelerations: np.ndarray | None
    wheel_angles: np.ndarray | None
    wheel_rates: np.ndarray | None
    platform: np.ndarray | None
    platform_rates: np.ndarray | None
    platform_accelerations: np.ndarray | None

    @property
    def q(self) -> np.ndarray | None:
        """``[x, y, heading, theta4, theta5, theta6]`` (M, 6), or None without arm or platform."""
        return _whole_body(self.platform, self.arm)

    @property
    def qd(self) -> np.ndarray | None:
        """Rates of ``q`` (M, 6), or None."""
        return _whole_body(self.platform_rates, self.arm_rates)

    @property
    def qdd(self) -> np.ndarray | None:
        """Accelerations of ``q`` (M, 6), or None (also from a path)."""
        return _whole_body(self.platform_accelerations, self.arm_accelerations)


def _whole_body(platform: np.ndarray | None, arm: np.ndarray | None) -> np.ndarray | None:
    if platform is None or arm is None:
        return None
    return np.hstack((platform, arm))
