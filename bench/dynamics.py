"""Row 3: the project's batched Newton-Euler against Pinocchio's RNEA on the same states.

The same robot is built in Pinocchio from MODEL.md: a prismatic joint along world x, one
along world y (both massless), a revolute joint about z carrying the platform (mass m3,
inertia Izz = m3 (l3^2 + d3^2) / 12 about the vertical through P, centre of mass at P), a
revolute joint about z carrying the column (link 4, a uniform rod from P up to l4), then
two revolute joints about the arm plane's -y axis (+ raises the arm) at the top of the
column and at the end of link 5, carrying links 5 and 6 (uniform slender rods along their
x axis: centre of mass at mid-length, m l^2 / 12 across, 0 along). Gravity 9.81 m/s^2
along -z. Both give ``[Fx, Fy, tau_p, tau4, tau5, tau6]``.

Throughput is compared on one core: ours as a numpy batch
(:func:`mobman_ros.core.dynamics.generalized_forces`) and as the compiled kernel, against
Pinocchio's batched C++ call (``rneaInParallel`` with one thread) and its per-state
Python call (``pin.rnea`` in a loop, which is how most Python users call it).
"""

from __future__ import annotations

import time

import numpy as np

from mobman_ros.core import kernels
from mobman_ros.core.dynamics import generalized_forces
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.robot import RobotParams


def pinocchio_model(robot: RobotParams):
    """The MODEL.md chain as a ``pinocchio.Model`` (q = [x, y, theta3, theta4, theta5, theta6])."""
    import pinocchio as pin

    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, 0.0, -robot.gravity]), np.zeros(3))
    here = pin.SE3.Identity()
    base_x = model.addJoint(0, pin.JointModelPX(), here, "base_x")
    base_y = model.addJoint(base_x, pin.JointModelPY(), here, "base_y")
    yaw = model.addJoint(base_y, pin.JointModelRZ(), here, "base_yaw")
    l3, d3, h3, m3 = (
        robot.platform_length,
        robot.platform_width,
        robot.platform_height,
        robot.platform_mass,
    )
    box = np.diag([m3 * (d3**2 + h3**2) / 12, m3 * (l3**2 + h3**2) / 12, robot.yaw_inertia])
    model.appendBodyToJoint(yaw, pin.Inertia(m3, np.zeros(3), box), here)
    column = model.addJoint(yaw, pin.JointModelRZ(), here, "theta4")
    l4, m4 = robot.column_length, robot.column_mass
    rod4 = np.diag([m4 * l4**2 / 12, m4 * l4**2 / 12, 0.0])  # rod along z
    model.appendBodyToJoint(column, pin.Inertia(m4, np.array([0.0, 0.0, l4 / 2]), rod4), here)
    pitch = np.array([0.0, -1.0, 0.0])  # k = -y of the arm plane: + takes x toward z
    parent = column
    offset = np.array([0.0, 0.0, l4])
    for name, length, mass in (
        ("theta5", robot.upper_arm_length, robot.upper_arm_mass),
        ("theta6", robot.forearm_length, robot.forearm_mass),
    ):
        joint = model.addJoint(
            parent, pin.JointModelRevoluteUnaligned(pitch), pin.SE3(np.eye(3), offset), name
        )
        rod = np.diag([0.0, mass * length**2 / 12, mass * length**2 / 12])  # rod along x
        model.appendBodyToJoint(
            joint, pin.Inertia(mass, np.array([length / 2, 0.0, 0.0]), rod), here
        )
        parent, offset = joint, np.array([length, 0.0, 0.0])
    return model


def _states(count: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (count, 6))
    q[:, :2] = rng.uniform(-3.0, 3.0, (count, 2))
    return q, rng.normal(size=(count, 6)), rng.normal(scale=3.0, size=(count, 6))


def _rate(function, states: int, repeats: int) -> float:
    """States per second of ``function()`` (best of ``repeats``: the least disturbed run)."""
    function()
    best = min(_seconds(function) for _ in range(repeats))
    return states / best


def _seconds(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def compare(robot: RobotParams, problem: PlanningProblem, batch: int = 20_000) -> dict:
    """Agreement and throughput on ``batch`` random states (the GA's batch is 50 x 20)."""
    try:
        import pinocchio as pin
    except ImportError:
        reason = "pin not installed (pip install -r bench/requirements.txt)"
        return {"available": False, "reason": reason}
    model = pinocchio_model(robot)
    data = model.createData()
    q, qd, qdd = _states(batch)
    ours = generalized_forces(robot, q, qd, qdd)
    theirs = np.array([pin.rnea(model, data, q[i], qd[i], qdd[i]).copy() for i in range(batch)])
    difference = np.abs(ours - theirs)
    scale = np.abs(theirs).max(axis=0)
    relative = difference / np.maximum(np.abs(theirs), 1e-6 * scale)
    rest = pin.rnea(model, data, np.zeros(6), np.zeros(6), np.zeros(6)).copy()  # arm out, at rest
    pool = pin.ModelPool(model, 1)
    qt, qdt, qddt = (np.asfortranarray(a.T) for a in (q, qd, qdd))
    tau = np.zeros((6, batch), order="F")
    loop = min(batch, 2000)
    chain = kernels.chain_of(robot)
    rates = {
        "ours_numpy_batch": _rate(lambda: generalized_forces(robot, q, qd, qdd), batch, 5),
        "pinocchio_batch_cpp": _rate(
            lambda: pin.rneaInParallel(1, pool, qt, qdt, qddt, tau), batch, 5
        ),
        "pinocchio_python_loop": _rate(
            lambda: [pin.rnea(model, data, q[i], qd[i], qdd[i]) for i in range(loop)], loop, 3
        ),
    }
    if kernels.AVAILABLE:
        rates["ours_kernel_batch"] = _rate(
            lambda: kernels.generalized_forces(chain, q, qd, qdd), batch, 5
        )
    np.testing.assert_allclose(tau.T, theirs, rtol=1e-12, atol=1e-9)  # both Pinocchio calls agree
    return {
        "available": True,
        "states": batch,
        "max_abs_difference": float(difference.max()),
        "max_relative_difference": float(relative.max()),
        "max_difference_over_scale": float((difference.max(axis=0) / scale).max()),
        "holding_torque_tau5_pinocchio": float(rest[4]),
        "states_per_s": rates,
        "ratio_ours_numpy_to_pinocchio_batch": rates["ours_numpy_batch"]
        / rates["pinocchio_batch_cpp"],
        "ratio_ours_numpy_to_pinocchio_loop": rates["ours_numpy_batch"]
        / rates["pinocchio_python_loop"],
        "ratio_ours_kernel_to_pinocchio_batch": rates.get("ours_kernel_batch", float("nan"))
        / rates["pinocchio_batch_cpp"],
    }
