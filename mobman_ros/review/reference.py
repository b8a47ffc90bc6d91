"""A recorded plan's reference at given times: what the robot is asked to be at.

The platform: quintic of the base trajectory (its world-frame pose, rates and
accelerations), else linear in the planned path (rates: the slope of the segment); the arm:
quintic of the arm trajectory. Times are s from the plan's stamp, clamped to the plan. The
fake robot tracks the same reference (``mobman_ros.nodes.executable_plan.ExecutablePlan``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mobman_ros.core.trajectories import interpolate_quintic
from mobman_ros.review.plans import RecordedPlan


def reference_at(plan: RecordedPlan, elapsed: np.ndarray) -> PlanReference:
    """The plan's reference at ``elapsed`` (M,) s from its stamp (module docstring); each
    part is interpolated when first read."""
    return PlanReference(plan, np.asarray(elapsed, float))


@dataclass(frozen=True)
class PlanReference:
    """The reference of ``plan`` at the times ``elapsed`` (M,) s; each part None when the
    plan lacks it (see :func:`reference_at`)."""

    plan: RecordedPlan
    elapsed: np.ndarray

    @property
    def platform(self) -> np.ndarray | None:
        """``[x, y, heading]`` (M, 3) [m, m, rad]."""
        return None if self._platform is None else self._platform[0]

    @property
    def platform_rates(self) -> np.ndarray | None:
        """World-frame ``[x, y, heading]`` rates (M, 3) [m/s, m/s, rad/s]."""
        return None if self._platform is None else self._platform[1]

    @cached_property
    def arm(self) -> np.ndarray | None:
        """``theta4..6`` (M, 3) [rad]."""
        a = self.plan.arm
        if a is None:
            return None
        pos, _, _ = interpolate_quintic(
            a.t, a.positions, a.velocities, a.accelerations, self.elapsed
        )
        return pos

    @property
    def q(self) -> np.ndarray | None:
        """``q`` (M, 6), or None without arm or platform."""
        platform, arm = self.platform, self.arm
        if platform is None or arm is None:
            return None
        return np.hstack((platform, arm))

    @cached_property
    def _platform(self) -> tuple[np.ndarray, np.ndarray] | None:
        base, t, pose = self.plan.base, self.plan.path_t, self.plan.path_pose
        if base is not None:
            world_pose, rates, accelerations = base.world_motion()
            p, v, _ = interpolate_quintic(base.t, world_pose, rates, accelerations, self.elapsed)
            return p, v
        if t is not None and t.size >= 2:
            e = np.clip(self.elapsed, t[0], t[-1])
            p = np.stack([np.interp(e, t, pose[:, j]) for j in range(3)], axis=-1)
            k = np.clip(np.searchsorted(t, e) - 1, 0, t.size - 2)
            return p, (pose[k + 1] - pose[k]) / (t[k + 1] - t[k])[:, None]
        return None
