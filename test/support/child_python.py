"""Python run in a fresh interpreter, for what a test process cannot show about itself: which
modules an import loads, what a child process's environment gives it."""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path


def run_python(
    code: str,
    *,
    timeout: float,
    cwd: Path | None = None,
    env: Mapping[str, str] | None = None,
) -> str:
    """The standard output of ``python -c code`` (this interpreter), which must exit 0 (an
    AssertionError showing its standard error otherwise)."""
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert result.returncode == 0, result.stderr
    return result.stdout


def ros_modules_loaded_by(modules: Sequence[str], cwd: Path) -> list[str]:
    """The ROS modules (``rclpy``, ``*_msgs``, ``*_srvs``, ``*_interfaces`` and theirs) that
    a fresh interpreter in ``cwd`` has loaded after importing ``modules``, sorted."""
    code = (
        "import importlib, sys\n"
        f"for m in {list(modules)!r}: importlib.import_module(m)\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy'"
        " or m.split('.')[0].endswith(('_msgs', '_srvs', '_interfaces'))))\n"
    )
    return ast.literal_eval(run_python(code, cwd=cwd, timeout=120).strip())
