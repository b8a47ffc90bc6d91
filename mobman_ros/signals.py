"""SIGINT and SIGTERM for every mobman process: a clean stop, never a traceback.

rclpy's own handlers (installed by ``rclpy.init`` by default) shut the context down inside
the signal handler, before anything else runs: a worker thread still planning then fails
to publish (``RCLError: publisher's context is invalid``) and an executor raises
``ExternalShutdownException`` wherever it happens to be. So no mobman process lets rclpy
install them (``rclpy.init(signal_handler_options=SignalHandlerOptions.NO)``) and uses
:class:`StopSignals` instead, installed before ``rclpy.init``:

- the nodes (:func:`mobman_ros.nodes.lifecycle.run_node`) use it as a flag: the spin loop
  sees it within one spin period, stops the workers, destroys the node, then shuts the
  context down; they exit 0;
- the demo and ``mobman-review`` use it as an exception (:class:`Interrupted`, raised in
  the main thread) and exit ``128 + signal``: 130 for SIGINT, 143 for SIGTERM. Code that
  must not be cut short (stopping the node processes, finishing a bag) runs inside
  :meth:`StopSignals.deferred`: a signal there is only recorded.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import wraps
from types import FrameType

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):  # noqa: N818 - like KeyboardInterrupt, not an error
    """SIGINT or SIGTERM arrived; ``exit_code`` is 128 + the signal number."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


class StopSignals:
    """Handlers for SIGINT and SIGTERM that record the first signal, and raise
    :class:`Interrupted` when ``raise_`` (except inside :meth:`deferred`)."""

    def __init__(self, raise_: bool) -> None:
        self.raise_ = raise_
        self.received: int | None = None
        self._deferred = 0

    def install(self) -> StopSignals:
        """Install the handlers (main thread only); returns self."""
        for signum in STOP_SIGNALS:
            signal.signal(signum, self._handle)
        return self

    @property
    def requested(self) -> bool:
        return self.received is not None

    @property
    def exit_code(self) -> int | None:
        """128 + the first signal received, or None."""
        return None if self.received is None else 128 + self.received

    @contextmanager
    def deferred(self) -> Iterator[None]:
        """Within this block a signal is recorded, never raised."""
        self._deferred += 1
        try:
            yield
        finally:
            self._deferred -= 1

    def ignore(self) -> None:
        """Ignore both signals from now on: for the very end of a process, so that a signal
        repeated while Python finalizes (which restores the default action of every signal
        that has a Python handler) cannot kill it with status -2 or -15."""
        for signum in STOP_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)

    def _handle(self, signum: int, _frame: FrameType | None) -> None:
        if self.received is None:
            self.received = signum
        if self.raise_ and self._deferred == 0:
            raise Interrupted(signum)


def exits_on_signals(main: Callable[..., int]) -> Callable[..., int]:
    """Decorate a command-line ``main``: SIGINT or SIGTERM end it with one line on stderr and
    exit status 130 or 143, no traceback. When the process already has handlers of its own
    (the demo calls ``mobman-review``'s main in-process) they are left alone."""

    @wraps(main)
    def wrapper(*args, **kwargs) -> int:
        own = signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
        if own or threading.current_thread() is not threading.main_thread():
            return main(*args, **kwargs)
        StopSignals(raise_=True).install()
        try:
            return main(*args, **kwargs)
        except Interrupted as exc:
            print(f"interrupted ({exc})", file=sys.stderr, flush=True)
            return exc.exit_code
        finally:
            for signum in STOP_SIGNALS:
                signal.signal(
                    signum,
                    signal.SIG_DFL if signum == signal.SIGTERM else signal.default_int_handler,
                )

    return wrapper
