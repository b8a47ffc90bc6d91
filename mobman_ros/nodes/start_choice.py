"""Where a request's plan starts (msg_docs/trajectories.md, "Handover"), ROS-free.

While a published plan is still executing: at the handover ``now + delay`` (a detour: the
handover its safety check assumed), from the state that plan has then (q, qd, qdd), stamped
at the handover. Otherwise at rest: from the robot's fresh state, else from the template's
``start`` (the ``start.*`` parameters).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mobman_ros.core.handover import scenario_from_state
from mobman_ros.core.scenario import Scenario
from mobman_ros.nodes.timeline import NS, PlanTimeline

HANDOVER, ROBOT_STATE, START_PARAMETERS = "handover", "robot state", "start parameters"


@dataclass(frozen=True)
class PathRequest:
    """What a request plans: waypoints (K, 3) [m] and optional times (K,) [s]; a detour
    (msg_docs/safety.md) also fixes its handover (ns), the one its safety check assumed."""

    waypoints: np.ndarray
    times: np.ndarray | None
    handover_ns: int | None = None


@dataclass(frozen=True)
class StartChoice:
    """Where a request's plan starts: the scenario, wheel angles (2,), the stamp for a
    handover (ns, also the deadline) or None (stamped at publish), and which start
    (HANDOVER, ROBOT_STATE or START_PARAMETERS)."""

    scenario: Scenario
    wheel_angles: np.ndarray
    handover_ns: int | None
    kind: str


def handover_delays(delay_s: float, retries: int) -> list[float]:
    """The handover delay of each attempt [s]: each retry looks twice as far ahead."""
    return [delay_s * 2**attempt for attempt in range(retries + 1)]


def choose_start(
    template: Scenario,
    path: PathRequest,
    timeline: PlanTimeline,
    robot: tuple[np.ndarray, np.ndarray] | None,
    now_ns: int,
    handover_delay_s: float,
) -> StartChoice:
    """The start of a plan for ``path`` at ROS time ``now_ns``. ``robot``: the robot's fresh
    ``q`` (6,) and wheel angles (2,), or None; ``template`` carries the settings and the
    obstacles."""
    if timeline.busy(now_ns):
        handover = now_ns + int(handover_delay_s * NS)
        if path.handover_ns is not None:  # a detour: the handover it was checked for
            handover = path.handover_ns
        q, qd, wheels = timeline.state(handover)
        qdd = timeline.acceleration(handover)
        scenario = scenario_from_state(template, q, path.waypoints, path.times, qd=qd, qdd=qdd)
        return StartChoice(scenario, wheels, handover, HANDOVER)
    if robot is not None:
        q, wheels = robot[0].copy(), robot[1]
        if template.goal_heading is not None:  # the turn to the goal is the short one
            q[2] += 2 * math.pi * round((template.goal_heading - q[2]) / (2 * math.pi))
        scenario = scenario_from_state(template, q, path.waypoints, path.times)
        return StartChoice(scenario, wheels, None, ROBOT_STATE)
    scenario = template.with_changes(waypoints=path.waypoints, times=path.times)
    return StartChoice(scenario, np.zeros(2), None, START_PARAMETERS)
