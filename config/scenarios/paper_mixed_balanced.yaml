# Not one of the paper's runs: the mixed case (Figure 8) with the two terms of eq 21 balanced for
# SI units. With eps = lam = 1 the torque term (about 9000 N^2 m^2 s at the torque-only plan)
# outweighs the manipulability term (at most T * w_m = 7.7) a thousandfold, so the mixed plan
# equals the torque-only one; lam = 3000 makes the two terms the same size at the torque-only
# plan (9000 / (T (w_m - w_mean)) with w_mean about 1.0), which shows the compromise.
# The paper gives the robot, the path, T, N and the GA settings; the start pose and the goal
# values of the encoded joints are ours (README, "Paper scenarios"): the platform starts 1.3 m
# behind the end-effector, facing along the path's ground direction atan2(2, -4), elbow up,
# and ends with the same heading and the shoulder at 0.9 rad.
name: paper_mixed_balanced
method: paper                                       # the paper's exact method (README, "Model decisions")
path:
  waypoints: [[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]]   # map frame, m: the paper's straight line
  duration: 5.0                                     # T, s
start: {x: 3.163, y: -0.581, heading: 2.6779, elbow: up}
goal: {heading: 2.6779, shoulder: 0.9}               # theta3, theta5 at T, rad
acceleration_bounds: {heading: [-1.0, 1.0], shoulder: [-1.0, 1.0]}   # eq 40 genes, rad/s^2
weights: {eps: 1.0, lam: 3000.0}
via_points: 20
output_dt: 0.05
safety_margin: 0.05
ga: {population_size: 50, generations: 40, crossover_probability: 0.8, mutation_probability: 0.03, seed: 0}
