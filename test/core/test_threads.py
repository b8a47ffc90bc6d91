"""A population evaluated in row blocks on several threads gives the one-thread figures to
the bit, for both methods, and the thread count follows the environment and the affinity."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from mobman_ros.core import kernels, threads
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")


def _population(problem: PlanningProblem, rows: int, seed: int = 3) -> np.ndarray:
    """Rows in the search box and in a box three times wider (many invalid individuals)."""
    rng = np.random.default_rng(seed)
    span = problem.upper - problem.lower
    inside = problem.lower + span * rng.random((rows // 2, span.size))
    wide = problem.lower - span + 3 * span * rng.random((rows - rows // 2, span.size))
    if problem.general is None:
        return np.vstack((inside, wide))
    # the general method's random motions mostly collide: its neutral seeds, nudged, do not
    seeds = problem.general.initial_guesses()
    nudged = seeds[rng.integers(len(seeds), size=rows // 4)]
    nudged = nudged + 0.02 * span * rng.standard_normal(nudged.shape)
    return np.vstack((seeds, nudged, inside, wide))


@pytest.mark.parametrize("method", ["paper", "general"])
@pytest.mark.parametrize("count", [2, 3])
def test_row_blocks_give_the_one_thread_figures_to_the_bit(monkeypatch, method, count):
    name = "paper_obstacle" if method == "paper" else "paper_mixed"  # some valid individuals
    scenario = load_scenario(SCENARIOS / f"{name}.yaml").with_changes(method=method)
    problem = PlanningProblem(scenario, backend="compiled")
    x = _population(problem, 101)
    monkeypatch.setenv(threads.THREADS_VARIABLE, "1")
    alone = problem.evaluate(x)
    monkeypatch.setenv(threads.THREADS_VARIABLE, str(count))
    split = problem.evaluate(x)
    assert np.any(alone.valid) and not np.all(alone.valid)  # both kinds of individual
    for name, value in vars(alone).items():
        np.testing.assert_array_equal(getattr(split, name), value, err_msg=name)


def test_blocks_run_on_other_threads_in_row_order(monkeypatch):
    monkeypatch.setenv(threads.THREADS_VARIABLE, "3")
    seen: list[tuple[int, str]] = []

    def run(rows: np.ndarray) -> tuple[np.ndarray, ...]:
        seen.append((len(rows), threading.current_thread().name))
        return rows[:, 0] * 2.0, rows.sum(axis=1)

    x = np.arange(60.0).reshape(30, 2)
    doubled, sums = threads.by_row_blocks(run, x)
    np.testing.assert_array_equal(doubled, x[:, 0] * 2.0)
    np.testing.assert_array_equal(sums, x.sum(axis=1))
    assert sorted(size for size, _ in seen) == [10, 10, 10]
    names = {name for _, name in seen}
    assert threading.current_thread().name in names  # the caller runs the first block
    assert any(name.startswith("mobman-population") for name in names)  # the pool the rest


def test_thread_count_follows_the_context_then_the_environment_then_the_affinity(monkeypatch):
    monkeypatch.delenv(threads.THREADS_VARIABLE, raising=False)
    monkeypatch.setattr(threads.os, "sched_getaffinity", lambda pid: {0, 1, 5})
    assert threads.usable_threads() == 3  # every core this process may run on
    monkeypatch.setenv(threads.THREADS_VARIABLE, "2")
    assert threads.usable_threads() == 2
    for ignored in ("not a number", "0", "-2", ""):
        monkeypatch.setenv(threads.THREADS_VARIABLE, ignored)
        assert threads.usable_threads() == 3, ignored
    monkeypatch.setenv(threads.THREADS_VARIABLE, "2")
    with threads.using(1):  # the node's parameter wins over the environment
        assert threads.usable_threads() == 1
        with threads.using(0):  # 0: every core
            assert threads.usable_threads() == 3
        assert threads.usable_threads() == 1
    assert threads.usable_threads() == 2
    with pytest.raises(ValueError, match="integer >= 0"):
        with threads.using(-1):
            pass


def test_a_count_set_in_one_thread_leaves_the_others_alone(monkeypatch):
    monkeypatch.setenv(threads.THREADS_VARIABLE, "2")
    seen = []
    with threads.using(1):
        worker = threading.Thread(target=lambda: seen.append(threads.usable_threads()))
        worker.start()
        worker.join(60.0)
        assert threads.usable_threads() == 1
    assert seen == [2]


def test_too_few_rows_stay_on_the_calling_thread(monkeypatch):
    # too few rows for a second thread: the caller runs them all
    monkeypatch.setenv(threads.THREADS_VARIABLE, "2")
    names = []
    threads.by_row_blocks(
        lambda rows: (names.append(threading.current_thread().name), rows)[1:], np.zeros((9, 1))
    )
    assert names == [threading.current_thread().name]


def test_a_forked_child_gets_a_pool_of_its_own(monkeypatch):
    """A child forked after the pool was made has none of its threads: it makes a new one
    (else its blocks would wait for workers that do not exist)."""
    monkeypatch.setenv(threads.THREADS_VARIABLE, "2")
    x = np.arange(40.0).reshape(20, 2)
    threads.by_row_blocks(lambda rows: (rows[:, 0],), x)  # the parent's pool exists
    pid = os.fork()
    if pid == 0:  # the child: exit 0 only if the split evaluation completes and is right
        try:
            (out,) = threads.by_row_blocks(lambda rows: (rows[:, 0],), x)
            os._exit(0 if np.array_equal(out, x[:, 0]) else 1)
        finally:
            os._exit(2)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            assert os.waitstatus_to_exitcode(status) == 0
            return
        time.sleep(0.05)
    os.kill(pid, 9)
    pytest.fail("the forked child's split evaluation did not finish in 60 s")
