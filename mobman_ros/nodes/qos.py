"""The QoS profiles of mobman's topics, one home for every node (msg_docs/ lists them per
topic).

- ``LATCHED``: plans, markers, obstacles: the last message stays for late joiners.
- ``LATCHED_IN``: a subscription to latched topics that keeps the last few (a plan's four
  parts arrive as separate messages; stop announcements may come in a burst).
- ``STATE``: the robot's 50 Hz state (joint_states, odom, ee_pose): the newest matters.
- ``REQUESTS``: paths in (ee_path): a small queue, a burst beyond it is dropped by DDS.
- ``EVENTS``: ``/diagnostics``. Every status is an event someone may count (a refusal, a
  request's end), so the writer keeps 100: with RELIABLE KEEP_LAST a sample the history
  overwrites before a slow reader acknowledges it is lost, and at depth 10 a fuzz burst of
  refusals lost one (test/stress/test_planner_fuzz.py, 76 of 77 seen).
- ``STOP_ANNOUNCEMENTS``: ``stop_plans``, latched with a history of 10.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)
LATCHED_IN = QoSProfile(
    depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)
STATE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
REQUESTS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
EVENTS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
STOP_ANNOUNCEMENTS = QoSProfile(
    depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)
