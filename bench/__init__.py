"""Benchmarks of mobman_ros against what a user would use instead (issue 5): ``make bench``.

Not part of the test suite and not installed with the package. ``python -m bench`` runs
every row, prints one table and writes it as JSON (``runs/bench/results.json``):

1. planning time of the paper configuration (:mod:`bench.speed`);
2. the same GA driven one individual at a time, as a DEAP or PyGAD fitness function would;
3. the batched Newton-Euler against Pinocchio's RNEA (:mod:`bench.dynamics`);
4. solution quality at an equal evaluation budget against CMA-ES, DEAP's GA and random
   search (:mod:`bench.quality`);
5. end-to-end latency of the planner node (``bench/node_latency.py``, when present).

Ratios are measured in the same run: the machine is shared and absolute times drift.
"""
