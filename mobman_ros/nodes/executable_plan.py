"""A plan as the fake robot executes it: a :class:`~mobman_ros.core.trajectory_set.TrajectorySet`
(the arm and wheel trajectories of one stamp, the base reference: base_trajectory, else
planned_path) that starts at its stamp plus the late-delivery shift, and may be a stop plan
(mobman_ros/nodes/execution.py runs it)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mobman_ros.core.trajectory_set import TrajectorySet
from mobman_ros.nodes.conversions import stamp_text

REST_RATE = 1e-9  # rad/s: a first point with every rate at most this is a start from rest


@dataclass
class ExecutablePlan(TrajectorySet):
    """Checked arm and wheel trajectories of one stamp (both always given), plus the
    tracking reference (base, else path; either may arrive after the plan)."""

    shift_ns: int = 0  # how far behind its stamps the robot runs it (late delivery), ns
    stop: bool = False  # a stop plan (the planner announced its stamp on stop_plans)

    @property
    def start_ns(self) -> int:
        """When the robot starts it: its stamp, plus the shift of a late delivery."""
        return self.stamp_ns + self.shift_ns

    @property
    def from_rest(self) -> bool:
        """Whether it starts at rest: every arm and wheel rate of its first point is zero."""
        rates = np.concatenate((self.arm.velocities[0], self.wheels.velocities[0]))
        return bool(np.all(np.abs(rates) <= REST_RATE))

    @property
    def name(self) -> str:
        return stamp_text(self.stamp_ns)

    def reference_q(self, elapsed: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Reference ``q`` (6,) and base world rates (3,) at ``elapsed``, or None."""
        reference = self.reference_at(elapsed)
        if reference.q is None:
            return None
        return reference.q[0], reference.platform_rates[0]
