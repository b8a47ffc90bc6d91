"""Test-wide ROS environment and shared fixtures.

At import (before any test module imports rclpy) this process gets:
- `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`: no multicast off this machine;
- its own `ROS_DOMAIN_ID` (an inherited value is overridden), leased like every domain it
  hands out: a domain is taken only with an exclusive lock on its file in
  `$TMPDIR/mobman_ros_domains/`, held until this process ends, so pytest runs side by side
  (other engineers, CI, `make test` twice, `make test-repeat`) never share one. The search
  starts at a PID-derived domain (scrambled by an odd multiplier) so that runs rarely probe
  the same locks;
- no `ROS_LOCALHOST_ONLY` (deprecated) and no `RMW_IMPLEMENTATION` (only rmw_fastrtps_cpp is
  installed; any other value makes rcl fail);
- mobman's Fast DDS profile (`mobman_ros/nodes/dds_profile.py`: reliable writers' heartbeat
  every 0.1 s), as every node sets it, unless the environment names a profile file;
- `ROS_LOG_DIR`: kept if set (the Makefile points it at .ros_log/), else a fresh temp dir,
  so nothing writes to ~/.ros/log.

Fixtures: `repo_root`, `config_dir`, `ros_env` (environment for a child process, with a fresh
domain per test) and `make_ros_env` (the factory behind it).
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import pytest

from mobman_ros.nodes import dds_profile

DOMAIN_MIN = 1  # 0 is everyone's default domain: keep tests off it.
DOMAIN_MAX = 232  # Fast DDS: 233 gives "Calculated port number is too high".
_DOMAIN_COUNT = DOMAIN_MAX - DOMAIN_MIN + 1
_PID_SCRAMBLE = 89  # coprime to 232, so the map PID -> base domain is a permutation mod 232

_domain_base = (os.getpid() * _PID_SCRAMBLE) % _DOMAIN_COUNT
_domain_next = 0
_LEASE_DIR = Path(tempfile.gettempdir()) / "mobman_ros_domains"
_leases: list[int] = []  # open lock files: a lease lasts as long as this process
LEASED_DOMAINS: list[int] = []  # every domain this process holds, in the order leased


def _next_domain_id() -> int:
    """Next ROS domain of this process, leased: the first from the PID-derived one on whose
    lock file this process gets an exclusive lock (a domain another test process holds is
    skipped). Distinct for the first 232 calls of all processes together."""
    global _domain_next
    _LEASE_DIR.mkdir(exist_ok=True)
    for _ in range(_DOMAIN_COUNT):
        domain = DOMAIN_MIN + (_domain_base + _domain_next) % _DOMAIN_COUNT
        _domain_next += 1
        fd = os.open(_LEASE_DIR / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        _leases.append(fd)
        LEASED_DOMAINS.append(domain)
        return domain
    raise RuntimeError(f"every ROS domain {DOMAIN_MIN}..{DOMAIN_MAX} is leased")


os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(_next_domain_id())
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ.pop("RMW_IMPLEMENTATION", None)
dds_profile.use_default()
if not os.environ.get("ROS_LOG_DIR"):
    os.environ["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="mobman_ros_log_")

REPO_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """Absolute path of the repository (the folder holding package.xml)."""
    return REPO_ROOT


@pytest.fixture(scope="session")
def config_dir(repo_root: Path) -> Path:
    """The source tree's config/ folder (YAML defaults and config/scenarios/). Tests read
    config from here: the editable install does not put it under share/."""
    return repo_root / "config"


@pytest.fixture(scope="session")
def make_ros_env() -> Callable[[], dict[str, str]]:
    """Factory: each call returns a copy of os.environ with a ROS_DOMAIN_ID not yet handed
    out in this process (and not this process's own), for starting ROS child processes.

    The copy keeps LD_LIBRARY_PATH and the wheel bootstrapper's guard variable together
    (dropping only one of them breaks `import rclpy` in the child)."""

    def make() -> dict[str, str]:
        env = dict(os.environ)
        env["ROS_DOMAIN_ID"] = str(_next_domain_id())
        return env

    return make


@pytest.fixture
def ros_env(make_ros_env: Callable[[], dict[str, str]]) -> dict[str, str]:
    """Environment for the ROS processes one test starts (pass as `env=` to subprocess):
    a fresh ROS_DOMAIN_ID for this test, so its nodes see only each other."""
    return make_ros_env()


# What a clean shutdown never prints (issue 11), in a process's output or its log.
SHUTDOWN_FAILURES = (
    "Traceback",
    "RCLError",
    "ExternalShutdownException",
    "guard_condition.c",
    "never retrieved",
)


@pytest.fixture(scope="session")
def shutdown_failures() -> Callable[..., list[str]]:
    """``(text, *extra) -> [failure strings found in text]`` (SHUTDOWN_FAILURES + extra)."""

    def found(text: str, *extra: str) -> list[str]:
        return [f for f in (*SHUTDOWN_FAILURES, *extra) if f in text]

    return found
