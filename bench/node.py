"""Row 5: end-to-end latency of the planner node, measured by ``bench/node_latency.py``.

That script belongs to the node work; this runner only starts it in its own process
(``python -m bench.node_latency``), with a time limit, and keeps what it prints: the last
line when it is a JSON object (its figures), else the tail of its output.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).with_name("node_latency.py")


def measure(timeout_s: float = 300.0) -> dict[str, object]:
    if not SCRIPT.exists():
        return {"available": False, "reason": "not available yet (bench/node_latency.py missing)"}
    try:
        done = subprocess.run(
            [sys.executable, "-m", "bench.node_latency"],
            cwd=SCRIPT.parents[1],
            capture_output=True,
            text=True,
            timeout=timeout_s,
        )
    except subprocess.TimeoutExpired:
        return {"available": False, "reason": f"bench/node_latency.py ran over {timeout_s:.0f} s"}
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    figures: object = None
    if lines:
        try:
            figures = json.loads(lines[-1])
        except json.JSONDecodeError:
            figures = None
    result: dict[str, object] = {"available": done.returncode == 0, "exit_code": done.returncode}
    if isinstance(figures, dict):
        result["figures"] = figures
    result["output_tail"] = "\n".join(lines[-15:])
    if done.returncode != 0:
        result["stderr_tail"] = "\n".join(done.stderr.splitlines()[-15:])
    return result
