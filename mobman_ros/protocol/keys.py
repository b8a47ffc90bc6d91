"""The value keys of the nodes' statuses (ROS-free).

Values travel as ``KeyValue`` text (msg_docs/planner_node.md, msg_docs/fake_robot_node.md);
the records in :mod:`mobman_ros.protocol.records` read and write the planner's, those in
:mod:`mobman_ros.protocol.execution` the fake robot's (with its states).
"""

from __future__ import annotations

# planner: progress (one per generation, throttled to 10 Hz) and outcome values
KEY_OUTCOME = "outcome"  # "published" | "failed" | "stopped" | "progress" (Outcome)
KEY_REQUEST = "request"
KEY_SOURCE = "source"
KEY_REASON = "reason"  # failed / stopped: why, as in the message
KEY_GENERATION = "generation"
KEY_BEST_COST = "best_cost"
KEY_MEAN_COST = "mean_cost"
KEY_BEST_SO_FAR = "best_so_far"
KEY_TOTAL_TORQUE = "total_torque"
KEY_MANIPULABILITY = "manipulability_sum"
KEY_VALID = "valid"  # progress: valid individuals in the generation
KEY_EVALUATIONS = "evaluations"
KEY_ELAPSED = "elapsed_s"
KEY_PLAN = "plan"  # outcome: the published plan's stamp text
KEY_START = "start"  # outcome: where the plan starts (start_choice kinds)
KEY_STARTS_IN = "starts_in_s"  # outcome: plan stamp minus publish time, s
KEY_COST = "cost"
KEY_GENERATIONS = "generations"
KEY_WALL_TIME = "wall_time_s"
KEY_DURATION = "duration_s"
KEY_OBSTACLES = "obstacles"
KEY_BY = "by"  # superseded by request / preempted by plan
KEY_ATTEMPT = "attempt"  # handover missed, retried
KEY_VIA_POINTS = "via_points"  # N, for the via-point manipulability from samples
KEY_HISTORY_BEST = "history_best_cost"  # every generation's best cost, "[c0, c1, ...]"
KEY_HISTORY_MEAN = "history_mean_cost"
KEY_HISTORY_BEST_SO_FAR = "history_best_so_far"

# fake robot execution values
KEY_SHIFT = "shift_s"  # how far behind its stamps a plan runs, s
KEY_STATE = "state"
KEY_EE_MAX = "ee_error_max_m"
KEY_EE_RMS = "ee_error_rms_m"
KEY_SLIP = "slip_max_m_s"
