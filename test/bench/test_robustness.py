"""Requests of the robustness generator (bench/robustness.py, seed 9) kept as fixed examples.

Requests 29, 111 and 134 failed with an empty search when the general method searched by
the paper's binary GA (README, Benchmarks, row 6: a wheel torque 2.5 N m over its bound
while a handover brakes, and the footprint on an obstacle), at 50 x 40 and at 200 x 100:
the GA could not refine a motion near its seeds, where a CMA-ES started at the seed finds
feasible ones. Each must now plan a motion that passes every invariant as the planner
checks it, and a handover must continue the running plan's torques.
"""

from __future__ import annotations

import pytest

from bench import robustness


@pytest.mark.parametrize("index", [29, 111, 134])
def test_requests_the_ga_could_not_plan_are_planned(index):
    request = robustness.request(index)
    assert request.index == index
    row = robustness.classify(request, "general")
    assert row["outcome"] == "planned", row.get("reason")
    assert row["cost_mismatch"] < 1e-9  # the published cost is eq 21 over its samples
    if request.kind == "motion":
        assert row["torque_step"] < 0.1  # N m, the running plan's torque continues


def test_one_request_is_the_same_as_in_the_whole_draw():
    whole = robustness.requests(3)
    for index in range(3):
        one = robustness.request(index)
        assert one.kind == whole[index].kind
        assert one.scenario.to_dict() == whole[index].scenario.to_dict()
