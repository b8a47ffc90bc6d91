"""The planning backends: what a planning problem's evaluation needs, behind one interface.

A :class:`~mobman_ros.core.problem.PlanningProblem` does its heavy work through its
``backend``, a :class:`Backend`: :data:`NUMPY` runs the numpy reference of the core's
modules (vectorised over the population), :data:`COMPILED` the numba kernels of
:mod:`mobman_ros.core.kernels` (one individual at a time in machine code, the same
arithmetic; ``test/core/test_kernels.py`` holds the two equal), a population's rows split
over threads, by default one per core this process may run on
(:mod:`mobman_ros.core.threads`, the same figures to the bit). The problem picks it by name
(:func:`backend_named`): ``"auto"`` (the default) is ``"compiled"`` where numba is
installed and the environment does not set ``MOBMAN_ROS_KERNELS=0``, else ``"numpy"``.

Both backends step the general method's platform with the one platform pass
(:func:`mobman_ros.core.kernels.step_platforms`, compiled where numba is installed): it has
no numpy twin.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Protocol

import numpy as np

from mobman_ros.core import dynamics, kernels, via_pass
from mobman_ros.core.errors import SettingsError
from mobman_ros.core.general import BOUND_SCALE
from mobman_ros.core.kinematics import manipulability_of
from mobman_ros.core.threads import by_row_blocks

if TYPE_CHECKING:
    from mobman_ros.core.general import GeneralMotion
    from mobman_ros.core.problem import PlanningProblem

BACKEND_NAMES = ("auto", "numpy", "compiled")
# "0" here makes "auto" mean "numpy" (e.g. to time or debug the reference).
ENVIRONMENT_SWITCH = "MOBMAN_ROS_KERNELS"

Arrays = tuple[np.ndarray, ...]


class Backend(Protocol):
    """The operations of a problem's evaluation (shapes as in the methods' docstrings)."""

    name: str

    def paper_population(self, problem: PlanningProblem, x: np.ndarray) -> Arrays:
        """The paper method's figures of x (P, 4): cost (inf where invalid), valid,
        torque_ok, total_torque, manipulability_sum, regenerated, each (P,)."""

    def via_rollout(self, problem: PlanningProblem, x: np.ndarray) -> Arrays:
        """The via-point pass with eq 41 of x (P, 4): heading (P, N), shoulder (P, N),
        platform (P, N, 2), valid (P,), regenerated (P,)."""

    def general_population(self, motion: GeneralMotion, x: np.ndarray) -> Arrays:
        """The general method's figures of genes x (P, D) (C-contiguous): cost, valid,
        violation, total_torque, manipulability_sum, each (P,)."""

    def actuator_torques(
        self, problem: PlanningProblem, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
    ) -> np.ndarray:
        """Actuator torques (..., 5) N m of states (..., 6)."""

    def distinct_rows(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The distinct rows of x (P, D) in lexicographic order and, per row of x, the index
        of its copy among them (:func:`distinct_rows`)."""

    def step_platforms(self, *args, **kwargs) -> Arrays:
        """:func:`mobman_ros.core.kernels.step_platforms`."""


class NumpyBackend:
    """The numpy reference: the core's vectorised modules."""

    name = "numpy"
    step_platforms = staticmethod(kernels.step_platforms)

    def paper_population(self, problem: PlanningProblem, x: np.ndarray) -> Arrays:
        heading, shoulder, platform, valid, regenerated = via_pass.via_rollout(problem, x)
        times, scenario = problem.via_times, problem.scenario
        motion = problem._motion(x, times, problem.via_ee, heading, shoulder, platform)
        valid &= np.all(motion.valid, axis=-1)
        tau = motion.tau
        effort = np.einsum("psk,psk->ps", tau, tau)
        total_torque = np.trapezoid(effort, times, axis=-1)
        w = manipulability_of(problem.robot, motion.q[..., 4], motion.q[..., 5])
        deficit = np.trapezoid(problem.max_manipulability - w, times, axis=-1)
        cost = scenario.eps * total_torque + scenario.lam * deficit
        torque_ok = np.all(np.abs(tau) <= problem._torque_limits, axis=(-2, -1))
        valid &= np.isfinite(cost)
        cost = np.where(valid, cost, np.inf)
        return cost, valid, torque_ok & valid, total_torque, w.sum(axis=-1), regenerated

    def via_rollout(self, problem: PlanningProblem, x: np.ndarray) -> Arrays:
        return via_pass.via_rollout(problem, x)

    def general_population(self, motion: GeneralMotion, x: np.ndarray) -> Arrays:
        m = motion.rollout(x)
        return m.cost, m.valid, m.violation, m.total_torque, m.manipulability_sum

    def actuator_torques(
        self, problem: PlanningProblem, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
    ) -> np.ndarray:
        return dynamics.actuator_torques(problem.robot, q, qd, qdd)

    def distinct_rows(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return distinct_rows(x)


class CompiledBackend:
    """The numba kernels, with the problem's :class:`kernels.Constants` built once and kept
    on the problem (and each general motion model's kernel arguments, with its narrower
    joint bounds, kept on the motion)."""

    name = "compiled"
    step_platforms = staticmethod(kernels.step_platforms)

    @staticmethod
    def constants(problem: PlanningProblem) -> kernels.Constants:
        """The kernels' constants of ``problem``, built on first use."""
        constants = problem.__dict__.get("_kernel_constants")
        if constants is None:
            constants = problem.__dict__["_kernel_constants"] = kernels.constants_for(problem)
        return constants

    def paper_population(self, problem: PlanningProblem, x: np.ndarray) -> Arrays:
        if not _paper_shaped(x):
            return NUMPY.paper_population(problem, x)
        constants = self.constants(problem)
        return by_row_blocks(
            lambda rows: kernels.evaluate_population(constants, rows), np.ascontiguousarray(x)
        )

    def via_rollout(self, problem: PlanningProblem, x: np.ndarray) -> Arrays:
        if not _paper_shaped(x):
            return NUMPY.via_rollout(problem, x)
        return kernels.via_rollout(self.constants(problem), np.ascontiguousarray(x))

    def general_population(self, motion: GeneralMotion, x: np.ndarray) -> Arrays:
        fixed, rest = self._general_arguments(motion)
        return by_row_blocks(lambda rows: kernels.general_population(*fixed, rows, *rest), x)

    def _general_arguments(self, motion: GeneralMotion) -> tuple[tuple, tuple]:
        """The kernel's arguments before and after the rows for ``motion``, built on first
        use (a motion's arrays are fixed when it is made; a search calls once a generation)."""
        arguments = motion.__dict__.get("_kernel_arguments")
        if arguments is not None:
            return arguments
        # the problem's constants with the motion's own (narrower) joint bounds
        constants = self.constants(motion.problem)._replace(
            bounds=np.ascontiguousarray(motion._arm_limits)
        )
        fixed = (
            constants,
            motion.fine_times,
            *(np.ascontiguousarray(a) for a in motion.ee_fine),
            np.array(motion.start_heading, dtype=float),
            np.array(motion.start_shoulder, dtype=float),
            motion._basis_stack,
        )
        rest = (
            motion._half_diagonal,
            BOUND_SCALE,
            np.ascontiguousarray(motion.via_ee_z[0]),
            np.ascontiguousarray(motion.via_basis[0]),
            motion.substeps,
            motion._sigma_fine,
            motion._sigma_via,
        )
        motion.__dict__["_kernel_arguments"] = (fixed, rest)
        return fixed, rest

    def actuator_torques(
        self, problem: PlanningProblem, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
    ) -> np.ndarray:
        shape = q.shape[:-1]
        flat = [np.ascontiguousarray(a.reshape(-1, 6)) for a in (q, qd, qdd)]
        chain = self.constants(problem).chain
        return kernels.actuator_torques(chain, *flat).reshape(shape + (5,))

    def distinct_rows(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return kernels.ga.distinct_rows(np.ascontiguousarray(x))


def distinct_rows(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of x (P, D) and, per row of x, the index of its copy among them
    (as ``np.unique(x, axis=0, return_inverse=True)``, in lexicographic order, at a
    fraction of its cost for small batches)."""
    order = np.lexsort(x.T[::-1])
    rows = x[order]
    new = np.ones(len(order), dtype=bool)
    new[1:] = np.any(rows[1:] != rows[:-1], axis=1)
    inverse = np.empty(len(order), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    return rows[new], inverse


NUMPY = NumpyBackend()
COMPILED = CompiledBackend()


def default_backend_name() -> str:
    """``"compiled"`` where numba is installed and ``MOBMAN_ROS_KERNELS`` is not ``"0"``,
    else ``"numpy"``: what ``"auto"`` means now."""
    enabled = os.environ.get(ENVIRONMENT_SWITCH, "1") != "0"
    return "compiled" if kernels.AVAILABLE and enabled else "numpy"


def backend_named(name: str | Backend = "auto") -> Backend:
    """The backend called ``name`` (one of :data:`BACKEND_NAMES`; a :class:`Backend` is
    returned as it is). SettingsError for another name, or for ``"compiled"`` without
    numba."""
    if not isinstance(name, str):
        return name
    if name == "auto":
        name = default_backend_name()
    if name == "numpy":
        return NUMPY
    if name == "compiled":
        if not kernels.AVAILABLE:
            raise SettingsError(
                "backend 'compiled' needs numba, which is not installed: use 'numpy' or 'auto'"
            )
        return COMPILED
    raise SettingsError(f"backend must be one of {', '.join(BACKEND_NAMES)}, got {name!r}")


def _paper_shaped(x: np.ndarray) -> bool:
    """Whether x is a (P, 4) population of eq 40's genes, which the kernels take (others go
    the numpy way and fail there as they always did)."""
    return x.ndim == 2 and x.shape[1] == 4
