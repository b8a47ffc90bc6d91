"""The nodes' ``/diagnostics`` status names, and how a consumer finds them (ROS-free).

Every node names its statuses ``<fully qualified node name>: <topic>`` and sets
``hardware_id`` to its fully qualified name, so two robots in ``/robot1`` and ``/robot2``
publish ``/robot1/mobman_planner: planning`` and ``/robot2/mobman_planner: planning`` on the
one ``/diagnostics`` topic (msg_docs/several_robots.md). A consumer never spells a status
name: it takes a :class:`StatusName` from here and asks :meth:`StatusName.matches`, by suffix
(any namespace) or for one namespace. Names without a namespace (``mobman_planner:
planning``, bags recorded before names carried it) match the suffix too.

This module imports nothing from ROS: the review, the tests and the bench use it as is.
"""

from __future__ import annotations

from dataclasses import dataclass

PLANNER_NODE = "mobman_planner"
FAKE_ROBOT_NODE = "mobman_fake_robot"
SEPARATOR = ": "  # between the node's name and the status topic


def normalize_namespace(namespace: str) -> str:
    """``"robot1"``, ``"/robot1/"`` -> ``"/robot1"``; ``""`` and ``"/"`` -> ``"/"``."""
    stripped = namespace.strip("/")
    return "/" + stripped


def fully_qualified_name(namespace: str, node: str) -> str:
    """``("/robot1", "mobman_planner")`` -> ``"/robot1/mobman_planner"``; the root namespace
    gives ``"/mobman_planner"`` (what rclpy's ``Node.get_fully_qualified_name`` returns)."""
    ns = normalize_namespace(namespace)
    return f"{ns.rstrip('/')}/{node}"


def namespace_of(fully_qualified: str) -> str:
    """The namespace of a fully qualified node name or of a status name (``"/robot1"``,
    ``"/"`` for the root); ``""`` for a name without one (``"mobman_planner: planning"``)."""
    node_part = fully_qualified.split(SEPARATOR, 1)[0]
    if not node_part.startswith("/"):
        return ""
    return normalize_namespace(node_part.rsplit("/", 1)[0])


def is_node(hardware_id: str, node: str, namespace: str | None = None) -> bool:
    """``hardware_id`` names node ``node`` (by suffix: in any namespace, or without one), or,
    with ``namespace``, exactly that node in that namespace."""
    if namespace is not None:
        return hardware_id == fully_qualified_name(namespace, node)
    return hardware_id == node or hardware_id.endswith("/" + node)


@dataclass(frozen=True)
class StatusName:
    """One status a node publishes: the node's base name and the status topic."""

    node: str
    topic: str

    @property
    def suffix(self) -> str:
        """``"mobman_planner: planning"``: what every full name of this status ends with."""
        return f"{self.node}{SEPARATOR}{self.topic}"

    def full_name(self, fully_qualified_node: str) -> str:
        """The name a node publishes: ``"/robot1/mobman_planner: planning"``."""
        return f"{fully_qualified_node}{SEPARATOR}{self.topic}"

    def matches(self, name: str, namespace: str | None = None) -> bool:
        """``name`` is this status: by suffix (the node in any namespace, or a name without
        one), or with ``namespace`` exactly this node in that namespace."""
        if namespace is not None:
            return name == self.full_name(fully_qualified_name(namespace, self.node))
        return name == self.suffix or name.endswith("/" + self.suffix)


PLANNER_PLANNING = StatusName(PLANNER_NODE, "planning")  # progress and outcome of requests
PLANNER_INPUTS = StatusName(PLANNER_NODE, "inputs")  # paths, obstacles, robot state heard
PLANNER_ROBOT_STATE = StatusName(PLANNER_NODE, "robot state")  # robot state it cannot use
PLANNER_STATE = StatusName(PLANNER_NODE, "state")  # the 1 Hz heartbeat
PLANNER_SAFETY = StatusName(PLANNER_NODE, "safety")  # safety decisions (msg_docs/safety.md)
ROBOT_EXECUTION = StatusName(FAKE_ROBOT_NODE, "execution")  # the fake robot's plan events

PLANNER_STATUSES = (
    PLANNER_PLANNING,
    PLANNER_INPUTS,
    PLANNER_ROBOT_STATE,
    PLANNER_STATE,
    PLANNER_SAFETY,
)
ROBOT_STATUSES = (ROBOT_EXECUTION,)


def is_planner(name: str, namespace: str | None = None) -> bool:
    """``name`` is one of the planner's statuses (any topic)."""
    return any(s.matches(name, namespace) for s in PLANNER_STATUSES)


def is_robot(name: str, namespace: str | None = None) -> bool:
    """``name`` is one of the fake robot's statuses."""
    return any(s.matches(name, namespace) for s in ROBOT_STATUSES)
