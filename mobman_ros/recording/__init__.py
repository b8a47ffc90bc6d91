"""Recording ROS topics into rosbag2 bag directories (metadata.yaml + MCAP), without rclpy.

``message_definitions``: the full rosbag2 schema text and type hash of a message type, from
the installed .msg files. ``bag_writer``: the bag-directory writer, its writer thread, and
recovery of a bag whose recorder was killed. The ROS node is ``mobman_ros.nodes.recorder_node``.
"""
