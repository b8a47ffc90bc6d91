"""Offline command-line tools: ``mobman-plan`` and ``mobman-paper-table``.

Both report bad input as ONE line ``<prog>: error: <what is wrong>`` on stderr and exit 2,
never a traceback; :class:`OneLineArgumentParser` and :func:`finite_non_negative` give the
argument side of that contract.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import NoReturn

USAGE_ERROR = 2  # exit status of bad input (argparse's convention)


class UsageError(Exception):
    """Bad command-line input; the message is the one line to print."""


class OneLineArgumentParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors raise :class:`UsageError` instead of printing usage.

    The caller prints ``<prog>: error: <message>`` and exits 2, so every bad input
    (arguments or files) looks the same: one line on stderr.
    """

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def finite_non_negative(text: str) -> float:
    """argparse type: a finite number >= 0 (a cost weight)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return value


def _integer_at_least(text: str, minimum: int) -> int:
    try:
        value = int(text)
    except ValueError:
        value = minimum - 1
    if value < minimum:
        raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}")
    return value


def non_negative_int(text: str) -> int:
    """argparse type: an integer >= 0 (a seed)."""
    return _integer_at_least(text, 0)


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (a count)."""
    return _integer_at_least(text, 1)


def one_line(message: object) -> str:
    """The message on a single line (newlines folded), for ``<prog>: error: ...``."""
    return " ".join(str(message).split())


def fail(prog: str, message: object) -> int:
    """Print ``<prog>: error: <message>`` to stderr; return the usage-error status 2."""
    print(f"{prog}: error: {one_line(message)}", file=sys.stderr)
    return USAGE_ERROR
