"""The review's PNG figures, drawn from a :class:`mobman_ros.review.assembly.Review`.

- ``scene.png``: the run from above (:mod:`.scene_figure`);
- ``joints.png``, ``torques.png``, ``manipulability.png``: against time, planned vs
  executed (:mod:`.time_figures`);
- ``convergence_request_<id>.png``: best and mean cost against generation of each planning
  request (the paper's Figures 6a-9a, drawn here with ``mobman_ros.figures.convergence``).

Time axes are seconds from the bag's first message. Sizes are fixed (``FIGURE_SIZES`` in
inches at ``DPI``), so every PNG has a known pixel size. Built with
``matplotlib.figure.Figure`` (Agg, no display).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from mobman_ros.figures.convergence import draw_convergence
from mobman_ros.review.assembly import Review
from mobman_ros.review.planner_requests import PlanRequest
from mobman_ros.review.scene_figure import draw_scene_figure
from mobman_ros.review.time_figures import draw_joints, draw_manipulability, draw_torques
from mobman_ros.review.topics import TOPIC_DIAGNOSTICS

DPI = 100
FIGURE_SIZES = {  # inches; pixels = inches * DPI
    "scene": (9.0, 7.0),
    "joints": (12.0, 8.0),
    "torques": (12.0, 7.0),
    "manipulability": (10.0, 4.5),
    "convergence": (8.0, 5.0),
}
SCENE_FILE = "scene.png"
JOINTS_FILE = "joints.png"
TORQUES_FILE = "torques.png"
MANIPULABILITY_FILE = "manipulability.png"
CONVERGENCE_FILE = "convergence_request_{request}.png"


def pixel_size(kind: str) -> tuple[int, int]:
    """(width, height) in pixels of a figure kind ('scene', 'joints', ...)."""
    width, height = FIGURE_SIZES[kind]
    return int(round(width * DPI)), int(round(height * DPI))


def write_figures(r: Review, out_dir: Path) -> tuple[list[Path], list[str]]:
    """Draw every figure the bag allows into ``out_dir`` (created); returns the files
    written and one line per figure or part of a figure that was skipped, and why."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    skipped: list[str] = []
    for name, kind, draw in (
        (SCENE_FILE, "scene", draw_scene_figure),
        (JOINTS_FILE, "joints", draw_joints),
        (TORQUES_FILE, "torques", draw_torques),
        (MANIPULABILITY_FILE, "manipulability", draw_manipulability),
    ):
        _one(
            out_dir / name,
            kind,
            lambda fig, draw=draw, name=name: draw(fig, r, name, skipped),
            written,
        )
    drawn = 0
    for request in r.requests:
        history = request.history()
        if not history["generation"].size:
            continue
        drawn += 1
        path = out_dir / CONVERGENCE_FILE.format(request=request.request)
        _one(
            path,
            "convergence",
            lambda fig, request=request, history=history: _convergence(fig, request, history),
            written,
        )
    if not drawn:
        why = (
            f"{TOPIC_DIAGNOSTICS} is missing"
            if not r.contents.find(TOPIC_DIAGNOSTICS)
            else f"no planner progress statuses in {TOPIC_DIAGNOSTICS}"
        )
        skipped.append(f"convergence_request_*.png: not drawn: {why}")
    return written, skipped


def _one(path: Path, kind: str, draw: Callable[[Figure], bool], written: list[Path]) -> None:
    figure = Figure(figsize=FIGURE_SIZES[kind], dpi=DPI, layout="constrained")
    if draw(figure):
        figure.savefig(path, dpi=DPI)
        written.append(path)


# -- convergence -------------------------------------------------------------------------------


def _convergence(figure: Figure, request: PlanRequest, history: dict[str, np.ndarray]) -> bool:
    ax = figure.add_subplot()
    title = f"Request {request.request}"
    if request.plan_name:
        title += f", plan {request.plan_name}"
    draw_convergence(
        ax,
        history["generation"],
        history["best_cost"],
        history["mean_cost"],
        history["best_so_far"],
        title=title,
    )
    if not request.history_complete:
        total = request.generations
        ax.text(
            0.01,
            0.01,
            f"{history['generation'].size} of {total or '?'} generations "
            "reported (progress statuses are throttled)",
            transform=ax.transAxes,
            fontsize="small",
            va="bottom",
        )
    return True
