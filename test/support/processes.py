"""Node processes for the tests: ``python -m module --ros-args ...``, output in a log file.

One :class:`NodeProcess` serves the node integration tests (test/nodes) and the hardening
tests (test/stress, which also read its memory and count lines in its log).

The demo has its own (:class:`mobman_ros.demo.processes.NodeProcess`) on purpose: it is made
for a person's terminal (its own session, SIGINT ignored until the node's handlers are in,
and a stop that re-sends SIGINT, then SIGTERM). A test sends one signal of its choosing and
checks what the node does with it, which a re-sent signal would hide.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STOP_TIMEOUT_S = 10.0  # a node that has not exited this long after the signal is killed


def node_environment(env: dict[str, str], repo_root: Path) -> dict[str, str]:
    """``env`` (a copy of it) for a node process: one BLAS thread (a numpy worker must not
    starve the executor of the 2 cores) and the source tree first on ``PYTHONPATH``."""
    env = dict(env)
    env["OPENBLAS_NUM_THREADS"] = "1"
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(repo_root), env.get("PYTHONPATH")]))
    return env


def script_result(
    code: str, *args: str, env: dict[str, str] | None = None, cwd: Path | None = None
) -> object:
    """Run ``python -c code args...`` (180 s at most) and return the JSON its last stdout
    line holds; fails with the end of its stderr when it exits non-zero."""
    done = subprocess.run(
        [sys.executable, "-c", code, *args],
        env=env,
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def clean_fastdds_shm() -> None:
    """SIGKILL leaves Fast DDS shared-memory segments behind; remove the orphaned ones."""
    fastdds = shutil.which("fastdds", path=str(Path(sys.executable).parent))
    if fastdds is not None:
        subprocess.run([fastdds, "shm", "clean"], capture_output=True, timeout=30, check=False)


class LogCounter:
    """Counts lines matching each of ``patterns`` in a growing log file, reading only what
    was appended since the last :meth:`update` (so polling it often stays cheap)."""

    def __init__(self, path: Path, patterns: dict[str, str], offset: int = 0) -> None:
        """Counts from byte ``offset`` of the file on."""
        self._path = path
        self._regexes = {k: re.compile(v) for k, v in patterns.items()}
        self._offset = offset
        self._partial = b""
        self.counts = dict.fromkeys(patterns, 0)

    def update(self) -> dict[str, int]:
        with open(self._path, "rb") as stream:
            stream.seek(self._offset)
            data = stream.read()
        self._offset += len(data)
        *lines, self._partial = (self._partial + data).split(b"\n")
        for raw in lines:
            line = raw.decode(errors="replace")
            for key, regex in self._regexes.items():
                if regex.search(line):
                    self.counts[key] += 1
        return self.counts


class NodeProcess:
    """One node started as ``python -m module --ros-args ...`` in ``cwd``, stdout and stderr
    in a temporary log file (``log_path``, kept after the test); ``domain_id`` is its ROS
    domain (``env["ROS_DOMAIN_ID"]``) and ``env`` its environment, for a second node in the
    same domain."""

    def __init__(
        self,
        module: str,
        ros_args: list[str],
        env: dict[str, str],
        cwd: Path,
        log_prefix: str = "",
    ) -> None:
        self.name = module.rsplit(".", 1)[-1]
        self.domain_id = int(env["ROS_DOMAIN_ID"])
        self.env = env
        fd, path = tempfile.mkstemp(prefix=f"{log_prefix}{self.name}_", suffix=".log")
        self.log_path = Path(path)
        self._log = os.fdopen(fd, "wb")
        self.process = subprocess.Popen(
            [sys.executable, "-m", module, "--ros-args", *ros_args],
            env=env,
            cwd=cwd,
            stdout=self._log,
            stderr=subprocess.STDOUT,
        )

    @property
    def pid(self) -> int:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.poll() is None

    def rss_mb(self) -> float:
        """Resident set size (MB) from /proc/<pid>/status."""
        text = Path(f"/proc/{self.pid}/status").read_text()
        return int(re.search(r"^VmRSS:\s+(\d+) kB", text, re.M).group(1)) / 1024.0

    def output(self) -> str:
        """Everything the node printed so far."""
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def count(self, pattern: str) -> int:
        """Lines of the log matching the regular expression ``pattern``."""
        regex = re.compile(pattern)
        return sum(1 for line in self.output().splitlines() if regex.search(line))

    def counter(self, patterns: dict[str, str]) -> LogCounter:
        """A :class:`LogCounter` of this node's log from its current end on."""
        self._log.flush()
        return LogCounter(self.log_path, patterns, offset=self.log_path.stat().st_size)

    def wait_for_line(self, pattern: str, timeout: float) -> bool:
        """True once a log line matches ``pattern``; False after ``timeout`` s or when the
        node has exited without one."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.count(pattern):
                return True
            if not self.alive():
                return False
            time.sleep(0.05)
        return False

    def stop(self, signum: int = signal.SIGINT) -> int | None:
        """Send ``signum`` once (when still running), SIGKILL after STOP_TIMEOUT_S; the exit
        code (negative: the signal that ended it)."""
        if self.alive():
            self.process.send_signal(signum)
            try:
                self.process.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(STOP_TIMEOUT_S)
        self._log.close()
        return self.process.returncode
