"""mobman-paper-table: the paper's orderings hold over 10 seeds, every seed is feasible, the
table shows what it claims, and check_orderings catches a broken ordering."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from mobman_ros.cli.paper_table import (
    CASES,
    Row,
    check_orderings,
    format_markdown,
    main,
    paper_table,
)
from mobman_ros.core.robot import RobotParams

SEEDS = 10


@pytest.fixture(scope="module")
def rows(config_dir: Path) -> list[Row]:
    """The one real table run of the session (5 scenarios x 10 seeds, about 15-20 s)."""
    return paper_table(SEEDS, config_dir / "scenarios")


def test_rows_cover_the_five_scenarios_with_their_weights(rows: list[Row]) -> None:
    assert [row.key for row in rows] == [case.key for case in CASES]
    weights = {row.key: (row.eps, row.lam) for row in rows}
    assert weights == {
        "torque": (1.0, 0.0),
        "manipulability": (0.0, 1.0),
        "mixed": (1.0, 1.0),
        "obstacle": (1.0, 1.0),
        "mixed_balanced": (1.0, 3000.0),
    }


def test_every_seed_of_every_scenario_is_feasible(rows: list[Row]) -> None:
    for row in rows:
        assert row.seeds == SEEDS
        assert row.feasible == SEEDS, row.key
        assert len(row.manipulability) == len(row.cost) == len(row.wall_time_s) == SEEDS


def test_the_papers_orderings_hold(rows: list[Row]) -> None:
    assert check_orderings(rows) == []


def test_seeds_give_different_plans(rows: list[Row]) -> None:
    """Seeds 0..9 really are different GA runs (else the median is of one plan)."""
    for row in rows:
        assert len(set(np.round(row.cost, 9))) > 1, row.key


def test_costs_are_eq_21_of_the_reported_figures(rows: list[Row]) -> None:
    """lam = 0: the cost is the total torque. eps = 0, lam = 1: the cost is
    T w_m - h (sum w - (w_0 + w_N) / 2) with h = T / (N - 1) (trapezoid rule over the
    via-points), so with 0 <= w_0, w_N <= w_m it lies in [T w_m - h sum, T w_m - h (sum - w_m)].
    """
    by_key = {row.key: row for row in rows}
    np.testing.assert_allclose(by_key["torque"].cost, by_key["torque"].torque, rtol=1e-12)
    w_max = RobotParams().max_manipulability()
    duration, step = 5.0, 5.0 / 19  # paper_manipulability.yaml: T = 5 s, N = 20
    manip = by_key["manipulability"]
    for cost, total in zip(manip.cost, manip.manipulability, strict=True):
        assert duration * w_max - step * total - 1e-9 <= cost
        assert cost <= duration * w_max - step * (total - w_max) + 1e-9


def test_swapping_rows_breaks_the_orderings(rows: list[Row]) -> None:
    by_key = {row.key: row for row in rows}
    torque_only, manip_only = by_key["torque"], by_key["manipulability"]
    swapped = [
        dataclasses.replace(row, torque=manip_only.torque, manipulability=manip_only.manipulability)
        if row.key == "torque"
        else dataclasses.replace(
            row, torque=torque_only.torque, manipulability=torque_only.manipulability
        )
        if row.key == "manipulability"
        else row
        for row in rows
    ]
    failures = check_orderings(swapped)
    assert any(f.startswith("torque: expected torque-only") for f in failures)
    assert any(f.startswith("manipulability: expected mixed, SI-balanced") for f in failures)
    assert any("within 2%" in f for f in failures)


def table_cells(markdown: str) -> list[list[str]]:
    lines = [line for line in markdown.splitlines() if line.startswith("|")]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in lines]


def test_markdown_shows_the_paper_figures_medians_and_ratios(rows: list[Row]) -> None:
    markdown = format_markdown(rows)
    header, separator, *body = table_cells(markdown)
    assert len(header) == 11 and len(body) == 5
    assert all(len(cells) == 11 for cells in body)
    by_label = {cells[0]: cells for cells in body}
    torque_only = by_label["torque-only"]
    manip_only = by_label["manipulability-only"]
    assert torque_only[3:5] == ["5.319", "18.925"]
    assert manip_only[3:5] == ["13.807", "26.68"]
    ref = rows[0]
    median = float(np.median(ref.torque))
    expected = f"{median:.0f} [{min(ref.torque):.0f}–{max(ref.torque):.0f}]"
    assert torque_only[5] == expected
    assert torque_only[7] == "1.00 vs 1.00"
    # 13.807 / 5.319 = 2.596 and 26.68 / 18.925 = 1.410 (the paper's ratios).
    ours = np.median(rows[1].torque) / median
    assert manip_only[7] == f"2.60 vs {ours:.2f}"
    assert manip_only[8].startswith("1.41 vs ")
    assert torque_only[9] == f"{SEEDS}/{SEEDS}"
    assert torque_only[10].endswith(" s")
    balanced = body[4]
    assert balanced[3] == balanced[4] == "–" and balanced[7].startswith("– vs ")
    assert "torque units are unknown" in markdown


def synthetic_rows(**torque_overrides: float) -> list[Row]:
    """Rows that satisfy every ordering (single values; the median is the value)."""
    figures = {  # key: (torque, manipulability, cost)
        "torque": (100.0, 20.0, 100.0),
        "manipulability": (200.0, 27.0, 1.0),
        "mixed": (101.0, 20.5, 105.0),
        "obstacle": (150.0, 23.0, 160.0),
        "mixed_balanced": (120.0, 23.5, 130.0),
    }
    out = []
    for case in CASES:
        torque, manipulability, cost = figures[case.key]
        torque = torque_overrides.get(case.key, torque)
        out.append(
            Row(
                case.key,
                case.label,
                1.0,
                1.0,
                case.paper_torque,
                case.paper_manipulability,
                1,
                [torque],
                [manipulability],
                [cost],
                [0.1],
            )
        )
    return out


def test_check_orderings_accepts_rows_that_satisfy_them() -> None:
    assert check_orderings(synthetic_rows()) == []


def test_check_orderings_names_each_broken_ordering() -> None:
    # Balanced above manipulability-only in torque: exactly that ordering fails.
    failures = check_orderings(synthetic_rows(mixed_balanced=250.0))
    assert len(failures) == 1 and "SI-balanced" in failures[0]
    assert failures[0].startswith("torque: ")
    # Mixed 3 % above torque-only: only the tie fails (101 % passes above).
    failures = check_orderings(synthetic_rows(mixed=103.0))
    assert len(failures) == 1 and "within 2%" in failures[0]


def test_check_orderings_fails_a_missing_or_infeasible_row() -> None:
    rows = synthetic_rows()
    without_obstacle = [row for row in rows if row.key != "obstacle"]
    assert check_orderings(without_obstacle) == [
        "cost: expected mixed (105) < obstacle (missing) (nan)"
    ]
    infeasible = [
        dataclasses.replace(row, torque=[], manipulability=[], cost=[])
        if row.key == "manipulability"
        else row
        for row in rows
    ]
    assert len(check_orderings(infeasible)) == 5  # every ordering naming manipulability-only


def test_command_prints_the_table_and_writes_json(
    config_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "table.json"
    argv = ["--seeds", "1", "--json", str(out), "--scenarios-dir", str(config_dir / "scenarios")]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert len(table_cells(printed)) == 2 + len(CASES)
    data = json.loads(out.read_text())
    assert data["seeds"] == 1 and len(data["rows"]) == len(CASES)
    first = data["rows"][0]
    assert first["key"] == "torque" and first["median_torque"] == first["torque"][0]
    assert isinstance(data["failed_orderings"], list)


@pytest.mark.parametrize(
    ("argv", "word"),
    [
        (["--seeds", "0"], "--seeds"),
        (["--seeds", "many"], "--seeds"),
        (["--scenarios-dir", "/nonexistent/scenarios"], "does not exist"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    argv: list[str], word: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1
    assert captured.err.startswith("mobman-paper-table: error: ") and word in captured.err


def test_missing_scenario_file_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--seeds", "1", "--scenarios-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "paper_torque.yaml does not exist" in err
