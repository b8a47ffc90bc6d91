"""Running a compiled population kernel on several cores (opt-in: MOBMAN_ROS_THREADS).

The compiled kernels (:mod:`mobman_ros.core.kernels`) evaluate a population one individual
at a time and release the GIL, so blocks of rows can run at once in threads: the result is
the single-threaded one to the bit (each individual's arithmetic is its own). On the 2 cores
of our reference machine two threads run the kernel 1.69 times faster and cut the median
request's wall time by about a fifth (109 to 84 to 103 ms: the rest of a request is serial;
README, Benchmarks 6e).

How many threads: :data:`THREADS_VARIABLE` (``MOBMAN_ROS_THREADS=2``); unset, one: the planner then
uses one core, as before this module, and leaves the others to the nodes beside it (with
the threads on by default, fresh-clone suite runs failed timing checks of the safety and
replan-storm stress tests: README, Benchmarks 6e).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

# Sets the threads a population evaluation may use (a positive integer); unset: one.
THREADS_VARIABLE = "MOBMAN_ROS_THREADS"
# Fewest rows worth a thread of their own: a thread's hand-off costs about 20 us, an
# individual of the general method 25 to 90 us (README, Benchmarks 2).
MIN_ROWS_PER_THREAD = 8

_pool: ThreadPoolExecutor | None = None
_pool_size = 0
_pool_pid = 0  # the process that made the pool: a forked child has none of its threads
_pool_lock = threading.Lock()

Arrays = tuple[np.ndarray, ...]


def usable_threads() -> int:
    """Threads a population evaluation may use: THREADS_VARIABLE, 1 when unset or not a
    positive integer."""
    given = os.environ.get(THREADS_VARIABLE, "").strip()
    try:
        return max(1, int(given)) if given else 1
    except ValueError:
        return 1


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
