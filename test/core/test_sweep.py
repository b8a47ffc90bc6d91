"""The footprint swept between samples against obstacle polygons."""

from __future__ import annotations

import numpy as np
import pytest

from mobman_ros.core.geometry import ObstacleSet
from mobman_ros.core.sweep import (
    SWEEP_TOLERANCE,
    substeps_needed,
    swept_collisions,
    swept_step_collisions,
)

L, W = 1.4, 1.0


def square(cx, cy, side):
    h = side / 2
    return [[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h]]


def straight(x0, x1, n, heading=0.0):
    """Samples (t, q, qd, qdd) of a constant-speed drive along x from x0 to x1 in 1 s."""
    t = np.linspace(0.0, 1.0, n)
    q = np.zeros((n, 6))
    q[:, 0] = x0 + (x1 - x0) * t
    q[:, 2] = heading
    qd = np.zeros((n, 6))
    qd[:, 0] = x1 - x0
    return t, q, qd, np.zeros((n, 6))


def test_a_thin_obstacle_between_two_samples_is_caught():
    # two samples 3 m apart: the footprint at both misses a 5 cm post in between
    obstacles = ObstacleSet([square(1.5, 0.0, 0.05)])
    poses = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    assert not obstacles.collides(poses[:, :2], poses[:, 2], L, W).any()
    assert swept_step_collisions(obstacles, poses, L, W).tolist() == [True]
    t, q, qd, qdd = straight(0.0, 3.0, 2)
    assert swept_collisions(obstacles, t, q, qd, qdd, L, W).first_contact() == pytest.approx(0.0)


def test_a_post_beside_the_sweep_is_clear_and_touching_counts():
    clear = ObstacleSet([square(1.5, 0.55, 0.05)])  # nearest edge at y = 0.525 > 0.5
    poses = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    assert swept_step_collisions(clear, poses, L, W).tolist() == [False]
    touching = ObstacleSet([square(1.5, 0.525, 0.05)])  # edge exactly at y = 0.5
    assert swept_step_collisions(touching, poses, L, W).tolist() == [True]
    assert swept_step_collisions(clear, poses, L, W, margin=0.03).tolist() == [True]


def test_an_obstacle_wholly_inside_the_band_is_caught():
    # a post smaller than the footprint, crossed by no corner path nor footprint edge
    obstacles = ObstacleSet([square(1.5, 0.0, 0.02)])
    poses = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    assert swept_step_collisions(obstacles, poses, L, W).tolist() == [True]


def test_turning_in_place_sweeps_the_corners_circle():
    # turning by 90 degrees about P: a post near the corner's circle between the two poses
    radius = np.hypot(L / 2, W / 2)
    angle = np.pi / 4 + np.arctan2(W / 2, L / 2)  # between the front-left corner's positions
    post = square(0.98 * radius * np.cos(angle), 0.98 * radius * np.sin(angle), 0.01)
    obstacles = ObstacleSet([post])
    t = np.array([0.0, 1.0])
    q = np.zeros((2, 6))
    q[1, 2] = np.pi / 2
    qd = np.zeros((2, 6))
    qd[:, 2] = np.pi / 2
    assert not obstacles.collides(q[:, :2], q[:, 2], L, W).any()
    fine, hits = swept_collisions(obstacles, t, q, qd, np.zeros((2, 6)), L, W)
    assert fine.size > 2 and hits.any()
    assert substeps_needed(q[:, :3], L, W, 0.0) >= 16


def test_first_contact_is_the_step_that_reaches_the_obstacle():
    obstacles = ObstacleSet([square(3.0, 0.0, 0.6)])
    t, q, qd, qdd = straight(0.0, 5.0, 51)  # 5 m/s, front at x + 0.7
    hit = swept_collisions(obstacles, t, q, qd, qdd, L, W).first_contact()
    # the front edge reaches x = 2.7 when P is at 2.0, t = 0.4 s
    assert hit is not None and 0.38 <= hit <= 0.4 + 1e-9
    clear = ObstacleSet([square(3.0, 2.0, 0.6)])
    assert swept_collisions(clear, t, q, qd, qdd, L, W).first_contact() is None
    assert swept_collisions(ObstacleSet([]), t, q, qd, qdd, L, W).first_contact() is None


def test_sweep_tolerance_is_small():
    assert SWEEP_TOLERANCE <= 1e-3
