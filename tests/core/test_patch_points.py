"""core.bezier.evaluate_patch / core.teapot.evaluate_patch_points (the adaptive twin's fast
scattered evaluation): the same values as the per-point evaluator, derivatives matching finite
differences of the position, and the pole limit normals."""

import numpy as np
import pytest

from analytic_bump.core import bezier, shape, teapot


def test_evaluate_patch_matches_the_per_point_evaluator_and_finite_differences():
    rng = np.random.default_rng(3)
    for k in range(32):
        u, v = rng.random(200), rng.random(200)
        fast = bezier.evaluate_patch(teapot.patches()[k], u, v)
        ref = bezier.evaluate(teapot.patches()[k], u, v)
        for key in ref:
            assert np.abs(fast[key] - ref[key]).max() <= 1e-12 * teapot.size(), (k, key)
        h = 1e-6
        fu = (bezier.evaluate_patch(teapot.patches()[k], u + h, v)["position"]
              - bezier.evaluate_patch(teapot.patches()[k], u - h, v)["position"]) / (2 * h)
        fv = (bezier.evaluate_patch(teapot.patches()[k], u, v + h)["dp_du"]
              - bezier.evaluate_patch(teapot.patches()[k], u, v - h)["dp_du"]) / (2 * h)
        # central differences at h = 1e-6: measured errors up to 1.5e-10 of the teapot's size
        assert np.abs(fu - fast["dp_du"]).max() <= 2e-9 * teapot.size()
        assert np.abs(fv - fast["d2p_dudv"]).max() <= 2e-9 * teapot.size()


def test_patch_points_normals_match_including_poles():
    for k in range(32):
        t = np.linspace(0.0, 1.0, 17)
        u, v = np.meshgrid(t, t)
        u, v = u.ravel(), v.ravel()  # grid points: the collapsed edges included
        fast = teapot.evaluate_patch_points(k, u, v)["normal"]
        ref = teapot.evaluate_points(np.full(len(u), k), u, v)["normal"]
        assert np.isfinite(fast).all()
        assert np.abs(fast - ref).max() <= 1e-12, k


@pytest.mark.parametrize("lattice_per_point", [0, 10 ** 6], ids=["per-point", "lattice"])
def test_both_sums_over_j_match_the_per_point_evaluator(monkeypatch, lattice_per_point):
    """Points on few distinct parameters (as a twin's cells place them), summed per point and
    on the lattice of distinct (u, v): both as ``bezier.evaluate``; measured agreement 1.3e-15
    of the teapot's size."""
    monkeypatch.setattr(bezier, "LATTICE_PER_POINT", lattice_per_point)
    rng = np.random.default_rng(5)
    for k in (0, 13, 20, 28):
        u = rng.integers(0, 9, 300) / 8.0
        v = rng.integers(0, 13, 300) / 12.0
        fast = bezier.evaluate_patch(teapot.patches()[k], u, v)
        ref = bezier.evaluate(teapot.patches()[k], u, v)
        for key in ref:
            assert np.abs(fast[key] - ref[key]).max() <= 1e-12 * teapot.size(), (k, key)


def test_runs_of_patches_match_one_patch_at_a_time():
    """``teapot.evaluate_patch_points`` and ``shape.point_derivatives`` with one patch id per
    point (runs, as the mesh builder's blocks cut them): as ``evaluate_points`` and each patch
    on its own, pole limits included (patch 20 is the knob's top: its v = 0 edge collapses).  Measured: 6e-15 apart,
    the normal's derivatives 4e-14."""
    t = np.linspace(0.0, 1.0, 9)
    u, v = (x.ravel() for x in np.meshgrid(t, t))
    ids = np.repeat(np.array([3, 3, 24, 20, 0]), len(u))[40:-17]  # runs cut anywhere
    uu = np.tile(u, 5)[40:-17]
    vv = np.tile(v, 5)[40:-17]
    d = teapot.evaluate_patch_points(ids, uu, vv)
    ref = teapot.evaluate_points(ids, uu, vv)
    for key in ("position", "dp_du", "d2p_dudv", "normal"):
        assert np.abs(d[key] - ref[key]).max() <= 1e-12 * max(teapot.size(), 1.0), key
    P = teapot.patches()
    n_u, n_v = shape.point_derivatives(P, d, uu, vv, bezier.patch_scale(P)[ids], patch=ids)
    nets = P[ids]  # the reference: every point with its own net
    r_u, r_v = shape.point_derivatives(nets, ref, uu, vv, bezier.patch_scale(nets))
    assert np.isfinite(n_u).all() and np.isfinite(n_v).all()
    assert np.abs(n_u - r_u).max() <= 1e-12 and np.abs(n_v - r_v).max() <= 1e-12


def test_points_scattered_over_the_patches_come_back_in_their_order():
    """Points in more runs than there are patches (a twin's sampled triangles, picked at
    random) are evaluated patch by patch and put back in order: as ``evaluate_points`` point
    for point, collapsed edges included (v = 0 on the knob's patch 20).  Measured: 2.6e-12
    apart at most (the normal beside a pole), positions 3e-15."""
    rng = np.random.default_rng(11)
    ids = rng.integers(0, 32, 4000)
    u, v = rng.random(4000), rng.random(4000)
    v[ids == 20] *= rng.integers(0, 2, (ids == 20).sum())  # half of the knob's points on its pole
    d = teapot.evaluate_patch_points(ids, u, v)
    ref = teapot.evaluate_points(ids, u, v)
    for key in ref:
        tol = 1e-11 if key == "normal" else 1e-12 * max(teapot.size(), 1.0)
        assert np.abs(d[key] - ref[key]).max() <= tol, key
