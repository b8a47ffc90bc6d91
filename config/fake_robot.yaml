# mobman_fake_robot parameters: the paper's robot at the paper scenarios' start
# (config/scenarios/paper_mixed.yaml), arm by inverse kinematics to the path's first point.
# Load with  fake_robot_node --ros-args --params-file config/fake_robot.yaml
# Every parameter is documented in msg_docs/fake_robot_node.md. Units SI: m, rad, s.
# The key /** applies the file to the node it is given to, in any namespace (for example
# -r __ns:=/robot1, msg_docs/several_robots.md).
/**:
  ros__parameters:
    rate: 50.0                  # Hz: simulation step and joint_states/odom/ee_pose rate
    substeps: 5                 # arc-integration substeps per step
    marker_rate: 10.0           # Hz
    frame_id: map               # odom, ee_pose and markers frame (the planner's frame_id)
    child_frame_id: base_link
    start_tolerance: 0.05       # m for x, y; rad for heading and arm joints
    initial:
      x: 3.163
      y: -0.581
      heading: 2.6779
      ee: [2.0, 0.0, 1.0]       # the arm starts by IK with the end-effector here
      elbow: up
    robot:                      # must match the planner's robot.* (MODEL.md defaults)
      platform_length: 1.4
      platform_width: 1.0
      platform_height: 0.2
      platform_mass: 40.0
      wheel_radius: 0.05
      track: 1.0
      column_length: 1.0
      column_mass: 10.0
      upper_arm_length: 1.0
      upper_arm_mass: 5.0
      forearm_length: 1.0
      forearm_mass: 4.0
      gravity: 9.81
      yaw_limits: [-1.5707963267948966, 1.5707963267948966]
      shoulder_limits: [-1.5707963267948966, 1.5707963267948966]
      elbow_limits: [-2.6, 2.6]
      torque_limits: [20.0, 20.0, 60.0, 150.0, 60.0]
