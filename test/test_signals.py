"""mobman_ros.signals: SIGINT and SIGTERM as a flag or an exception, never a traceback."""

from __future__ import annotations

import os
import signal

import pytest

from mobman_ros.signals import Interrupted, StopSignals, exits_on_signals


@pytest.fixture
def restore_handlers():
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for signum, handler in saved.items():
        signal.signal(signum, handler)


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_command_ends_with_128_plus_the_signal_and_one_line(
    restore_handlers, capsys, signum, code
):
    @exits_on_signals
    def main() -> int:
        os.kill(os.getpid(), signum)
        for _ in range(1000):  # the handler runs within a few bytecodes
            pass
        return 0

    assert main() == code
    err = capsys.readouterr().err
    assert err.strip() == f"interrupted ({signal.Signals(signum).name})"


def test_a_command_leaves_handlers_it_finds_alone(restore_handlers):
    """The demo runs mobman-review's main in-process with its own handlers."""
    outer = StopSignals(raise_=True).install()

    @exits_on_signals
    def main() -> int:
        return 0

    assert main() == 0
    assert signal.getsignal(signal.SIGTERM) == outer._handle


def test_deferred_records_and_raise_mode_raises_outside(restore_handlers):
    signals = StopSignals(raise_=True).install()
    with signals.deferred():
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(1000):
            pass
    assert signals.requested and signals.exit_code == 143
    with pytest.raises(Interrupted) as raised:
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(1000):
            pass
    assert raised.value.exit_code == 130
    assert signals.exit_code == 143  # the first signal counts


def test_flag_mode_never_raises(restore_handlers):
    signals = StopSignals(raise_=False).install()
    os.kill(os.getpid(), signal.SIGINT)
    for _ in range(1000):
        pass
    assert signals.received == signal.SIGINT


def test_mobman_review_is_wrapped():
    from mobman_ros.review import cli

    assert cli.main.__wrapped__ is not None
