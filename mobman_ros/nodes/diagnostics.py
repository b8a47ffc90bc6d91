"""Reporting on ``/diagnostics`` and the log together, as both nodes do.

A status is published as a one-status DiagnosticArray (a :class:`Level`) and, unless
it is routine progress, logged at the matching severity.
"""

from __future__ import annotations

import functools
import traceback
from collections.abc import Callable
from typing import Any

from mobman_ros.nodes import conversions as cv
from mobman_ros.protocol.levels import Level


def log_line(logger: Any, level: Level, message: str) -> None:
    """Log at a diagnostic level's severity (one call site per severity: rclpy refuses a
    severity change at a call site)."""
    if level is Level.OK:
        logger.info(message)
    elif level is Level.WARN:
        logger.warning(message)
    else:
        logger.error(message)


def publish_status(
    publisher: Any,
    stamp_ns: int,
    name: str,
    level: Level,
    message: str,
    values: dict[str, Any],
    hardware_id: str,
) -> None:
    """Publish one DiagnosticStatus in a DiagnosticArray stamped ``stamp_ns``."""
    status = cv.diagnostic_status(name, level, message, values, hardware_id=hardware_id)
    publisher.publish(cv.diagnostic_array(stamp_ns, [status]))


def guarded(callback: Callable[..., Any], logger: Any) -> Callable[..., Any]:
    """``callback`` for an rclpy subscription, timer or service that logs an unexpected
    exception instead of letting it end ``executor.spin()`` (and the node). A service
    callback's response (its last argument) is returned with success False."""

    @functools.wraps(callback)
    def run(*args: Any) -> Any:
        try:
            return callback(*args)
        except Exception as exc:  # noqa: BLE001 - the node must stay up
            logger.error(f"{callback.__name__} failed: {exc!r}\n{traceback.format_exc()}")
            response = args[-1] if len(args) == 2 and hasattr(args[-1], "success") else None
            if response is not None:
                response.success = False
                response.message = f"internal error: {exc!r}"
            return response

    return run
