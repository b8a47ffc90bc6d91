"""Stop plans on the paper plan: how long they take to compute, how long they last.

``python -m bench.stop_timing``: plans the paper's mixed scenario, then makes the stop
(:func:`mobman_ros.core.stopping.stop_plan`, 90 % of the torque bounds) from 49 start times
0.1 to 4.9 s and prints the wall time per stop (median, max), the stop durations, the plan
time they cover and the platform's peak speed. Figures for msg_docs/safety.md.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.scenario import load_scenario
from mobman_ros.core.stopping import stop_plan

SCENARIO = Path(__file__).resolve().parent.parent / "config" / "scenarios" / "paper_mixed.yaml"


def main() -> None:
    scenario = load_scenario(SCENARIO)
    plan = plan_scenario(scenario).plan
    starts = np.linspace(0.1, 4.9, 49)
    walls, durations, covered = [], [], []
    for t0 in starts:
        started = time.perf_counter()
        stop = stop_plan(plan, scenario.robot, t0, scenario.output_dt, 0.9)
        walls.append(time.perf_counter() - started)
        durations.append(stop.duration)
        covered.append(stop.path_time_at_rest - t0)
    walls_ms = 1e3 * np.array(walls)
    speed = np.hypot(plan.qd[:, 0], plan.qd[:, 1]).max()
    print(
        f"stop_plan over {starts.size} start times: median {np.median(walls_ms):.1f} ms, "
        f"max {walls_ms.max():.1f} ms; stops last {min(durations):.3f}-{max(durations):.3f} s "
        f"and cover {min(covered):.3f}-{max(covered):.3f} s of plan time; peak platform speed "
        f"{speed:.2f} m/s"
    )


if __name__ == "__main__":
    main()
