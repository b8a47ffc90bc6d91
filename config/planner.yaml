# mobman_planner parameters: the paper's mixed scenario (config/scenarios/paper_mixed.yaml,
# Chen & Zalzala 1995 section 5) as ROS parameters. Load with
#   planner_node --ros-args --params-file config/planner.yaml
# Every parameter is documented in msg_docs/planner_node.md. Units SI: m, rad, s, kg, N m.
# The key /** applies the file to the node it is given to, in any namespace (for example
# -r __ns:=/robot1, msg_docs/several_robots.md); a key "mobman_planner:" would match only the
# root namespace, and the file would be ignored without a word.
/**:
  ros__parameters:
    frame_id: map
    method: general             # 'general' (any request) or 'paper' (the paper's exact method)
    state_timeout: 1.0          # s: odom/joint_states older than this are not used
    handover_delay: 1.0         # s: a plan replacing a moving one starts this long after asked
    handover_retries: 2
    search_retries: true        # search again when the first search finds no plan (general)
    planning_threads: 1         # threads per search (0: every core); 1 leaves a core to the robot
    start_lead: 0.2             # s: a plan from rest starts this long after it is published
    replan_on_obstacles: true
    static_obstacles: ""        # Nav2 style "[[[x, y], [x, y], [x, y]], ...]" in frame_id
    duration: 5.0               # T, s (for paths without increasing pose stamps)
    via_points: 20              # N
    output_dt: 0.05             # s between published trajectory points
    safety_margin: 0.05         # m
    weights:
      eps: 1.0
      lam: 1.0
    start:                      # used when no fresh robot state is heard
      x: 3.163
      y: -0.581
      heading: 2.6779
      elbow: up
    goal:                       # .nan = automatic (the general method's goals are genes: a
      heading: .nan             # heading given here centres its search box; see README)
      shoulder: .nan
    acceleration_bounds:        # rad/s^2, the eq 40 search box
      heading: [-1.0, 1.0]
      shoulder: [-1.0, 1.0]
    regeneration:               # eq 41
      heading_step: 0.03
      shoulder_step: 0.03
      max_multiple: 3
      attempts: 12
      seed: 0
    robot:                      # the paper's section 5 robot (MODEL.md)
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
    ga:                         # the paper's typical set
      population_size: 50
      generations: 40
      crossover_probability: 0.8
      mutation_probability: 0.03
      bits_per_parameter: 10
      immigration_fraction: 0.1
      scaling_multiple: 2.0
      penalty_fraction: 0.05
      seed: 0
