"""``mobman-review``: what a recorded run did, from its bag (no ROS graph needed).

Reading the bag into records:

- :mod:`.bag_reader`: a bag directory or a bare ``.mcap`` (also one cut short) decoded per
  topic; :mod:`.topics`: the topics recorded and what each one missing costs;
  :mod:`.stamps`: times and plan names;
- :mod:`.plans`: each stamp's trajectories as a :class:`~.plans.RecordedPlan` (a
  ``TrajectorySet`` of mobman_ros.core.trajectory_set: its reference at given times);
- :mod:`.diagnostics`: the ``/diagnostics`` statuses and their values;
  :mod:`.planner_requests`: the planner's requests; :mod:`.robot_events`: the robot's
  execution events;
- :mod:`.executed_motion`: what the robot did (odometry, joints, end-effector);
- :mod:`.scene_inputs`: obstacles and requested end-effector paths.

Reconstructing and measuring:

- :mod:`.schedule`: which plan ran when (the stamp rule);
- :mod:`.tracking`: tracking error and slip of each execution;
- :mod:`.plan_metrics`: torque and manipulability of each plan from its samples;
- :mod:`.assembly`: all of it put together as a :class:`~.assembly.Review`.

Reporting:

- :mod:`.rows`: the tables' values; :mod:`.report`: their columns and text;
- :mod:`.figures`: the PNG figures (:mod:`.scene_figure`, :mod:`.time_figures`,
  :mod:`.figure_style`);
- :mod:`.cli`: the command (tables on stdout, figures and summary.json to ``--out``).
"""
