"""How well an execution followed its plan, from the recorded motion.

End-effector tracking error: the executed end-effector (``ee_pose``; else forward
kinematics of ``odom`` + ``joint_states``) against forward kinematics of the plan's reference
at the same time (``plan.reference_at``, the fake robot's own reference of
:mod:`mobman_ros.core.trajectory_set`): exactly what the fake robot reports. Slip: the
executed platform's sideways speed (``odom`` twist linear.y and the lateral component of
consecutive odom poses), and the sideways speed the plan asks for at the executed heading
(what the fake robot reports as ``slip_max_m_s``). Errors in m, speeds in m/s.
"""

from __future__ import annotations

import numpy as np

from mobman_ros.core.kinematics import forward_kinematics
from mobman_ros.core.robot import RobotParams
from mobman_ros.review.executed_motion import Executed
from mobman_ros.review.schedule import Execution
from mobman_ros.review.stamps import NS


def window(times: np.ndarray, execution: Execution) -> np.ndarray:
    """Indices of the samples at ``times`` (ns) that belong to the execution: those strictly
    between start and end, and for a plan that ran to its end also the first sample at or
    after it (the robot's last tracked step, which it clamps to the plan's end). A sample at
    the start itself precedes the robot's first step of the plan."""
    inside = np.flatnonzero((times > execution.start_ns) & (times < execution.end_ns))
    if execution.preempted or execution.end != "done":
        return inside
    after = np.flatnonzero(times >= execution.end_ns)
    return np.concatenate((inside, after[:1]))


def track(execution: Execution, executed: Executed, robot: RobotParams) -> None:
    """Fill the tracking error and slip of an execution from the recorded motion."""
    plan = execution.plan
    if not execution.ran:
        return
    if executed.ee_t is not None:
        picks = window(executed.ee_t, execution)
        q_ref = plan.reference_at((executed.ee_t[picks] - execution.start_ns) / NS).q
        if picks.size and q_ref is not None:
            error = np.linalg.norm(executed.ee[picks] - forward_kinematics(robot, q_ref), axis=-1)
            execution.samples = int(picks.size)
            execution.ee_max = float(np.max(error))
            execution.ee_rms = float(np.sqrt(np.mean(error**2)))
    if executed.odom_t is not None:
        picks = window(executed.odom_t, execution)
        if picks.size:
            pose = executed.odom_pose
            slip = np.abs(executed.odom_twist[picks, 1])
            pairs = picks[picks > 0]
            if pairs.size:
                dt = (executed.odom_t[pairs] - executed.odom_t[pairs - 1]) / NS
                step = pose[pairs] - pose[pairs - 1]
                middle = (pose[pairs, 2] + pose[pairs - 1, 2]) / 2.0
                lateral = -step[:, 0] * np.sin(middle) + step[:, 1] * np.cos(middle)
                ok = dt > 0
                slip = np.concatenate((slip, np.abs(lateral[ok] / dt[ok])))
            execution.slip_odom = float(np.max(slip))
            reference = plan.reference_at((executed.odom_t[picks] - execution.start_ns) / NS)
            if reference.platform is not None:
                rates, heading = reference.platform_rates, pose[picks, 2]
                asked = -rates[:, 0] * np.sin(heading) + rates[:, 1] * np.cos(heading)
                execution.slip_asked = float(np.max(np.abs(asked)))
