"""``mobman-review``: what a recorded run did, from its bag (no ROS graph needed).

- :mod:`.bag_reader`: a bag directory or a bare ``.mcap`` (also one cut short) decoded per
  topic;
- :mod:`.summary`: plans, requests and executions, figures recomputed from the recorded
  messages beside what ``/diagnostics`` said;
- :mod:`.figures`: the PNG figures;
- :mod:`.cli`: the command (tables on stdout, figures and summary.json to ``--out``).
"""
