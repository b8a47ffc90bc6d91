"""The values of the two tables (and of summary.json): one row per planning request, one
per execution, each figure recomputed from the samples beside the one a node reported.
Times in s from the bag's first message; None where unknown."""

from __future__ import annotations

from typing import Any

from mobman_ros.protocol.keys import (
    KEY_COST,
    KEY_EE_MAX,
    KEY_EE_RMS,
    KEY_EVALUATIONS,
    KEY_MANIPULABILITY,
    KEY_SLIP,
    KEY_TOTAL_TORQUE,
    KEY_VIA_POINTS,
)
from mobman_ros.review.assembly import Review
from mobman_ros.review.diagnostics import integer, number
from mobman_ros.review.plan_metrics import (
    mean_manipulability,
    total_torque,
    via_point_manipulability,
)
from mobman_ros.review.planner_requests import PlanRequest
from mobman_ros.review.plans import RecordedPlan
from mobman_ros.review.stamps import plan_stamp


def plan_rows(r: Review) -> list[dict[str, Any]]:
    """One row per request (and per recorded plan no request names): request, source,
    plan, stamp_s, start_s, planning_s, generations, evaluations, torque (planner, via
    points), torque_samples, manipulability (planner), manipulability_samples (at the
    via-points, needs N), w_mean, cost, outcome. None where unknown."""
    rows = []
    named = set()
    for request in r.requests:
        plan = r.plan_by_name(request.plan_name)
        stamp = plan.stamp_ns if plan else plan_stamp(request.plan_name or "")
        named.add(request.plan_name)
        rows.append(_plan_row(r, plan, request, stamp))
    for plan in r.plans:
        if plan.name not in named:
            rows.append(_plan_row(r, plan, None, plan.stamp_ns))
    return rows


def _plan_row(
    r: Review, plan: RecordedPlan | None, request: PlanRequest | None, stamp: int | None
) -> dict[str, Any]:
    values = request.values if request else {}
    via = integer(values, KEY_VIA_POINTS)
    if request:
        outcome = request.outcome
    elif plan and plan.recorded:
        outcome = "recorded (no planner status)"
    else:
        outcome = "named by the robot only"
    via_samples = via_point_manipulability(plan, r.robot, via) if plan and via else None
    return {
        "request": request.request if request else None,
        "source": request.source if request else None,
        "plan": plan.name if plan else (request.plan_name if request else None),
        "stamp_s": r.seconds(stamp),
        "start_s": r.seconds(request.started_ns) if request else None,
        "planning_s": request.planning_time if request else None,
        "generations": request.generations if request else None,
        "evaluations": integer(values, KEY_EVALUATIONS),
        "torque": number(values, KEY_TOTAL_TORQUE),
        "torque_samples": total_torque(plan) if plan else None,
        "manipulability": number(values, KEY_MANIPULABILITY),
        "manipulability_samples": via_samples,
        "w_mean": mean_manipulability(plan, r.robot) if plan else None,
        "cost": number(values, KEY_COST),
        "outcome": outcome,
    }


def execution_rows(r: Review) -> list[dict[str, Any]]:
    """One row per execution: plan, start_s, duration_s, preempted, end, samples, ee_max_m,
    ee_rms_m (recorded), their robot-reported values, slip_odom, slip_asked, slip_diag."""
    return [
        {
            "plan": e.plan.name,
            "start_s": r.seconds(e.start_ns),
            "duration_s": e.duration,
            "preempted": "yes" if e.preempted else "no",
            "end": e.end,
            "samples": e.samples if e.ee_max is not None else None,
            "ee_max_m": e.ee_max,
            "ee_rms_m": e.ee_rms,
            "diag_ee_max_m": number(e.diag, KEY_EE_MAX),
            "diag_ee_rms_m": number(e.diag, KEY_EE_RMS),
            "slip_odom_m_s": e.slip_odom,
            "slip_asked_m_s": e.slip_asked,
            "diag_slip_m_s": number(e.diag, KEY_SLIP),
        }
        for e in r.executions
    ]
