"""The trade's pure measures against synthetic cases whose answer is known: the silhouette
difference, the Pareto front, and the angle measure (core.normal_error, as scripts/trade.py
uses it) on normals turned by a known angle."""

import numpy as np
import pytest

from analytic_bump.core import height, normal_error, teapot, trade_measures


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
    stats = trade_measures.angle_stats(got)
    assert stats["median"] == pytest.approx(np.median(theta), abs=1e-4)
    assert stats["p95"] == pytest.approx(np.percentile(theta, 95), abs=1e-4)
    assert stats["max"] == pytest.approx(theta.max(), abs=1e-4)
    assert trade_measures.angle_stats([np.nan]) == {"median": None, "p95": None, "max": None}
