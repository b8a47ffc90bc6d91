"""Scenes the tests build from a scenario (ROS-free)."""

from __future__ import annotations

import numpy as np

from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import Scenario


def box_on_the_neutral_path(scenario: Scenario, side: float = 0.3) -> np.ndarray:
    """A square obstacle (4, 2) m, ``side`` wide, centred where the general method's neutral
    motion (its first seed) puts the platform halfway through the plan: all three seeds of
    the paper's mixed scenario put the footprint on a 0.3 m one."""
    problem = PlanningProblem(scenario)
    neutral = problem.general.rollout(problem.general.initial_guesses())
    centre = neutral.q[0, neutral.q.shape[1] // 2, :2]
    corners = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    return centre + 0.5 * side * corners
