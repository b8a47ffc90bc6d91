"""Pure-numpy core of mobman_ros: model, kinematics, dynamics, trajectories, geometry,
problem and optimizers. Nothing here imports rclpy."""
