"""`make demo`: the paper's obstacle scenario through the ROS nodes, recorded and reviewed.

Starts the recorder, the planner and the fake robot as separate processes (loopback DDS),
publishes the paper's obstacle and path, lets the robot execute, publishes a second path
mid-execution (topic-driven replanning with a handover in motion), waits for the end, stops
every process cleanly (the recorder last, so the bag is complete), reviews the bag and prints
where the bag and figures are, with the review's summary. Ctrl-C (SIGINT) or SIGTERM at any
point stops all processes, leaves a finished bag, and the demo exits 130 (143 for SIGTERM).
"""

from __future__ import annotations

from mobman_ros.signals import Interrupted, StopSignals

# Installed before the heavy imports below when run as a program: a signal while they load
# is recorded (no KeyboardInterrupt traceback) and main() ends at once with 130 or 143.
SIGNALS = StopSignals(raise_=False)
if __name__ == "__main__":
    SIGNALS.install()

import argparse  # noqa: E402
import os  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from mobman_ros.core.scenario import load_scenario  # noqa: E402
from mobman_ros.demo.processes import NodeProcess, demo_environment  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SCENARIO = REPO / "config" / "scenarios" / "paper_obstacle.yaml"
# The second path, published while the first plan runs: from wherever the arm is at the
# handover, on to a point beyond the first path's end, clear of the obstacle.
SECOND_PATH = np.array([[-2.4, 2.6, 1.6]])


def main(argv: list[str] | None = None) -> int:
    """Run the demo; exit status 0 when both plans were executed, 130 after SIGINT, 143
    after SIGTERM (mobman_ros/signals.py), 1 otherwise. After a signal every node is stopped
    and the bag finished and reviewed, unless a second signal cuts the review short."""
    signals = SIGNALS.install()  # again: when main() is called without running the module
    signals.raise_ = True
    try:
        if signals.requested:
            raise Interrupted(signals.received)
        return _main(argv, signals)
    except Interrupted as exc:  # a signal before the nodes started, or during the review
        print(f"\ninterrupted ({exc})", flush=True)
        return signals.exit_code or exc.exit_code
    finally:
        signals.ignore()


def _main(argv: list[str] | None, signals: StopSignals) -> int:
    parser = argparse.ArgumentParser(prog="mobman-demo", description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=REPO / "runs")
    parser.add_argument(
        "--replan-after",
        type=float,
        default=2.0,
        help="seconds into the first execution to publish the second path",
    )
    parser.add_argument("--timeout", type=float, default=60.0, help="give up after this, s")
    args = parser.parse_args(argv)
    started = time.monotonic()
    output_dir = args.output_dir.resolve()
    output_dir.mkdir(parents=True, exist_ok=True)
    bag_name = time.strftime("demo_%Y%m%d_%H%M%S")
    log_dir = output_dir / f"{bag_name}_logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    env = demo_environment(log_dir)
    os.environ.update(
        {k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "ROS_LOG_DIR")}
    )
    scenario = load_scenario(SCENARIO)
    nodes: list[NodeProcess] = []
    outcome = 1
    try:
        with signals.deferred():  # every process started is in `nodes`, so it gets stopped
            for name, module, ros_args in (
                (
                    "recorder",
                    "mobman_ros.nodes.recorder_node",
                    ["-p", f"output_dir:={output_dir}", "-p", f"bag_name:={bag_name}"],
                ),
                (
                    "planner",
                    "mobman_ros.nodes.planner_node",
                    ["--params-file", str(REPO / "config" / "planner.yaml")],
                ),
                (
                    "fake_robot",
                    "mobman_ros.nodes.fake_robot_node",
                    ["--params-file", str(REPO / "config" / "fake_robot.yaml")],
                ),
            ):
                if signals.requested:
                    break
                nodes.append(NodeProcess.start(name, module, ros_args, env, log_dir))
        if signals.requested:
            raise Interrupted(signals.received)
        print(f"mobman demo: domain {env['ROS_DOMAIN_ID']}, logs in {log_dir}", flush=True)
        outcome = _run(scenario, nodes, args, started, signals)
    except Interrupted as exc:
        print(f"\ninterrupted ({exc}): stopping the nodes", flush=True)
        outcome = exc.exit_code
    finally:
        with signals.deferred():  # the recorder last: it sees everything
            for node in sorted(nodes, key=lambda n: n.name == "recorder"):
                code = node.stop()
                if code != 0:
                    print(f"{node.name} exited with {code}; see {node.log_path}", flush=True)
    if signals.requested:
        outcome = signals.exit_code
    bag_dir = output_dir / bag_name
    if not bag_dir.is_dir():
        print(f"no bag was written; see {log_dir}", flush=True)
        return outcome or 1
    from mobman_ros.review.cli import main as review

    if review([str(bag_dir), "--out", str(bag_dir / "review")]) != 0:
        outcome = outcome or 1
    print(f"\ndemo finished in {time.monotonic() - started:.1f} s", flush=True)
    print(f"bag:     {bag_dir}", flush=True)
    print(f"figures: {bag_dir / 'review'}", flush=True)
    print(f"logs:    {log_dir}", flush=True)
    return outcome


def _run(
    scenario,
    nodes: list[NodeProcess],
    args: argparse.Namespace,
    started: float,
    signals: StopSignals,
) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from mobman_ros.demo.driver import DemoDriver
    from mobman_ros.nodes import dds_profile

    dds_profile.use_default()  # as the nodes: its path and stop requests are repaired fast

    # rclpy's handlers would shut the context down under spin_once (ExternalShutdownException)
    with signals.deferred():  # a signal here is seen by the first spin_until
        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        driver = DemoDriver()
        executor = SingleThreadedExecutor()
        executor.add_node(driver)
    progress = _Progress()
    try:
        deadline = started + args.timeout

        def spin_until(condition, what: str) -> None:
            while not condition():
                if signals.requested:
                    raise Interrupted(signals.received)
                executor.spin_once(timeout_sec=0.05)
                progress.show(driver.state.progress, nodes)
                dead = [n.name for n in nodes if not n.running()]
                if dead:
                    raise RuntimeError(f"{', '.join(dead)} stopped while {what}")
                if time.monotonic() > deadline:
                    raise TimeoutError(f"timed out while {what}")

        spin_until(driver.ready, "waiting for the nodes")
        for k, polygon in enumerate(scenario.obstacles):
            driver.publish_obstacle(polygon, k + 1)
        settle = time.monotonic() + 0.5
        spin_until(lambda: time.monotonic() > settle, "publishing the obstacle")
        driver.publish_path(scenario.waypoints)
        spin_until(lambda: len(driver.state.published) >= 1, "planning the paper path")
        first = driver.state.published[0]["plan"]
        spin_until(
            lambda: driver.state.executing_since.get(first, 0.0) >= args.replan_after,
            "executing the first plan",
        )
        driver.publish_path(SECOND_PATH)
        spin_until(lambda: len(driver.state.published) >= 2, "replanning")
        second = driver.state.published[1]["plan"]
        spin_until(lambda: second in driver.state.done_plans, "executing the second plan")
        progress.show("both plans executed; stopping the nodes", nodes, final=True)
        return 0 if not driver.state.errors else 1
    except (RuntimeError, TimeoutError) as exc:
        progress.show(f"stopped: {exc}", nodes, final=True)
        return 1
    finally:
        with signals.deferred():
            for error in driver.state.errors:
                print(f"planner error: {error}", flush=True)
            executor.shutdown()
            driver.destroy_node()
            rclpy.try_shutdown()


class _Progress:
    """One status line, rewritten in place on a terminal, printed on change otherwise."""

    def __init__(self) -> None:
        self._last = ""
        self._tty = sys.stdout.isatty()

    def show(self, text: str, nodes: list[NodeProcess], final: bool = False) -> None:
        line = f"[{'recording' if nodes[0].running() else 'not recording'}] {text}"
        if line == self._last and not final:
            return
        self._last = line
        if self._tty:
            print("\r" + line.ljust(100)[:100], end="\n" if final else "", flush=True)
        else:
            print(line, flush=True)


if __name__ == "__main__":
    sys.exit(main())
