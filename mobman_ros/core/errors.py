"""The core's documented input errors.

Every refusal of bad input raised by ``mobman_ros.core`` is a ``PlanningInputError``
(a ``ValueError``), so callers (CLI, nodes) can catch one type and report its message.
"""


class PlanningInputError(ValueError):
    """Input to the planner is malformed or cannot be planned; the message says why."""


class ScenarioError(PlanningInputError):
    """A scenario, path or plan file is malformed (missing key, NaN, wrong type...)."""


class SettingsError(PlanningInputError):
    """A setting is out of its range: optimiser (ga.*), robot (robot.*), node parameter or
    command-line option."""


class MessageError(PlanningInputError):
    """A ROS message cannot be used: wrong frame or joint names, no points, non-finite
    values, times that do not increase, a plan that is over."""


class PolygonError(PlanningInputError):
    """An obstacle polygon is degenerate, self-intersecting or non-finite."""


class UnreachableError(PlanningInputError):
    """The end-effector path cannot be reached by the arm from the platform."""


class CollisionError(PlanningInputError):
    """The start state puts the platform footprint on an obstacle."""


class JoinError(PlanningInputError):
    """The path starts too far from the end effector to be joined onto (distance, limit)."""


class BlockedError(PlanningInputError):
    """An obstacle covers the path so that no platform position can reach it."""


class GoalUnreachableError(UnreachableError):
    """The path's end point cannot be reached with the goal shoulder (or any shoulder)."""
