"""Bezier patch evaluation against independent float64 checks."""

import numpy as np
import pytest

from analytic_bump.core import bezier, teapot

RNG = np.random.default_rng(20261214)


def de_casteljau(P, u, v):
    """Independent reference: repeated linear interpolation (no Bernstein formulas)."""
    def curve(pts, t):
        pts = [np.asarray(p, float) for p in pts]
        while len(pts) > 1:
            pts = [(1 - t) * a + t * b for a, b in zip(pts[:-1], pts[1:])]
        return pts[0]

    return curve([curve(P[i], v) for i in range(4)], u)


def test_basis_partition_of_unity_and_derivatives():
    t = RNG.random(100)
    assert np.allclose(bezier.basis(t).sum(-1), 1.0, atol=1e-15)
    assert np.allclose(bezier.basis(t, 1).sum(-1), 0.0, atol=1e-13)
    h = 1e-6
    fd = (bezier.basis(t + h) - bezier.basis(t - h)) / (2 * h)
    assert np.allclose(fd, bezier.basis(t, 1), atol=1e-8)
    fd2 = (bezier.basis(t + h, 1) - bezier.basis(t - h, 1)) / (2 * h)
    assert np.allclose(fd2, bezier.basis(t, 2), atol=1e-7)


def test_points_match_de_casteljau():
    P = teapot.patches()
    for k in range(32):
        u, v = RNG.random(2)
        got = bezier.evaluate(P[k], u, v)["position"]
        assert np.allclose(got, de_casteljau(P[k], u, v), atol=1e-12)


@pytest.mark.parametrize("name,du,dv", [("dp_du", 1, 0), ("dp_dv", 0, 1)])
def test_first_derivatives_against_central_differences(name, du, dv):
    P = teapot.patches()
    k = RNG.integers(0, 32, 500)
    u, v = RNG.uniform(0.01, 0.99, (2, 500))
    h = 1e-5
    plus = bezier.evaluate(P[k], u + du * h, v + dv * h)["position"]
    minus = bezier.evaluate(P[k], u - du * h, v - dv * h)["position"]
    fd = (plus - minus) / (2 * h)
    exact = bezier.evaluate(P[k], u, v)[name]
    assert np.abs(fd - exact).max() <= 1e-7 * teapot.size()


def test_second_derivatives_against_central_differences():
    P = teapot.patches()
    k = RNG.integers(0, 32, 500)
    u, v = RNG.uniform(0.01, 0.99, (2, 500))
    h = 1e-5

    def e(uu, vv):
        return bezier.evaluate(P[k], uu, vv)

    ex = e(u, v)
    checks = {
        "d2p_du2": (e(u + h, v)["dp_du"] - e(u - h, v)["dp_du"]) / (2 * h),
        "d2p_dudv": (e(u, v + h)["dp_du"] - e(u, v - h)["dp_du"]) / (2 * h),
        "d2p_dv2": (e(u, v + h)["dp_dv"] - e(u, v - h)["dp_dv"]) / (2 * h),
    }
    for name, fd in checks.items():
        assert np.abs(fd - ex[name]).max() <= 1e-6 * teapot.size(), name


def test_grid_equals_scattered_evaluation():
    N = 7
    g = bezier.evaluate_grid(teapot.patches(), N, second=True)
    t = np.linspace(0, 1, N + 1)
    uu, vv = np.meshgrid(t, t)
    for k in (0, 13, 21, 30):
        s = bezier.evaluate(teapot.patches()[k], uu, vv)
        for name in s:
            assert np.allclose(g[name][k], s[name], atol=1e-12), name


def test_collapsed_edges_detects_a_synthetic_pole():
    P = RNG.random((4, 4, 3))
    P[:, 0] = P[0, 0]  # the v = 0 edge collapses
    assert bezier.collapsed_edges(P) == ["v0"]
    assert bezier.collapsed_edges(RNG.random((4, 4, 3))) == []
