"""The Jazzy run idiom shared by the node executables (STYLE.md): init, spin, shut down.

Shutdown order (mobman_ros/signals.py): SIGINT or SIGTERM only set a flag; the spin loop
sees it within ``SPIN_PERIOD_S``, then ``before_destroy`` runs (the recorder finishes its
bag), ``destroy_node`` stops the node's worker threads (they may still publish: the context
is alive), and only then is the context shut down. rclpy installs no signal handlers of its
own, so nothing shuts the context down under a running thread.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import time
from collections.abc import Callable

import rclpy
import rclpy.logging
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from mobman_ros.core.errors import PlanningInputError
from mobman_ros.nodes import dds_profile
from mobman_ros.signals import StopSignals

# How often the spin loop looks at the stop flag (a Python signal handler runs only when the
# main thread is back in Python, i.e. when a wait for callbacks returns), s.
SPIN_PERIOD_S = 0.1
CALLBACK_WAIT_S = 5.0  # for callbacks still running in a MultiThreadedExecutor's pool, s
# From the stop signal to the end of the shutdown, at most (a hang in DDS destruction is then
# reported with every thread's stack and exit status 1 instead of hanging forever), s.
SHUTDOWN_WATCHDOG_S = 15.0


def run_node(
    make_node: Callable[[], Node],
    make_executor: Callable[[], Executor],
    name: str,
    args: list[str] | None = None,
    before_destroy: Callable[[Node], None] | None = None,
) -> None:
    """Init rclpy, build the node and spin it until SIGINT/SIGTERM, then shut down cleanly
    (exit status 0).

    Invalid parameters (a PlanningInputError while building the node) end the process with
    one FATAL log line and exit code 2.
    """
    dds_profile.use_default()  # before rclpy.init creates the participant
    stop = StopSignals(raise_=False).install()
    # SIGUSR1 prints every thread's Python stack to stderr: what a hung node is waiting on.
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node: Node | None = None
    executor: Executor | None = None
    try:
        try:
            node = make_node()
        except PlanningInputError as exc:
            rclpy.logging.get_logger(name).fatal(f"invalid parameters: {exc}")
            rclpy.try_shutdown()
            sys.exit(2)
        executor = make_executor()
        executor.add_node(node)
        while not stop.requested and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # only when something else shut the context down or raised KeyboardInterrupt
    finally:
        faulthandler.dump_traceback_later(SHUTDOWN_WATCHDOG_S, exit=True)
        with stop.deferred():
            if stop.received is not None:
                rclpy.logging.get_logger(name).info(
                    f"{signal.Signals(stop.received).name}: shutting down"
                )
            if node is not None and before_destroy is not None:
                before_destroy(node)
            if executor is not None:
                _wait_for_callbacks(executor, CALLBACK_WAIT_S)
                executor.shutdown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
            stop.ignore()
    _exit_now(0)


def _exit_now(code: int) -> None:
    """End the process at once, after a complete shutdown: the node, the executor and the
    context are gone and every log line is flushed. What interpreter teardown would add is
    the DDS library's static destructors, a known place of rare hangs at exit (e.g.
    eProsima/Fast-DDS#235); an idle fake robot once ran on 20 s after SIGINT in CI."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _wait_for_callbacks(executor: Executor, timeout_s: float) -> None:
    """Wait for the callbacks an executor has dispatched and not finished: a
    MultiThreadedExecutor hands them to its thread pool, where they may not even have
    started when spin_once returns. rclpy 7.1's ``Executor.shutdown`` does not wait for them
    (it tests ``_is_shutdown`` right after setting it), and a callback that runs after the
    node is destroyed fails ("cannot use Destroyable because destruction was requested",
    printed as "The following exception was never retrieved")."""
    deadline = time.monotonic() + timeout_s
    for task in list(getattr(executor, "_futures", ())):  # MultiThreadedExecutor's tasks
        while not task.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        if task.done():
            task.exception()  # fetched: a failed callback was already logged by its guard
    tracker = getattr(executor, "_work_tracker", None)
    if tracker is not None:
        tracker.wait(max(0.0, deadline - time.monotonic()))
