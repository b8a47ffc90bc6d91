"""Footprint against obstacle polygons (paper section 3e, eqs 22-27)."""

import json
import math

import numpy as np
import pytest

from mobman_ros.core.errors import PlanningInputError, PolygonError, ScenarioError
from mobman_ros.core.geometry import (
    ObstacleSet,
    footprint_corners,
    point_in_polygon,
    segments_intersect,
    validate_polygon,
)

LENGTH, WIDTH = 1.4, 1.0  # the paper's platform, m


def square(x0, y0, x1, y1):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def signed_area(poly):
    poly = np.asarray(poly)
    return 0.5 * np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])


# ---------------------------------------------------------------- segments (eqs 26-27)


@pytest.mark.parametrize(
    ("p1", "p2", "q1", "q2", "expected"),
    [
        pytest.param((0, 0), (2, 2), (0, 2), (2, 0), True, id="crossing"),
        pytest.param((0, 0), (1, 1), (3, 0), (2, 1), False, id="disjoint-lines-meet-outside"),
        pytest.param((0, 0), (1, 0), (1, 0), (1, 1), True, id="touching-at-endpoints"),
        pytest.param((0, 0), (2, 0), (1, 0), (1, 1), True, id="T-touch"),
        pytest.param((0, 0), (2, 0), (1, 1e-9), (1, 1), False, id="T-just-off"),
        pytest.param((0, 0), (2, 0), (1, 0), (3, 0), True, id="collinear-overlapping"),
        pytest.param((0, 0), (4, 0), (1, 0), (2, 0), True, id="collinear-contained"),
        pytest.param((0, 0), (1, 0), (1, 0), (2, 0), True, id="collinear-touching-end-to-end"),
        pytest.param((0, 0), (1, 0), (2, 0), (1.5, 0), False, id="collinear-disjoint"),
        pytest.param((0, 0), (1, 1), (0, 1), (1, 2), False, id="parallel-disjoint"),
    ],
)
def test_segments_intersect_cases(p1, p2, q1, q2, expected):
    assert bool(segments_intersect(p1, p2, q1, q2)) is expected
    # The answer does not depend on which segment is first or how each is oriented.
    assert bool(segments_intersect(q1, q2, p1, p2)) is expected
    assert bool(segments_intersect(p2, p1, q2, q1)) is expected


@pytest.mark.parametrize(
    ("p1", "p2", "point", "expected"),
    [
        pytest.param((0, 0), (2, 1), (1, 0.5), True, id="point-on-segment"),
        pytest.param((0, 0), (2, 1), (1, 0.6), False, id="point-off-segment"),
        pytest.param((0, 0), (2, 1), (4, 2), False, id="point-on-line-beyond-end"),
        pytest.param((0, 0), (2, 1), (2, 1), True, id="point-at-endpoint"),
        pytest.param((1, 2), (1, 2), (1, 2), True, id="same-points"),
        pytest.param((1, 2), (1, 2), (1, 2.5), False, id="distinct-points"),
        pytest.param((0, 0), (0, 0), (0, 0), True, id="points-at-origin"),
    ],
)
def test_a_segment_of_zero_length_meets_another_where_its_point_lies_on_it(p1, p2, point, expected):
    assert bool(segments_intersect(p1, p2, point, point)) is expected
    assert bool(segments_intersect(point, point, p1, p2)) is expected
    assert bool(segments_intersect(p2, p1, point, point)) is expected


def test_inexact_touching_counts():
    # Endpoints put on the other segment by arithmetic that rounds (a third of these fail
    # without the tolerance); a small real gap still separates them.
    rng = np.random.default_rng(7)
    p1, p2 = rng.uniform(-3, 3, (2, 500, 2))
    on = p1 + rng.uniform(0, 1, (500, 1)) * (p2 - p1)
    away = rng.uniform(-1, 1, (500, 2))
    assert segments_intersect(p1, p2, on, on + away).all()
    assert segments_intersect(p1, p2, on + away, on).all()
    normal = np.stack([p1[:, 1] - p2[:, 1], p2[:, 0] - p1[:, 0]], axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    side = np.sign(np.sum(away * normal, axis=1, keepdims=True))
    assert not segments_intersect(p1, p2, on + 1e-9 * side * normal, on + away).any()
    # Collinear continuation ending exactly where the first one starts.
    assert segments_intersect(p1, p2, p1 - 0.3 * (p2 - p1), p1).all()


def test_segments_match_solved_parameters_and_broadcast():
    rng = np.random.default_rng(1)
    p1, p2, q1, q2 = rng.uniform(-1, 1, (4, 2000, 2))
    got = segments_intersect(p1, p2, q1, q2)
    # Independent: solve K + s (L - K) = M + t (N - M) for s, t.
    mats = np.stack([p2 - p1, q1 - q2], axis=-1)
    st = np.linalg.solve(mats, (q1 - p1)[..., None])[..., 0]
    expected = np.all((st >= 0) & (st <= 1), axis=-1)
    np.testing.assert_array_equal(got, expected)
    assert 200 < expected.sum() < 1800
    # Leading axes broadcast: one segment against many.
    one = segments_intersect(p1[0], p2[0], q1.reshape(40, 50, 2), q2.reshape(40, 50, 2))
    assert one.shape == (40, 50)
    ref = [bool(segments_intersect(p1[0], p2[0], a, b)) for a, b in zip(q1, q2, strict=True)]
    np.testing.assert_array_equal(one.ravel(), ref)


# ---------------------------------------------------------------- footprint corners


def test_footprint_corners_heading_zero():
    corners = footprint_corners([1.0, 2.0], 0.0, LENGTH, WIDTH)
    expected = [[1.7, 1.5], [1.7, 2.5], [0.3, 2.5], [0.3, 1.5]]
    np.testing.assert_allclose(corners, expected, atol=1e-15)


def test_footprint_corners_heading_quarter_turn_with_margin():
    corners = footprint_corners([1.0, 2.0], math.pi / 2, LENGTH, WIDTH, margin=0.1)
    # Half length 0.8 now along +y, half width 0.6 along x.
    expected = [[1.6, 2.8], [0.4, 2.8], [0.4, 1.2], [1.6, 1.2]]
    np.testing.assert_allclose(corners, expected, atol=1e-15)


def test_footprint_corners_batch_ccw_and_size():
    rng = np.random.default_rng(2)
    center = rng.uniform(-5, 5, (5, 7, 2))
    heading = rng.uniform(-4, 4, (5, 7))
    corners = footprint_corners(center, heading, LENGTH, WIDTH, margin=0.05)
    assert corners.shape == (5, 7, 4, 2)
    np.testing.assert_allclose(corners.mean(axis=-2), center, atol=1e-12)
    for idx in np.ndindex(5, 7):
        assert signed_area(corners[idx]) == pytest.approx(1.5 * 1.1, rel=1e-12)
        front = corners[idx][0] - corners[idx][3]  # back-right to front-right
        np.testing.assert_allclose(
            front, 1.5 * np.array([np.cos(heading[idx]), np.sin(heading[idx])])
        )


@pytest.mark.parametrize(
    ("length", "width", "margin"),
    [(0.0, 1.0, 0.0), (1.0, -1.0, 0.0), (1.0, 1.0, -0.1), (np.nan, 1.0, 0.0), (1.0, 1.0, np.inf)],
)
def test_footprint_bad_dimensions(length, width, margin):
    with pytest.raises(ScenarioError, match="footprint"):
        footprint_corners([0, 0], 0.0, length, width, margin)
    with pytest.raises(ScenarioError, match="footprint"):
        ObstacleSet([square(0, 0, 1, 1)]).collides([0, 0], 0.0, length, width, margin)


# ---------------------------------------------------------------- point in polygon


def test_point_in_polygon_concave():
    ell = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]  # L shape
    points = np.array([[0.5, 0.5], [1.5, 0.5], [0.5, 1.5], [1.5, 1.5], [3, 0.5], [-1, 1], [0.5, 1]])
    np.testing.assert_array_equal(
        point_in_polygon(points, ell), [True, True, True, False, False, False, True]
    )
    grid = np.stack(np.meshgrid(np.linspace(-0.97, 2.93, 7), np.linspace(-0.93, 2.87, 5)), axis=-1)
    got = point_in_polygon(grid, ell)
    assert got.shape == (5, 7)
    np.testing.assert_array_equal(got, winding_inside(grid.reshape(-1, 2), ell).reshape(5, 7))


# ---------------------------------------------------------------- collides


def hits(obstacles, center, heading=0.0, margin=0.0):
    return bool(ObstacleSet(obstacles).collides(center, heading, LENGTH, WIDTH, margin))


def footprint_edges_meet(poly, center, heading, margin=0.0):
    corners = footprint_corners(center, heading, LENGTH, WIDTH, margin)
    return footprint_edges_meet_any(corners, np.asarray(poly, dtype=float))


def footprint_edges_meet_any(corners, poly):
    """Any footprint edge meets any polygon edge (eqs 22-27), all 4 x k pairs at once."""
    a = np.stack([corners, np.roll(corners, -1, axis=0)])[:, :, None]
    b = np.stack([poly, np.roll(poly, -1, axis=0)])[:, None]
    return bool(np.any(segments_intersect(a[0], a[1], b[0], b[1])))


def test_obstacle_crossing_front_edge():
    obstacle = square(0.5, -0.2, 1.0, 0.2)
    assert footprint_edges_meet(obstacle, [0, 0], 0.0)
    assert hits([obstacle], [0, 0])


def test_obstacle_inside_footprint():
    obstacle = square(-0.1, -0.1, 0.2, 0.1)
    assert not footprint_edges_meet(obstacle, [0, 0], 0.3)
    assert hits([obstacle], [0, 0], 0.3)


def test_footprint_inside_big_obstacle():
    obstacle = [(-10, -10), (10, -10), (0, 10)]
    assert not footprint_edges_meet(obstacle, [0.5, -2], 1.0)
    assert hits([obstacle], [0.5, -2], 1.0)


def test_footprint_inside_two_overlapping_obstacles():
    # The centre is inside both: a single parity count over all edges would say "outside".
    big = square(-5, -5, 5, 5)
    assert hits([big, square(-4, -4, 6, 6)], [0, 0])
    assert hits([big, big], [0, 0])


def test_footprint_in_notch_of_concave_obstacle():
    u_shape = [(-3, -3), (3, -3), (3, 3), (1, 3), (1, -1), (-1, -1), (-1, 3), (-3, 3)]
    # The centre's ray to +x crosses two walls: even, so outside.
    assert not hits([u_shape], [0, 1], math.pi / 2)  # 1.0 across a 2 m wide notch
    assert not hits([u_shape], [0, 1], 0.0)  # 1.4 across it: still fits
    assert not hits([u_shape], [0, 1], 0.0, margin=0.29)
    assert hits([u_shape], [0, 1], 0.0, margin=0.3)  # 2.0 across: touching both walls
    assert hits([u_shape], [0, 1], 0.0, margin=0.35)
    assert hits([u_shape], [0, -1.2], 0.0)  # across the bottom of the notch


def test_near_miss_becomes_hit_with_margin():
    obstacle = square(0.75, -0.2, 1.5, 0.2)  # 0.05 m in front of the front edge (x = 0.7)
    assert not hits([obstacle], [0, 0])
    assert not hits([obstacle], [0, 0], margin=0.04)
    assert hits([obstacle], [0, 0], margin=0.06)
    # Same scene turned a quarter: the front now faces +y.
    turned = [(-y, x) for x, y in obstacle]
    assert not hits([turned], [0, 0], math.pi / 2)
    assert not hits([turned], [0, 0], math.pi / 2, margin=0.04)
    assert hits([turned], [0, 0], math.pi / 2, margin=0.06)


def test_touching_counts_as_collision():
    assert hits([square(0.7, -0.2, 1.5, 0.2)], [0, 0])  # edge on the front edge
    assert hits([square(0.7, 0.5, 1.5, 1.5)], [0, 0])  # corner on corner
    assert hits([square(0.75, -0.2, 1.5, 0.2)], [0, 0], margin=0.05)  # margin equals the gap
    assert hits([square(0.5, 0.5, 0.6, 1.0)], [0, 0])  # side on side, partly
    # Rotated footprint, obstacle vertex exactly on a corner computed by the module.
    corner = footprint_corners([0.3, -0.2], 0.7, LENGTH, WIDTH)[1]
    diamond = [corner, corner + [0.5, 0.2], corner + [0.7, 0.9], corner + [0.1, 0.6]]
    assert hits([diamond], [0.3, -0.2], 0.7)
    # A hair away it is clear (the diamond points away from the footprint).
    away = corner + 1e-6 * np.array([-np.sin(0.7) + np.cos(0.7), np.cos(0.7) + np.sin(0.7)])
    shifted = [away, away + [0.5, 0.2], away + [0.7, 0.9], away + [0.1, 0.6]]
    assert not hits([shifted], [0.3, -0.2], 0.7)


def test_touching_rotated_footprints_count():
    # Obstacles placed against corners and edges computed for random poses (most of these
    # fail without the tolerance); moved 1e-9 m away they are clear.
    rng = np.random.default_rng(8)
    for _ in range(100):
        center, heading = rng.uniform(-3, 3, 2), rng.uniform(-4, 4)
        fwd = np.array([np.cos(heading), np.sin(heading)])
        left = np.array([-fwd[1], fwd[0]])
        front_right, front_left = footprint_corners(center, heading, LENGTH, WIDTH)[:2]
        # One vertex on the front-left corner, the rest ahead of the front or left of the side.
        on_corner = [np.zeros(2), 0.5 * fwd - 0.2 * left, 0.7 * fwd + 0.7 * left, 0.6 * left]
        on_corner = front_left + np.array(on_corner)
        span = front_left - front_right
        on_edge = [0.2 * span, 0.2 * span + 0.5 * fwd, 0.7 * span + 0.5 * fwd, 0.7 * span]
        on_edge = front_right + np.array(on_edge)
        for poly in (on_corner, on_edge):
            assert hits([poly], center, heading)
            assert not hits([poly + 1e-9 * fwd], center, heading)


def test_batch_shapes_match_elementwise():
    obstacles = ObstacleSet([square(-0.5, 0.8, 0.5, 1.6), [(2, -1), (3, -0.5), (2.2, 0.4)]])
    rng = np.random.default_rng(3)
    center = rng.uniform(-2, 3.5, (50, 2))
    heading = rng.uniform(-np.pi, np.pi, 50)
    flat = obstacles.collides(center, heading, LENGTH, WIDTH, 0.1)
    assert flat.shape == (50,) and flat.dtype == bool
    single = [
        bool(obstacles.collides(c, h, LENGTH, WIDTH, 0.1))
        for c, h in zip(center, heading, strict=True)
    ]
    np.testing.assert_array_equal(flat, single)
    assert 5 < flat.sum() < 45
    grid = obstacles.collides(
        center[:35].reshape(5, 7, 2), heading[:35].reshape(5, 7), LENGTH, WIDTH, 0.1
    )
    assert grid.shape == (5, 7)
    np.testing.assert_array_equal(grid.ravel(), flat[:35])
    # One centre, many headings; many centres, one heading.
    many_headings = obstacles.collides(center[0], heading, LENGTH, WIDTH, 0.1)
    assert many_headings.shape == (50,)
    np.testing.assert_array_equal(
        many_headings, [obstacles.collides(center[0], h, LENGTH, WIDTH, 0.1) for h in heading]
    )
    one_heading = obstacles.collides(center.reshape(10, 5, 2), 0.4, LENGTH, WIDTH, 0.1)
    assert one_heading.shape == (10, 5)
    np.testing.assert_array_equal(
        one_heading.ravel(), [obstacles.collides(c, 0.4, LENGTH, WIDTH, 0.1) for c in center]
    )


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
def test_empty_set_and_bad_poses():
    empty = ObstacleSet([])
    assert len(empty) == 0 and empty.to_list() == []
    got = empty.collides(np.zeros((4, 3, 2)), np.zeros(3), LENGTH, WIDTH)
    assert got.shape == (4, 3) and not got.any()
    obstacles = ObstacleSet([square(5, 5, 6, 6)])
    np.testing.assert_array_equal(
        obstacles.collides([[np.nan, 0.0], [0.0, 0.0], [0.0, 0.0]], [0.0, 0.0, np.inf], 1.0, 1.0),
        [True, False, True],
    )  # non-finite poses count as colliding
    with pytest.raises(ScenarioError, match=r"\(\.\.\., 2\)"):
        obstacles.collides([1.0, 2.0, 3.0], 0.0, 1.0, 1.0)
    with pytest.raises(ScenarioError, match="broadcast"):
        obstacles.collides(np.zeros((4, 2)), np.zeros(3), 1.0, 1.0)
    with pytest.raises(ScenarioError, match="numbers"):
        obstacles.collides(np.zeros((4, 2)), 0.0, [1.0, 2.0], 1.0)


# ---------------------------------------------------------------- ObstacleSet container


def test_obstacle_set_container_and_json_round_trip():
    cw_triangle = [(0, 0), (0, 1), (1, 0)]
    obstacles = ObstacleSet([square(0, 0, 1, 2), cw_triangle])
    assert len(obstacles) == 2
    assert isinstance(obstacles.polygons, tuple)
    assert all(p.dtype == np.float64 and p.shape[1] == 2 for p in obstacles.polygons)
    assert signed_area(obstacles.polygons[1]) == pytest.approx(0.5)  # stored CCW
    with pytest.raises(ValueError):
        obstacles.polygons[0][0, 0] = 9.0  # read-only
    text = json.dumps(obstacles.to_list())
    again = ObstacleSet(json.loads(text))
    for p, q in zip(obstacles.polygons, again.polygons, strict=True):
        np.testing.assert_array_equal(p, q)


def test_obstacle_set_errors_name_the_polygon():
    with pytest.raises(PolygonError, match="#1"):
        ObstacleSet([square(0, 0, 1, 1), [(0, 0), (1, 1), (2, 2)]])
    with pytest.raises(PolygonError, match="sequence of polygons"):
        ObstacleSet(np.array(square(0, 0, 1, 1), dtype=float))


# ---------------------------------------------------------------- validate_polygon


@pytest.mark.parametrize(
    ("points", "message"),
    [
        pytest.param("abc", "numbers", id="string"),
        pytest.param([("a", "b"), ("c", "d"), ("e", "f")], "numbers", id="strings"),
        pytest.param([(0, 0), (1, 0, 2), (1, 1)], "numbers", id="ragged"),
        pytest.param([(0, 0, 0), (1, 0, 0), (1, 1, 0)], r"\(k, 2\)", id="three-columns"),
        pytest.param([0, 1, 2, 3], r"\(k, 2\)", id="flat"),
        pytest.param([(0, 0), (1, 1)], "at least 3", id="two-points"),
        pytest.param([(0, 0), (1, 0), (0, 0)], "at least 3", id="two-points-closed"),
        pytest.param(np.zeros((0, 2)), "at least 3", id="empty"),
        pytest.param([(0, 0), (1, np.nan), (1, 1)], "finite", id="nan"),
        pytest.param([(0, 0), (np.inf, 0), (1, 1)], "finite", id="inf"),
        pytest.param([(0, 0), (1, 0), (1, 0), (1, 1)], "coincide", id="repeated-vertex"),
        pytest.param([(0, 0), (1, 0), (2, 0)], "area", id="collinear"),
        pytest.param([(0, 0), (0.1, 0.1), (0.3, 0.3), (0.2, 0.2)], "area|fold", id="collinear-4"),
        pytest.param([(0, 0), (1, 1e-14), (2, 0)], "area", id="near-zero-area"),
        pytest.param(
            [(0, 0), (1, 0), (1, 1), (1 - 1e-10, 1), (1 - 1e-10, 1e-10), (0, 1e-10)],
            "near zero",
            id="sliver",
        ),
        pytest.param([(0, 0), (1, 1), (1, 0), (0, 1)], "intersect", id="bowtie"),
        pytest.param([(0, 0), (2, 0), (2, 2), (1, 0), (0, 2)], "intersect", id="touches-own-edge"),
        pytest.param([(0, 0), (2, 0), (2, 1), (3, 1), (1, 1), (0, 1)], "fold", id="spike"),
        pytest.param(
            [(0, 0), (3, 0), (3, 3), (0, 3), (0, 1), (2, 1), (2, 2), (0, 2)],
            "intersect",
            id="overlapping-collinear-edges",
        ),
    ],
)
def test_validate_polygon_rejects(points, message):
    with pytest.raises(PolygonError, match=message) as info:
        validate_polygon(points, name="table")
    assert "table" in str(info.value)
    assert isinstance(info.value, PlanningInputError)


def test_validate_polygon_orientation_and_closing_point():
    ccw = validate_polygon([(0, 0), (2, 0), (2, 1), (0, 1)])
    assert ccw.dtype == np.float64 and ccw.shape == (4, 2)
    assert signed_area(ccw) == pytest.approx(2.0)
    cw = validate_polygon([(0, 0), (0, 1), (2, 1), (2, 0)])
    assert signed_area(cw) == pytest.approx(2.0)
    assert {tuple(v) for v in cw} == {(0, 0), (0, 1), (2, 1), (2, 0)}
    closed = validate_polygon([(0, 0), (2, 0), (2, 1), (0, 1), (0, 0)])
    np.testing.assert_array_equal(closed, ccw)
    # A straight-through vertex is redundant but harmless.
    assert validate_polygon([(0, 0), (1, 0), (2, 0), (2, 1)]).shape == (4, 2)
    # The message without a name still says what it is about.
    with pytest.raises(PolygonError, match="obstacle polygon: "):
        validate_polygon([(0, 0), (1, 1)])


# ---------------------------------------------------------------- against references


def winding_inside(points, poly):
    """Independent point-in-polygon: total turning angle of the vertices seen from the point."""
    rel = np.asarray(poly, dtype=float)[None] - np.asarray(points, dtype=float)[:, None]
    ang = np.arctan2(rel[..., 1], rel[..., 0])
    turn = np.roll(ang, -1, axis=1) - ang
    turn = (turn + np.pi) % (2 * np.pi) - np.pi
    return np.abs(turn.sum(axis=1)) > np.pi


def boundary_samples(poly, spacing):
    poly = np.asarray(poly, dtype=float)
    out = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        n = int(np.ceil(np.hypot(*(b - a)) / spacing)) + 1
        out.append(a + np.linspace(0, 1, n)[:, None] * (b - a))
    return np.concatenate(out)


def reference_hit(poly, center, heading, half_length, half_width, grow, spacing):
    """Brute force: sampled boundaries, a point-in-rectangle test and winding numbers."""
    cos, sin = np.cos(heading), np.sin(heading)
    local = np.array([[1, -1], [1, 1], [-1, 1], [-1, -1]]) * [half_length, half_width]
    rect = center + local @ np.array([[cos, sin], [-sin, cos]])
    if (
        winding_inside([center], poly)[0]
        or winding_inside(boundary_samples(rect, spacing), poly).any()
    ):
        return True
    rel = boundary_samples(poly, spacing) - center
    along = rel @ [cos, sin]
    across = rel @ [-sin, cos]
    return bool(
        np.any((np.abs(along) <= half_length + grow) & (np.abs(across) <= half_width + grow))
    )


def random_polygon(rng):
    """A random simple polygon: star-shaped (sorted angles) or an axis-aligned rectangle."""
    center = rng.uniform(-2, 2, 2)
    if rng.random() < 0.3:
        half = rng.uniform(0.05, 1.5, 2)
        return square(*(center - half), *(center + half))
    k = rng.integers(3, 9)
    while True:  # every angular gap below pi: star-shaped about the centre, hence simple
        angles = np.sort(rng.uniform(0, 2 * np.pi, k))
        gaps = np.diff(np.append(angles, angles[0] + 2 * np.pi))
        if gaps.min() > 0.05 and gaps.max() < np.pi - 0.05:
            break
    radii = rng.uniform(0.05, 2.0, k) * rng.uniform(0.2, 1.5)
    return center + np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)


def test_collides_against_brute_force_reference():
    rng = np.random.default_rng(4)
    spacing = 0.01
    outcomes = {"hit": 0, "clear": 0, "grazing": 0}
    for _ in range(300):
        poly = random_polygon(rng)
        obstacles = ObstacleSet([poly])
        center = rng.uniform(-3, 3, 2)
        heading = rng.uniform(-np.pi, np.pi)
        length, width = rng.uniform(0.1, 2.0, 2)
        margin = rng.choice([0.0, rng.uniform(0, 0.3)])
        a, b = length / 2 + margin, width / 2 + margin
        got = bool(obstacles.collides(center, heading, length, width, margin))
        sure = reference_hit(poly, center, heading, a, b, 0.0, spacing)
        if sure:
            assert got, (poly, center, heading, length, width, margin)
        if got:
            # Any real contact lies within spacing / 2 of an obstacle sample, hence inside
            # the rectangle grown by spacing.
            assert reference_hit(poly, center, heading, a, b, spacing, spacing)
        outcomes["hit" if sure else "grazing" if got else "clear"] += 1
    assert outcomes["hit"] > 50 and outcomes["clear"] > 50
    assert outcomes["grazing"] < 10


def literal_section_3e(polygons, center, heading, length, width, margin):
    """Eqs 22-27 as the paper states them, from the module's own building blocks."""
    corners = footprint_corners(center, heading, length, width, margin)
    cos, sin = np.cos(heading), np.sin(heading)
    a, b = length / 2 + margin, width / 2 + margin
    for poly in polygons:
        if footprint_edges_meet_any(corners, poly):
            return True
        rel = poly - center
        if np.any((np.abs(rel @ [cos, sin]) <= a) & (np.abs(rel @ [-sin, cos]) <= b)):
            return True  # the footprint encloses an obstacle vertex
        if point_in_polygon(corners[0], poly):
            return True  # the obstacle encloses the footprint
    return False


def test_collides_equals_literal_edge_pair_test():
    rng = np.random.default_rng(5)
    polygons = [validate_polygon(random_polygon(rng)) for _ in range(3)]
    obstacles = ObstacleSet(polygons)
    center = rng.uniform(-4, 4, (400, 2))
    heading = rng.uniform(-np.pi, np.pi, 400)
    got = obstacles.collides(center, heading, LENGTH, WIDTH, 0.1)
    expected = [
        literal_section_3e(polygons, c, h, LENGTH, WIDTH, 0.1)
        for c, h in zip(center, heading, strict=True)
    ]
    np.testing.assert_array_equal(got, expected)
    assert 50 < got.sum() < 350


def test_collides_equals_literal_test_on_exact_touching_grid():
    # Heading 0 and coordinates on a 0.25 m grid: many edges touch exactly.
    rng = np.random.default_rng(6)
    length, width = 1.5, 1.0
    for _ in range(60):
        x0, y0 = rng.integers(-8, 8, 2) * 0.25
        w, h = rng.integers(1, 8, 2) * 0.25
        poly = validate_polygon(square(x0, y0, x0 + w, y0 + h))
        obstacles = ObstacleSet([poly])
        center = rng.integers(-10, 10, (20, 2)) * 0.25
        got = obstacles.collides(center, 0.0, length, width)
        expected = [literal_section_3e([poly], c, 0.0, length, width, 0.0) for c in center]
        np.testing.assert_array_equal(got, expected)
        # Exact reference on the grid: closed boxes overlap or touch.
        ref = (np.abs(center[:, 0] - (x0 + w / 2)) <= (length + w) / 2) & (
            np.abs(center[:, 1] - (y0 + h / 2)) <= (width + h) / 2
        )
        np.testing.assert_array_equal(got, ref)
