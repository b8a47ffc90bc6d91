"""Print the hardening figures the stress tests wrote (``make stress`` ends with this).

Usage: ``python test/stress/report.py [DIR]`` (default ``runs/stress``). Each test writes
``DIR/<name>.json`` (test/stress/conftest.py, ``figures``); ``<name>_fast`` files come from
the short versions in ``make test``. Prints one line per file, then the summary table of
issue 6: messages tried, refused, crashes, ~/replan answer latency, RSS, messages lost.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

LATENCY_REQUIREMENT_MS = 100.0
TITLES = {
    "planner_fuzz": "planner fuzz",
    "replan_storm": "replan storm",
    "fake_robot": "fake robot refusals",
    "recorder_burst": "recorder burst",
    "recorder_kill": "recorder SIGKILL",
    "safe_execution": "safe execution",
}


def _mb(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f} MB"


def describe(kind: str, f: dict) -> str:
    """One line of figures for a file of kind ``kind``."""
    if kind == "planner_fuzz":
        return (
            f"tried {f.get('messages_tried')}, must refuse {f.get('must_refuse')}, "
            f"ERROR diagnostics {f.get('refused_error_diagnostics')}, ERROR log lines "
            f"{f.get('refused_log_lines')}; requests {f.get('requests_queued')} "
            f"({f.get('requests_without_one_ending')} without exactly one ending, "
            f"{f.get('requests_failed_error')} ERROR), published during fuzz "
            f"{f.get('plans_published_during_fuzz')}; crashes {f.get('crashes')}, guard "
            f"errors {f.get('guard_errors')}; RSS {_mb(f.get('rss_before_mb'))} -> "
            f"{_mb(f.get('rss_after_mb'))} (bound +{f.get('rss_bound_mb')} MB); "
            f"{f.get('publish_rate_hz', 0):.0f} msg/s"
        )
    if kind == "replan_storm":
        return (
            f"{f.get('paths_sent')} paths at {f.get('path_rate_hz', 0):.0f} Hz for "
            f"{f.get('storm_s', 0):.1f} s; ~/replan {f.get('replan_calls')} calls, "
            f"unanswered {f.get('replan_unanswered')}, p50 {f.get('replan_p50_ms', 0):.1f} ms, "
            f"p99 {f.get('replan_p99_ms', 0):.1f} ms, max {f.get('replan_max_ms', 0):.1f} ms, "
            f"over 100 ms {f.get('replan_over_100ms')}; plans published "
            f"{f.get('plans_published')} for paths {f.get('published_path_indices')} (last "
            f"{f.get('last_path_index')}); crashes {f.get('crashes')}; RSS "
            f"{_mb(f.get('rss_before_mb'))} -> {_mb(f.get('rss_after_mb'))}"
        )
    if kind == "fake_robot":
        return (
            f"tried {f.get('trajectories_tried')}, must refuse {f.get('must_refuse')}, "
            f"ERROR diagnostics {f.get('refused_error_diagnostics')}; unpaired "
            f"{f.get('not_plans')} with {f.get('errors_for_not_plans')} ERROR; executed "
            f"{f.get('executed_while_refusing')}; joint_states change "
            f"{f.get('joint_state_max_change')}, odom change {f.get('odom_max_change')}; "
            f"good plan then moved {f.get('control_plan_moved_m', 0):.3f} m; crashes "
            f"{f.get('crashes')}"
        )
    if kind == "recorder_burst":
        return (
            f"published {f.get('messages_published')} in {f.get('burst_s', 0):.2f} s "
            f"({f.get('burst_rate_hz', 0):,.0f}/s), recorded {f.get('messages_recorded')}, "
            f"lost {f.get('messages_lost')}, duplicates {f.get('duplicates')}"
        )
    if kind == "recorder_kill":
        trials = f.get("trials", [])
        return (
            f"{len(trials)} SIGKILL trials at {[round(t['kill_after_s'], 2) for t in trials]} s "
            f"(seed {f.get('seed')}), sent {f.get('messages_sent')}, lost "
            f"{f.get('messages_lost')} (oldest lost {f.get('worst_oldest_lost_age_s', 0):.3f} s "
            f"old), lost older than max_loss_s {f.get('max_loss_s')} s: "
            f"{f.get('lost_older_than_max_loss')}"
        )
    if kind == "safe_execution":
        return safe_execution_line(f)
    return json.dumps(f)


def safe_execution_line(f: dict) -> str:
    """Issue 10's figures: obstacle trials by outcome, closest approach, ~/stop, on-robot."""
    trials = f.get("obstacle_trials", [])
    stops = f.get("stop_trials", [])
    slack = [t["stated_rest_in_s"] for t in stops if "stated_rest_in_s" in t]
    on_robot = f.get("on_robot", {})
    return (
        f"{len(trials)} obstacle trials (seed {f.get('seed')}): {f.get('detours')} ended "
        f"executing a detour, {f.get('stops')} at rest after a stop plan; swept odom steps "
        f"overlapping the obstacle {f.get('overlapping_steps')}; closest approach "
        f"{f.get('closest_approach_m', float('nan')):.3f} m; ~/stop {len(stops)} calls, stated "
        f"rest in {min(slack, default=0):.2f}-{max(slack, default=0):.2f} s, at rest by then "
        f"in all; obstacle on the robot: {on_robot.get('decision')}; crashes {f.get('crashes')}"
    )


def summary(records: dict[str, dict]) -> list[tuple[str, str]]:
    """Issue 6's figures from the stress files (or the fast ones when those are missing)."""

    def pick(kind: str) -> tuple[dict | None, str]:
        if kind in records:
            return records[kind], ""
        if f"{kind}_fast" in records:
            return records[f"{kind}_fast"], " (fast)"
        return None, ""

    rows = []
    fuzz, fz = pick("planner_fuzz")
    robot, rb = pick("fake_robot")
    storm, st = pick("replan_storm")
    burst, bu = pick("recorder_burst")
    kill, ki = pick("recorder_kill")
    if fuzz or robot:
        rows.append((
            "messages tried",
            f"planner {fuzz['messages_tried'] if fuzz else '-'}{fz}; "
            f"fake robot {robot['trajectories_tried'] if robot else '-'}{rb}",
        ))  # fmt: skip
        rows.append((
            "refused (ERROR / must refuse)",
            (f"planner {fuzz['refused_error_diagnostics']}/{fuzz['must_refuse']}" if fuzz
             else "planner -")
            + (f"; fake robot {robot['refused_error_diagnostics']}/{robot['must_refuse']}"
               if robot else ""),
        ))  # fmt: skip
    crashes = [r.get("crashes") for r in (fuzz, robot, storm) if r is not None]
    rows.append(("crashes", str(sum(crashes)) if crashes else "-"))
    if storm:
        met = (storm.get("replan_p99_ms") or 0) < LATENCY_REQUIREMENT_MS
        rows.append((
            "~/replan answer latency p50 / p99",
            f"{storm['replan_p50_ms']:.1f} / {storm['replan_p99_ms']:.1f} ms{st} "
            f"(max {storm['replan_max_ms']:.1f} ms; < {LATENCY_REQUIREMENT_MS:.0f} ms: "
            f"{'yes' if met else 'NO'})",
        ))  # fmt: skip
    rss = []
    for label, r, tag in (("fuzz", fuzz, fz), ("storm", storm, st)):
        if r is not None and r.get("rss_after_mb") is not None:
            rss.append(f"{label} {r['rss_before_mb']:.1f} -> {r['rss_after_mb']:.1f} MB{tag}")
    rows.append(("planner RSS before -> after", "; ".join(rss) or "-"))
    lost = []
    if burst:
        lost.append(f"burst {burst['messages_lost']} of {burst['messages_published']}{bu}")
    if kill:
        lost.append(
            f"SIGKILL {kill['lost_older_than_max_loss']} older than {kill['max_loss_s']} s "
            f"({kill['messages_lost']} younger, of {kill['messages_sent']}){ki}"
        )
    rows.append(("messages lost (recorder)", "; ".join(lost) or "-"))
    safe, sa = pick("safe_execution")
    if safe:
        rows.append((
            "obstacle dropped on the route",
            f"{len(safe.get('obstacle_trials', []))} trials{sa}: {safe.get('detours')} detour, "
            f"{safe.get('stops')} at rest; overlaps {safe.get('overlapping_steps')}; closest "
            f"{safe.get('closest_approach_m', float('nan')):.3f} m",
        ))  # fmt: skip
    return rows


def main(folder: str = "runs/stress") -> int:
    files = sorted(Path(folder).glob("*.json"))
    if not files:
        print(f"no figures in {folder}/ (run make stress)")
        return 0
    records = {p.stem: json.loads(p.read_text()) for p in files}
    print(f"\nHardening figures ({folder}/)")
    for name, record in records.items():
        kind = name.removesuffix("_fast")
        title = TITLES.get(kind, kind) + (" [fast]" if name.endswith("_fast") else "")
        print(f"- {title}: {record.get('outcome', '?')} ({record.get('written', '')})")
        print(f"    {describe(kind, record)}")
    rows = summary(records)
    width = max(len(k) for k, _ in rows)
    print()
    print(f"| {'figure'.ljust(width)} | value")
    print(f"| {'-' * width} | -----")
    for key, value in rows:
        print(f"| {key.ljust(width)} | {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
