"""The Jazzy run idiom shared by the node executables (STYLE.md): init, spin, shut down."""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
import rclpy.logging
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node

from mobman_ros.core.errors import PlanningInputError


def run_node(
    make_node: Callable[[], Node],
    make_executor: Callable[[], Executor],
    name: str,
    args: list[str] | None = None,
) -> None:
    """Init rclpy, build the node and spin it until SIGINT/SIGTERM, then shut down cleanly.

    Invalid parameters (a PlanningInputError while building the node) end the process with
    one FATAL log line and exit code 2.
    """
    rclpy.init(args=args)
    try:
        node = make_node()
    except PlanningInputError as exc:
        rclpy.logging.get_logger(name).fatal(f"invalid parameters: {exc}")
        rclpy.try_shutdown()
        sys.exit(2)
    executor = make_executor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
