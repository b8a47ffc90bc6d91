"""mobman-plan: a plan file that reads back with the printed metrics, the figure pair, and
one clear line with exit 2 (never a traceback) for every kind of bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from matplotlib.figure import Figure
from matplotlib.image import imread

from mobman_ros.cli.plan import COLUMNS, main
from mobman_ros.core.plan import Plan
from mobman_ros.figures.convergence import history_arrays
from mobman_ros.figures.scene import draw_scene, footprint_indices


@pytest.fixture(scope="module")
def mixed_yaml(config_dir: Path) -> Path:
    return config_dir / "scenarios" / "paper_mixed.yaml"


@pytest.fixture(scope="module")
def mixed_data(mixed_yaml: Path) -> dict[str, Any]:
    return yaml.safe_load(mixed_yaml.read_text())


def printed_row(out: str) -> dict[str, str]:
    """The printed header and value lines as a mapping column -> text."""
    lines = out.strip().splitlines()
    assert len(lines) == 2, out
    header, values = lines[0].split(), lines[1].split()
    assert tuple(header) == COLUMNS
    return dict(zip(header, values, strict=True))


def test_plan_file_reads_back_feasible_with_the_printed_metrics(
    mixed_yaml: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    output = tmp_path / "plan.json"
    assert main([str(mixed_yaml), "--output", str(output), "--seed", "3"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    row = printed_row(captured.out)
    plan = Plan.load(output)
    assert plan.metrics["feasible"] is True
    for name in ("total_torque", "manipulability_sum", "cost"):
        assert float(row[name]) == pytest.approx(plan.metrics[name], rel=1e-8)
    assert row["feasible"] == "True"
    # The paper's GA: 40 generations of 50 (paper_mixed.yaml).
    assert int(row["generations"]) == len(plan.history) == 40
    assert int(row["evaluations"]) == plan.history[-1]["evaluations"] == 40 * 50
    assert float(row["wall_time_s"]) > 0
    assert plan.ga["seed"] == 3
    assert (plan.metrics["eps"], plan.metrics["lam"]) == (1.0, 1.0)
    assert plan.q.shape == (plan.t.size, 6) and plan.tau.shape == (plan.t.size, 5)


def test_weight_overrides_reach_the_cost(
    mixed_yaml: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """With lam = 0 eq 21 is eps times the total torque: here with eps = 2."""
    output = tmp_path / "plan.json"
    assert main([str(mixed_yaml), "-o", str(output), "--eps", "2", "--lam", "0"]) == 0
    capsys.readouterr()
    metrics = Plan.load(output).metrics
    assert (metrics["eps"], metrics["lam"]) == (2.0, 0.0)
    assert metrics["cost"] == pytest.approx(2.0 * metrics["total_torque"], rel=1e-12)


def test_random_search_optimizer_plans_too(
    mixed_yaml: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    output = tmp_path / "plan.json"
    assert main([str(mixed_yaml), "-o", str(output), "--optimizer", "random"]) == 0
    row = printed_row(capsys.readouterr().out)
    plan = Plan.load(output)
    assert plan.metrics["feasible"] is True
    assert int(row["evaluations"]) == plan.history[-1]["evaluations"]


def test_plot_writes_the_figure_pair(
    mixed_yaml: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plot = tmp_path / "plan.png"
    assert main([str(mixed_yaml), "-o", str(tmp_path / "p.json"), "--plot", str(plot)]) == 0
    capsys.readouterr()
    image = imread(plot)
    height, width = image.shape[:2]
    assert height >= 300 and width >= 2 * height  # two panels side by side
    rgb = image[..., :3]
    ink = np.any(rgb < 0.9, axis=-1)  # pixels visibly darker than white
    # Each panel carries axes, lines and text, but neither is filled solid.
    for panel in (ink[:, : width // 2], ink[:, width // 2 :]):
        assert 0.02 < panel.mean() < 0.6
    assert len(np.unique(rgb.reshape(-1, 3).round(2), axis=0)) > 20  # several colours


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """mobman-plan as its own process, so a traceback or a stray warning would show."""
    return subprocess.run(
        [sys.executable, "-m", "mobman_ros.cli.plan", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
    )


def scenario_file(folder: Path, name: str, data: dict[str, Any], **changes: Any) -> Path:
    """The scenario ``data`` with top-level keys replaced, written to ``folder/name.yaml``."""
    edited = {**data, **changes}
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(edited))
    return path


def bad_scenarios(data: dict[str, Any], tmp_path: Path) -> dict[str, tuple[Path, str]]:
    """Bad scenario files and a word the error line must contain."""
    start = data["start"]
    x, y = start["x"], start["y"]
    bad_yaml = tmp_path / "bad.yaml"
    bad_yaml.write_text("path: [[2.0, 0.0, 1.0]\nweights: {eps: 1\n")
    return {
        "missing file": (tmp_path / "no_such_scenario.yaml", "does not exist"),
        "bad YAML": (bad_yaml, "not valid YAML"),
        "unknown key": (scenario_file(tmp_path, "unknown_key", data, colour="red"), "colour"),
        "NaN": (
            scenario_file(tmp_path, "nan", data, weights={"eps": float("nan"), "lam": 1.0}),
            "finite",
        ),
        "empty path": (
            scenario_file(tmp_path, "empty_path", data, path={"waypoints": [], "duration": 5.0}),
            "empty",
        ),
        "unreachable path": (
            scenario_file(
                tmp_path,
                "unreachable",
                data,
                path={"waypoints": [[20.0, 20.0, 1.0], [22.0, 20.0, 1.0]]},
            ),
            "reach",
        ),
        "start inside an obstacle": (
            scenario_file(
                tmp_path,
                "start_in_obstacle",
                data,
                obstacles=[
                    [[x - 0.3, y - 0.3], [x + 0.3, y - 0.3], [x + 0.3, y + 0.3], [x - 0.3, y + 0.3]]
                ],
            ),
            "obstacle",
        ),
    }


BAD_SCENARIOS = (
    "missing file",
    "bad YAML",
    "unknown key",
    "NaN",
    "empty path",
    "unreachable path",
    "start inside an obstacle",
)


def assert_one_error_line(done: subprocess.CompletedProcess[str], word: str) -> None:
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("mobman-plan: error: ")
    assert word in lines[0]
    assert done.stdout == ""


@pytest.mark.parametrize("case", BAD_SCENARIOS)
def test_bad_scenario_is_one_line_and_exit_2(
    case: str, mixed_data: dict[str, Any], tmp_path: Path, repo_root: Path
) -> None:
    path, word = bad_scenarios(mixed_data, tmp_path)[case]
    output = tmp_path / "plan.json"
    done = run_cli(str(path), "--output", str(output), cwd=repo_root)
    assert_one_error_line(done, word)
    assert not output.exists()


@pytest.mark.parametrize(
    ("arguments", "word"),
    [
        (["--eps", "-1"], "--eps"),
        (["--eps", "nan"], "--eps"),
        (["--lam", "inf"], "--lam"),
        (["--eps", "0", "--lam", "0"], "both 0"),
        (["--seed", "-2"], "--seed"),
        (["--optimizer", "simplex"], "--optimizer"),
    ],
)
def test_bad_argument_is_one_line_and_exit_2(
    arguments: list[str], word: str, mixed_yaml: Path, tmp_path: Path, repo_root: Path
) -> None:
    output = tmp_path / "plan.json"
    done = run_cli(str(mixed_yaml), "--output", str(output), *arguments, cwd=repo_root)
    assert_one_error_line(done, word)
    assert not output.exists()


def test_missing_output_argument_is_one_line_and_exit_2(
    mixed_yaml: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([str(mixed_yaml)]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "--output" in captured.err


def test_unwritable_output_is_one_line_and_exit_2(
    mixed_yaml: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    output = tmp_path / "no" / "such" / "folder" / "plan.json"
    assert main([str(mixed_yaml), "--output", str(output)]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1
    assert captured.err.startswith("mobman-plan: error: cannot write plan file")


def test_no_feasible_plan_exits_1_with_the_reason(
    mixed_data: dict[str, Any], tmp_path: Path, repo_root: Path
) -> None:
    """A path whose end runs 38 m away in 5 s: reachable at the start, never followable."""
    path = scenario_file(
        tmp_path, "runaway", mixed_data, path={"waypoints": [[2.0, 0.0, 1.0], [40.0, 2.0, 2.0]]}
    )
    output = tmp_path / "plan.json"
    done = run_cli(str(path), "--output", str(output), cwd=repo_root)
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mobman-plan: no plan: ")
    assert "no feasible motion" in lines[0]
    assert "False" in printed_row(done.stdout)["feasible"]
    assert not output.exists()


def test_footprints_are_drawn_at_each_interval_and_at_the_end() -> None:
    t = np.arange(101) * 0.05  # 0 .. 5 s
    np.testing.assert_array_equal(footprint_indices(t, 0.5), np.arange(0, 101, 10))
    uneven = np.array([0.0, 0.3, 0.6, 0.9, 1.0, 1.2])
    # Marks at 0, 0.5 and 1.0 s: the first samples at or after them, then the last one.
    np.testing.assert_array_equal(footprint_indices(uneven, 0.5), [0, 2, 4, 5])


def test_scene_draws_one_outline_per_footprint_and_each_obstacle() -> None:
    t = np.linspace(0.0, 1.0, 11)
    base = np.column_stack((t, np.zeros_like(t)))
    ee = np.column_stack((t, np.ones_like(t), np.ones_like(t)))
    square = [[3.0, 3.0], [4.0, 3.0], [4.0, 4.0], [3.0, 4.0]]
    axes = Figure().subplots()
    draw_scene(axes, t, ee, base, np.zeros_like(t), 1.4, 1.0, obstacles=[square])
    assert len(axes.patches) == 3 + 1  # footprints at 0, 0.5 and 1 s, one obstacle
    outline = axes.patches[1].get_xy()[:4]  # first footprint (heading 0 at the origin)
    np.testing.assert_allclose(outline, [[0.7, -0.5], [0.7, 0.5], [-0.7, 0.5], [-0.7, -0.5]])


def test_history_arrays_turn_nulls_into_gaps() -> None:
    history = [
        {"generation": 0, "best_cost": None, "mean_cost": None, "best_so_far": None},
        {"generation": 1, "best_cost": 2.0, "mean_cost": 3.0, "best_so_far": 2.0},
    ]
    arrays = history_arrays(history)
    np.testing.assert_array_equal(arrays["generation"], [0, 1])
    assert np.isnan(arrays["best_cost"][0]) and arrays["mean_cost"][1] == 3.0
