"""The bench code runs end to end on tiny budgets (``python -m bench --quick``).

No timing is asserted: only that every row produces its figures and that the figures
that do not depend on the machine hold (same GA results however it is driven, Pinocchio
agreeing with our dynamics, the best known cost bounding every method's best).
"""

from __future__ import annotations

import importlib.util
import json
import math
import os

import numpy as np
import pytest

from bench import node
from bench.__main__ import main


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    output = tmp_path_factory.mktemp("bench") / "results.json"
    assert main(["--quick", "--rows", "1,2,3,4", "--output", str(output)]) == 0
    return json.loads(output.read_text())


def test_planning_row(quick):
    row = quick["planning"]["paper_mixed"]
    assert row["feasible"] == 1.0
    assert row["plan_ms"]["min"] <= row["plan_ms"]["median"] <= row["plan_ms"]["max"]
    assert row["evaluations_per_s"] > 0
    parts = sum(row["parts_ms_median"].values())
    assert parts == pytest.approx(row["plan_ms"]["median"], rel=0.5)
    assert quick["planning_numpy"]["paper_mixed"]["kernels"] is False


def test_one_at_a_time_row_drives_the_same_ga(quick):
    row = quick["one_at_a_time"]
    assert row["same_best_cost"] is True
    assert row["fitness_calls_per_run"] == 100  # 2 generations of 50
    assert set(row["ga_s_median"]) == {
        "vectorised_kernels",
        "vectorised_numpy",
        "one_at_a_time_numpy",
        "one_at_a_time_kernels",
    }


def test_dynamics_row(quick):
    row = quick["dynamics"]
    if importlib.util.find_spec("pinocchio") is None:
        assert row["available"] is False
        return
    assert row["max_difference_over_scale"] < 1e-12
    assert row["holding_torque_tau5_pinocchio"] == pytest.approx(83.385, abs=1e-3)


def test_quality_row(quick):
    block = quick["quality"]["paper_mixed"]
    assert {"genetic", "random"} <= set(block["methods"])
    for method, row in block["methods"].items():
        assert row["evaluations"] == 100, method
        assert row["median_best"] >= block["best_known"]
        assert row["median_publishable"] >= block["best_known_publishable"]
        assert row["median_publishable"] >= row["median_best"]  # a subset of the feasible
        assert 0.0 <= row["within_1pct_best"] <= 1.0
    assert math.isfinite(block["best_known"])
    assert block["best_known_publishable"] >= block["best_known"]


def test_node_row_says_when_the_latency_script_is_missing(tmp_path, monkeypatch):
    monkeypatch.setattr(node, "SCRIPT", tmp_path / "node_latency.py")
    row = node.measure()
    assert row["available"] is False and "not available yet" in row["reason"]


def test_node_row_keeps_the_scripts_json_figures(tmp_path, monkeypatch):
    script = tmp_path / "bench" / "node_latency.py"
    script.parent.mkdir()
    (script.parent / "__init__.py").write_text("")
    script.write_text('print("measuring")\nprint(\'{"median_ms": 12.5, "samples": 20}\')\n')
    monkeypatch.setattr(node, "SCRIPT", script)
    row = node.measure(timeout_s=60)
    assert row["available"] is True
    assert row["figures"] == {"median_ms": 12.5, "samples": 20}


def test_robustness_row_classes_every_request(tmp_path):
    output = tmp_path / "results.json"
    assert main(["--quick", "--rows", "6", "--requests", "6", "--output", str(output)]) == 0
    block = json.loads(output.read_text())["robustness"]
    assert block["count"] == 6 and block["kinds"]["motion"] == 2
    for method in ("general", "paper"):
        m = block["methods"][method]
        assert m["planned"] + m["refused"] + m["failed"] == 6
        if m["planned"]:
            assert m["time_median_ms"] <= m["time_p95_ms"]
    general = block["methods"]["general"]
    if general["planned"]:
        assert general["cost_mismatch_max"] < 1e-9  # published cost = eq 21 over its samples
    threaded = [m for name, m in block["methods"].items() if "threads" in name]
    if len(os.sched_getaffinity(0)) > 1:  # planned again on every core: the same plans
        assert len(threaded) == 1
        assert threaded[0]["costs"] == general["costs"]
        assert threaded[0]["failures"] == general["failures"]


def test_robustness_generator_is_seeded_and_documented():
    from bench import robustness

    a, b = robustness.requests(4), robustness.requests(4)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.scenario.waypoints, y.scenario.waypoints)
        assert x.kind == y.kind
    assert robustness.requests(5)[:4][3].scenario.name == a[3].scenario.name
    for r in robustness.requests(9):
        assert 1 <= r.waypoints <= 6 and 0.5 <= r.length <= 6.0 and r.obstacles <= 3
