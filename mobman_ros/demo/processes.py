"""Start and stop the demo's node processes (no `ros2 launch` on PyPI: plain subprocesses)."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

RESEND_S = 0.5  # stop() repeats its signal this often while the node runs


def demo_environment(log_dir: Path) -> dict[str, str]:
    """Environment for the demo's processes: loopback-only discovery, one domain for the run.

    ROS_DOMAIN_ID is kept when set, else derived from this process's PID (1..232), so two
    demos side by side do not see each other.
    """
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("ROS_DOMAIN_ID", str(1 + (os.getpid() * 89) % 232))
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.pop("RMW_IMPLEMENTATION", None)
    env["ROS_LOG_DIR"] = str(log_dir)
    env["OPENBLAS_NUM_THREADS"] = "1"
    env["PYTHONUNBUFFERED"] = "1"
    return env


@dataclass
class NodeProcess:
    """One node started as `python -m module --ros-args ...`, its output in a log file."""

    name: str
    process: subprocess.Popen
    log_path: Path

    @classmethod
    def start(
        cls, name: str, module: str, ros_args: list[str], env: dict[str, str], log_dir: Path
    ) -> NodeProcess:
        log_path = log_dir / f"{name}.log"
        log = log_path.open("wb")
        process = subprocess.Popen(
            [sys.executable, "-m", module, "--ros-args", *ros_args],
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,  # a terminal Ctrl-C reaches the demo only; it stops these
            # SIGINT ignored until the node installs its handlers (run_node): a SIGINT while
            # it still imports is lost instead of a KeyboardInterrupt traceback; stop() resends
            preexec_fn=_ignore_sigint,
        )
        log.close()
        return cls(name, process, log_path)

    def running(self) -> bool:
        return self.process.poll() is None

    def stop(self, timeout_s: float = 10.0) -> int:
        """SIGINT (again every RESEND_S, in case the node was still starting), then SIGTERM,
        then SIGKILL if it will not stop; returns the exit code (0: it stopped cleanly)."""
        for sig, wait in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            deadline = time.monotonic() + wait
            sent = -math.inf
            while self.running() and time.monotonic() < deadline:
                if time.monotonic() - sent >= RESEND_S:
                    self.process.send_signal(sig)
                    sent = time.monotonic()
                time.sleep(0.05)
            if not self.running():
                break
        return self.process.wait()


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
