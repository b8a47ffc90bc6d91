"""Compiled kernels for the planning problem's hot path (numba), with a pure-Python fallback.

:meth:`PlanningProblem.evaluate <mobman_ros.core.problem.PlanningProblem.evaluate>` spends
its time in a sequential pass over the via-points (platform stepping, eq-41 regeneration,
bound and collision checks) that numpy can only vectorise across the population, at some
fifty small array operations per via-point. The kernels here run the same arithmetic one
individual at a time, scalar by scalar, in machine code. They are the compiled half of the
planning backends (:mod:`mobman_ros.core.backends`): a problem built with ``backend=
"compiled"`` (the default where numba is installed) calls them, one built with
``backend="numpy"`` the numpy reference.

One module per job: :mod:`.jit` (compilation and its cache), :mod:`.constants` (the fixed
inputs, built from ``dynamics._chain`` and the problem), :mod:`.common` (angle wrapping,
eq 41's hashes), :mod:`.footprint` (eqs 22-27 plus containment), :mod:`.platform` (the
general method's platform pass), :mod:`.dynamics` (Newton-Euler), :mod:`.state` (eq 45,
eq 46 and the yaw at one sample), :mod:`.paper` (the paper method's via-point pass and
cost), :mod:`.general` (the general method's figures), :mod:`.ga` (the genetic
algorithm's per-generation bookkeeping: decoding, selection counts, distinct rows).

Every formula mirrors its numpy reference operation for operation (same order, same
guards; thresholds imported from the numpy modules, the platform step compiled from
``inverse_kinematics.step_along`` itself), so results agree to rounding:
``test/core/test_kernels.py`` checks the two against each other. The one known source of
difference is ``arcsin``, which numpy evaluates with its own SIMD routine and the kernel
with the C library: 1 ulp at most.

numba is optional: without it :data:`AVAILABLE` is False, the functions below are plain
Python (correct, slow) and problems use the numpy backend. Compiled code is cached (see
:mod:`.jit`), so only the first process after an install or an edit pays the compilation
(about 10 s here); later processes pay the numba import and the cache load once (about
0.6 s here). :func:`warm_up` does either on demand, e.g. when a node starts. The kernels
release the GIL (``nogil``), so a planning worker thread does not stall an executor thread.

Units and frames as in the rest of the core: ``map`` frame, metres, radians, seconds.
"""

from __future__ import annotations

import numpy as np

from mobman_ros.core.kernels import ga
from mobman_ros.core.kernels.common import draw_multiples, individual_key, wrap
from mobman_ros.core.kernels.constants import (
    HIT_FLOOR,
    Chain,
    Constants,
    Obstacles,
    chain_of,
    constants_for,
    obstacle_edges,
)
from mobman_ros.core.kernels.dynamics import actuator_torques, generalized_forces
from mobman_ros.core.kernels.footprint import footprint_hits, footprints_collide, overlap_depth
from mobman_ros.core.kernels.general import general_population
from mobman_ros.core.kernels.jit import AVAILABLE
from mobman_ros.core.kernels.paper import evaluate_population, via_rollout
from mobman_ros.core.kernels.platform import step_platforms


def warm_up() -> None:
    """Compile (or load from the cache) every kernel, on a tiny problem of each method
    evaluated and sampled through the compiled backend (so with the types planning uses)."""
    from mobman_ros.core.problem import PlanningProblem
    from mobman_ros.core.scenario import Scenario, StartState

    scenario = Scenario(
        waypoints=np.array([[2.0, 0.0, 1.0], [-2.0, 2.0, 2.0]]),
        duration=1.0,
        start=StartState(x=3.163, y=-0.581, heading=2.6779),
        via_points=3,
        output_dt=0.5,
        obstacles=(np.array([[30.0, 30.0], [31.0, 30.0], [31.0, 31.0]]),),
        method="paper",
    )
    for method in ("paper", "general"):
        problem = PlanningProblem(scenario.with_changes(method=method), backend="compiled")
        x = np.atleast_2d(0.5 * (problem.lower + problem.upper))
        problem.evaluate(x)
        problem.sample(x[0], np.linspace(0.0, scenario.duration, 3))
    chain = chain_of(problem.robot)
    states = np.zeros((1, 6))
    generalized_forces(chain, states, states, states)
    actuator_torques(chain, states, states, states)
    footprints_collide(np.zeros((1, 2)), np.zeros(1), 0.7, 0.5, obstacle_edges([]))
    # the GA's own kernels (kernels/ga.py), with the argument types a search passes
    genomes, flags = np.zeros((2, 4), np.uint8), np.ones(2, dtype=np.bool_)
    ga.decode_genomes(genomes, np.zeros(2), np.ones(2), 2)
    expected, counts = ga.remainder_counts(np.ones(3), 2, 3.0)
    ga.remainder_winners(expected, counts, np.arange(3), 2, 0.5)
    ga.cross_tails(genomes, flags[:1].copy(), np.ones(1, dtype=np.int64))
    ga.flip_bits(genomes, np.ones((2, 4)), 0.5)
    for graded in (True, False):
        ga.graded_fitness(np.ones(2), flags, flags, np.zeros(2), graded, 2.0, 0.5)
    ga.linear_scaled(np.ones(2), 1.0, 0.0)


__all__ = [
    "AVAILABLE",
    "HIT_FLOOR",
    "Chain",
    "Constants",
    "Obstacles",
    "actuator_torques",
    "chain_of",
    "constants_for",
    "draw_multiples",
    "evaluate_population",
    "footprint_hits",
    "footprints_collide",
    "general_population",
    "generalized_forces",
    "individual_key",
    "obstacle_edges",
    "overlap_depth",
    "step_platforms",
    "via_rollout",
    "warm_up",
    "wrap",
]
