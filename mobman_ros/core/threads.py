"""Running a compiled population kernel on several cores.

The compiled kernels (:mod:`mobman_ros.core.kernels`) evaluate a population one individual
at a time and release the GIL, so blocks of rows can run at once in threads: the result is
the single-threaded one to the bit (each individual's arithmetic is its own). On the 2 cores
of our reference machine two threads run the kernel 1.69 times faster and cut the median
request's wall time by about a fifth (README, Benchmarks 6e and 6f).

How many threads, the first that is set of: :func:`using` (the calling thread's context: the
planner node's ``planning_threads`` parameter, default 1, so that the node leaves the other
cores to the robot's controller and the nodes beside it), :data:`THREADS_VARIABLE`
(``MOBMAN_ROS_THREADS=2``), and the cores this process may run on
(``os.sched_getaffinity``): a planning library or ``mobman-plan`` uses every core it is
given, a run pinned to one core (``taskset -c 1``, the benchmark's one-core rows) one.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from contextvars import ContextVar

import numpy as np

# Sets the threads a population evaluation may use (a positive integer); unset: every core.
THREADS_VARIABLE = "MOBMAN_ROS_THREADS"
# Fewest rows worth a thread of their own: a thread's hand-off costs about 20 us, an
# individual of the general method 25 to 90 us (README, Benchmarks 2).
MIN_ROWS_PER_THREAD = 8

_pool: ThreadPoolExecutor | None = None
_pool_size = 0
_pool_pid = 0  # the process that made the pool: a forked child has none of its threads
_pool_lock = threading.Lock()

# The count :func:`using` set for this thread's context (None: not set there).
_requested: ContextVar[int | None] = ContextVar("mobman_ros_threads", default=None)

Arrays = tuple[np.ndarray, ...]


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity)."""
    return max(1, len(os.sched_getaffinity(0)))


def usable_threads() -> int:
    """Threads a population evaluation may use: :func:`using`'s count in this context, else
    THREADS_VARIABLE (a positive integer; anything else is ignored), else
    :func:`available_cores`."""
    requested = _requested.get()
    if requested is not None:
        return requested
    given = os.environ.get(THREADS_VARIABLE, "").strip()
    if given.isdigit() and int(given) > 0:
        return int(given)
    return available_cores()


@contextmanager
def using(count: int) -> Iterator[None]:
    """Population evaluations in this thread's context use ``count`` threads (0: every core
    this process may run on) until the block ends."""
    if isinstance(count, bool) or not isinstance(count, int) or count < 0:
        raise ValueError(f"a thread count must be an integer >= 0, got {count!r}")
    token = _requested.set(count if count > 0 else available_cores())
    try:
        yield
    finally:
        _requested.reset(token)


def _workers(count: int) -> ThreadPoolExecutor:
    """The shared pool, with at least ``count`` workers (made on first use)."""
    global _pool, _pool_size, _pool_pid
    with _pool_lock:
        if _pool is None or _pool_size < count or _pool_pid != os.getpid():
            old = _pool if _pool_pid == os.getpid() else None
            _pool = ThreadPoolExecutor(max_workers=count, thread_name_prefix="mobman-population")
            _pool_size, _pool_pid = count, os.getpid()
            if old is not None:
                old.shutdown(wait=False)
        return _pool


def by_row_blocks(run: Callable[[np.ndarray], Arrays], x: np.ndarray) -> Arrays:
    """``run(x)`` for a population x (P, D), with x's rows split into contiguous blocks run
    at once (one on the calling thread): the per-row arrays of every block, concatenated in
    order. ``run`` must release the GIL and treat its rows independently."""
    threads = min(usable_threads(), len(x) // MIN_ROWS_PER_THREAD)
    if threads <= 1:
        return run(x)
    blocks = [np.ascontiguousarray(b) for b in np.array_split(x, threads)]
    pool = _workers(threads - 1)
    others = [pool.submit(run, block) for block in blocks[1:]]
    parts = [run(blocks[0])] + [future.result() for future in others]
    return tuple(np.concatenate(arrays) for arrays in zip(*parts, strict=True))
