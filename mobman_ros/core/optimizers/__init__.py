"""Optimizers over bounded real parameters: the paper's GA (section 4), the general method's
seeded CMA-ES (:mod:`.cmaes`) and random search.

They know nothing of the robot: see :mod:`.base` for the :class:`Objective` interface.
Every entry of :data:`OPTIMIZERS` can be called as
``run(objective, *, on_generation=None, should_stop=None)`` with its own defaults;
``run_genetic`` and ``run_seeded_cmaes`` take a :class:`GeneticSettings` as second argument
(the CMA-ES its budget and seed), ``run_random_search``
keyword options (``evaluations``, ``batch_size``, ``seed``).
"""

from collections.abc import Callable

from mobman_ros.core.optimizers.base import (
    Candidate,
    Evaluation,
    GenerationRecord,
    Objective,
    OptimizerResult,
    cost_ceiling,
    penalised_cost,
)
from mobman_ros.core.optimizers.cmaes import run_seeded_cmaes
from mobman_ros.core.optimizers.genetic import (
    GeneticSettings,
    run_genetic,
    stochastic_remainder_selection,
)
from mobman_ros.core.optimizers.random_search import run_random_search

OPTIMIZERS: dict[str, Callable[..., OptimizerResult]] = {
    "genetic": run_genetic,
    "cmaes": run_seeded_cmaes,
    "random": run_random_search,
}

__all__ = [
    "OPTIMIZERS",
    "Candidate",
    "Evaluation",
    "GenerationRecord",
    "GeneticSettings",
    "Objective",
    "OptimizerResult",
    "cost_ceiling",
    "penalised_cost",
    "run_genetic",
    "run_random_search",
    "run_seeded_cmaes",
    "stochastic_remainder_selection",
]
