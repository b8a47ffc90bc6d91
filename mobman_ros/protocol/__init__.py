"""The ``/diagnostics`` protocol of the nodes, ROS-free (no rclpy, no message imports).

- :mod:`~mobman_ros.protocol.levels`: :class:`Level`, the DiagnosticStatus levels;
- :mod:`~mobman_ros.protocol.names`: status names and how a consumer matches them;
- :mod:`~mobman_ros.protocol.keys`: the value keys;
- :mod:`~mobman_ros.protocol.records`: typed planner outcome and progress records that
  convert to and from a status's values (msg_docs/planner_node.md, "Diagnostics");
- :mod:`~mobman_ros.protocol.execution`: the fake robot's execution statuses, typed
  (:class:`ExecutionState`, :class:`ExecutionStatus`; msg_docs/fake_robot_node.md).

The nodes, the review, the demo and the tests all read the protocol from here.
"""
