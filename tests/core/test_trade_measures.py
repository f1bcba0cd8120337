"""The trade's pure measures against synthetic cases whose answer is known: the silhouette
difference, the Pareto front, and the angle measure (core.normal_error, as bench/trade.py
uses it) on normals turned by a known angle."""

import math

import numpy as np
import pytest

from analytic_bump.core import height, normal_error, teapot

from ...bench import trade_measures


def _square(shape, top, left, size, value=1.0):
    a = np.zeros(shape)
    a[top:top + size, left:left + size] = value
    return a


def test_silhouette_counts_the_symmetric_difference():
    a = _square((64, 80), 10, 10, 20)
    b = _square((64, 80), 10, 15, 20)  # moved right by 5: 5 columns leave, 5 arrive, 20 rows
    assert trade_measures.silhouette_px(a, b) == 200
    assert trade_measures.silhouette_px(b, a) == 200
    assert trade_measures.silhouette_px(a, a) == 0
    assert trade_measures.silhouette_px(np.zeros((64, 80)), a) == 400  # bump-like: nothing moves


def test_silhouette_threshold_and_nan():
    ref = _square((8, 8), 0, 0, 4)  # 16 covered
    soft = _square((8, 8), 0, 0, 4, value=0.6)  # still covered (> 0.5)
    faint = _square((8, 8), 0, 0, 4, value=0.4)  # not covered
    assert trade_measures.silhouette_px(soft, ref) == 0
    assert trade_measures.silhouette_px(faint, ref) == 16
    nan = ref.copy()
    nan[0, 0] = np.nan  # a NaN pixel is not coverage
    assert trade_measures.silhouette_px(nan, ref) == 1
    with pytest.raises(ValueError):
        trade_measures.silhouette_px(ref, np.zeros((8, 9)))


def test_pareto_front_of_a_known_set():
    cost = [1, 2, 3, 4, 2, 5, np.nan, 0.5]
    error = [10, 5, 7, 1, 6, 1, 0.1, np.inf]
    # (3, 7) is beaten by (2, 5); (2, 6) too; (5, 1) by (4, 1); NaN and inf are never on it.
    assert trade_measures.pareto_front(cost, error) == [0, 1, 3]


def test_pareto_front_matches_a_brute_force_dominance_check():
    rng = np.random.default_rng(7)
    for _ in range(20):
        c = rng.integers(0, 8, 30).astype(float)  # integer grid: many ties
        e = rng.integers(0, 8, 30).astype(float)
        want = set()
        for i in range(30):
            beaten = any(c[j] <= c[i] and e[j] <= e[i] and (c[j] < c[i] or e[j] < e[i]) for j in range(30))
            if not beaten:
                want.add((c[i], e[i]))
        got = trade_measures.pareto_front(c, e)
        assert {(c[i], e[i]) for i in got} == want  # every non-dominated value, once each
        assert len(got) == len(want)
        assert list(np.argsort(c[got], kind="stable")) == list(range(len(got)))


def _rotate(v, axis, angle):
    """Rodrigues' rotation of the rows of v about unit axes by angle (radians)."""
    k = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    return (v * np.cos(angle) + np.cross(k, v) * np.sin(angle)
            + k * np.sum(k * v, axis=-1, keepdims=True) * (1 - np.cos(angle)))


def test_angle_measure_recovers_a_known_tilt():
    """At amplitude 0 the exact normal of p^ is the patch normal; an independent one is the
    cross product of finite-difference tangents.  Shading normals tilted from it by a known
    angle, under a rotated and scaled object and seen from the back, measure as that angle."""
    rng = np.random.default_rng(3)
    m = 2000
    patch = rng.integers(0, 32, m)
    u, v = rng.uniform(0.1, 0.9, (2, m))
    eps = 1e-6
    fd_u = (teapot.evaluate_points(patch, u + eps, v)["position"]
            - teapot.evaluate_points(patch, u - eps, v)["position"]) / (2 * eps)
    fd_v = (teapot.evaluate_points(patch, u, v + eps)["position"]
            - teapot.evaluate_points(patch, u, v - eps)["position"]) / (2 * eps)
    n = np.cross(fd_u, fd_v)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    theta = rng.uniform(0.0, 30.0, m)
    tilted = _rotate(n, fd_u, np.radians(theta)[:, None])  # fd_u is perpendicular to n
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 deg about z
    world = np.eye(4)
    world[:3, :3] = rot * 2.5  # uniform scale: normals turn like vectors
    backfacing = rng.random(m) < 0.3
    shading = (tilted @ rot.T) * np.where(backfacing, -1.0, 1.0)[:, None]
    hs = height.HeightSettings(pattern="WAVES", amplitude=0.0)
    got = normal_error.angle_errors(hs, world, shading, patch, u, v, backfacing)
    # measured: within 2e-6 deg of theta (finite-difference tangents, eps = 1e-6)
    assert np.abs(got - theta).max() < 1e-4
    stats = normal_error.summary(got)
    assert stats["median"] == pytest.approx(np.median(theta), abs=1e-4)
    assert stats["p95"] == pytest.approx(np.percentile(theta, 95), abs=1e-4)
    assert stats["max"] == pytest.approx(theta.max(), abs=1e-4)
    assert normal_error.summary([np.nan]) == {"median": None, "p95": None, "max": None}


def test_image_error_stats():
    e = np.arange(100, dtype=np.float64).reshape(10, 10) / 100.0  # 0.00 .. 0.99
    s = trade_measures.image_error_stats(e)
    assert s["mean"] == pytest.approx(0.495, abs=1e-12)
    assert s["p95"] == pytest.approx(0.9405, abs=1e-12)  # numpy's linear percentile of 0..0.99
    e[0, 0] = np.nan
    assert trade_measures.image_error_stats(e)["mean"] == pytest.approx(sum(range(1, 100)) / 99 / 100, abs=1e-12)
    assert trade_measures.image_error_stats(np.full((2, 2), np.nan)) == {"mean": None, "p95": None}


def test_crop_border_fractions():
    b = trade_measures.crop_border((1920, 1080), (960, 270, 480, 540))
    assert b == {"min_x": 0.5, "max_x": 0.75, "min_y": 0.25, "max_y": 0.75}
    top_left = trade_measures.crop_border((100, 50), (0, 0, 10, 5))
    assert top_left["min_y"] == pytest.approx(0.9) and top_left["max_y"] == 1.0
    for bad in ((0, 0, 0, 5), (95, 0, 10, 5), (0, -1, 10, 5)):
        with pytest.raises(ValueError):
            trade_measures.crop_border((100, 50), bad)


def _square_at(depth, side, x0=0.0):
    return np.array([[x0, 0, -depth], [x0 + side, 0, -depth], [x0 + side, side, -depth], [x0, side, -depth]], float)


def test_diced_triangles_of_a_square_facing_the_camera():
    # side 1 at depth 10, focal 100 px: every edge is 10 px long, so 10 segments at 1 px,
    # 5 at 2 px, 4 at 3 px (ceil 3.33): a 10 x 10 grid is 200 triangles
    eye = np.eye(4)
    for tol, t in ((1.0, 10), (2.0, 5), (3.0, 4), (100.0, 1)):
        assert trade_measures.diced_triangles(_square_at(10, 1), [(0, 1, 2, 3)], eye, 100.0, tol) == 2 * t * t


def test_diced_triangles_uses_each_edges_depth_and_the_longer_opposite_edge():
    # a quad whose near edge (depth 5) is 20 px and far edge (depth 10) is 10 px; its sides
    # run from depth 5 to 10 (world length 5, midpoint depth 7.5: 66.7 px, foreshortening ignored)
    v = np.array([[0, 0, -5], [1, 0, -5], [1, 0, -10], [0, 0, -10]], float)
    side = math.ceil(5.0 * 100 / 7.5)  # 67
    assert trade_measures.diced_triangles(v, [(0, 1, 2, 3)], np.eye(4), 100.0, 1.0) == 2 * 20 * side
    # the camera moved back 5 along +z: every depth grows by 5
    m = np.eye(4)
    m[2, 3] = -5.0
    side_back = 40  # 5 x 100 / 12.5 exactly: no extra segment
    assert trade_measures.diced_triangles(v, [(0, 1, 2, 3)], m, 100.0, 1.0) == 2 * 10 * side_back


def test_diced_triangles_splits_a_triangle_into_three_quads():
    # right triangle, legs 1 at depth 10, focal 100: legs 10 px; the sub-quads' edges are half
    # legs (5 px), centre-to-midpoint lengths computed here by hand
    v = np.array([[0, 0, -10], [1, 0, -10], [0, 1, -10]], float)
    c = v.mean(axis=0)
    m01, m12, m20 = (v[0] + v[1]) / 2, (v[1] + v[2]) / 2, (v[2] + v[0]) / 2
    expected = 0
    for quad in ((v[0], m01, c, m20), (v[1], m12, c, m01), (v[2], m20, c, m12)):
        t = [math.ceil(float(np.linalg.norm(quad[(i + 1) % 4] - quad[i])) * 100 / 10 - 1e-9) for i in range(4)]
        expected += 2 * max(t[0], t[2]) * max(t[1], t[3])
    assert trade_measures.diced_triangles(v, [(0, 1, 2)], np.eye(4), 100.0, 1.0) == expected
    # by hand: (5, 4, 4, 5) -> 5 x 5; (8, 3, 4, 5) twice -> 8 x 5 (half legs 5 px, half hypotenuse 7.07,
    # centre to a leg's midpoint sqrt(5)/6 = 3.73 px, to the hypotenuse's 2.36 px)
    assert expected == 50 + 80 + 80
