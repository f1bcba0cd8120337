"""core.bezier.evaluate_patch / core.teapot.evaluate_patch_points (the adaptive twin's fast
scattered evaluation): the same values as the per-point evaluator, derivatives matching finite
differences of the position, and the pole limit normals."""

import math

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


def test_a_cells_grid_is_the_patch_at_the_cells_points():
    """``teapot.evaluate_cell_grids`` (each cell as its own Bezier piece, ``bezier.sub_patch``,
    its grid as tensor products): the patch's values at origin + scale (i / nu, j / nv), row by
    row, as ``evaluate_points`` gives them point by point, derivatives in the patch's (u, v),
    for cells of 2 x 2, 4 x 4 and 5 x 5 splits (the knob's patch 20 beside its pole among them).
    Measured: 4e-15 apart (positions), 1.4e-13 (second derivatives) on a teapot of size 8.3."""
    rng = np.random.default_rng(2)
    for split in (2, 4, 5):
        cells = 40
        patch = rng.integers(0, 32, cells)
        patch[:4] = 20
        origin = rng.integers(0, split, (cells, 2)) / split
        origin[:4, 1] = 0.0  # the knob's cells on its collapsed v = 0 edge
        d = teapot.evaluate_cell_grids(patch, origin, 1.0 / split, 7, 5)
        tu, tv = np.meshgrid(np.arange(1, 7) / 7, np.arange(1, 5) / 5)  # rows of v, u fastest
        u = (origin[:, 0, None] + tu.ravel()[None, :] / split).ravel()
        v = (origin[:, 1, None] + tv.ravel()[None, :] / split).ravel()
        assert np.abs(d["u"] - u).max() <= 1e-15 and np.abs(d["v"] - v).max() <= 1e-15
        ref = teapot.evaluate_points(np.repeat(patch, 24), u, v)
        for key in ref:
            tol = 1e-11 if key == "normal" else 1e-12 * max(teapot.size(), 1.0)
            assert np.abs(d[key] - ref[key]).max() <= tol, (split, key)


def test_a_sub_patch_is_the_patch_over_its_rectangle():
    """``bezier.sub_patch``: the piece's own Bernstein sum at (t, w) is the patch's at
    origin + scale (t, w), for any rectangle (here random ones), by ``bezier.evaluate``."""
    rng = np.random.default_rng(4)
    k = rng.integers(0, 32, 50)
    origin, scale = rng.random((50, 2)) * 0.6, 0.1 + 0.3 * rng.random(50)
    Q = bezier.sub_patch(teapot.patches()[k], origin, scale)
    t, w = rng.random(50), rng.random(50)
    piece = bezier.evaluate(Q, t, w)["position"]
    whole = bezier.evaluate(teapot.patches()[k], origin[:, 0] + scale * t, origin[:, 1] + scale * w)["position"]
    assert np.abs(piece - whole).max() <= 1e-12 * teapot.size()


def _bernstein_sum(P, u, v, a, b):
    """d^a/du^a d^b/dv^b of sum_ij B_i(u) B_j(v) P[i, j] at one point, in float64 from the
    Bernstein polynomials' derivatives written out (the test's own reference)."""
    def derivative(i, t, order):
        # d^order/dt^order of C(3, i) t^i (1 - t)^(3 - i), expanded by Leibniz's rule
        total = 0.0
        for m in range(order + 1):
            p, q = i - m, 3 - i - (order - m)
            if p < 0 or q < 0:
                continue
            total += (math.comb(order, m) * math.perm(i, m) * math.perm(3 - i, order - m) * (-1) ** (order - m)
                      * t ** p * (1.0 - t) ** q)
        return math.comb(3, i) * total
    return sum(derivative(i, u, a) * derivative(j, v, b) * P[i, j] for i in range(4) for j in range(4))


@pytest.mark.parametrize("lattice_per_point", [0, 10 ** 6], ids=["per-point", "lattice"])
def test_a_lattice_of_points_is_evaluated_into_the_columns_given(monkeypatch, lattice_per_point):
    """``bezier.evaluate_lattice`` on points given by indices into distinct parameters, both
    sums over j, written into columns of larger arrays (the others untouched): every quantity
    against the Bernstein sum written out.  Measured: 7e-16 of the teapot's size apart."""
    monkeypatch.setattr(bezier, "LATTICE_PER_POINT", lattice_per_point)
    rng = np.random.default_rng(9)
    for k in (0, 7, 20, 31):
        P = teapot.patches()[k]
        points = bezier.Lattice(np.sort(rng.random(7)), np.sort(rng.random(5)), rng.integers(0, 7, 60),
                                rng.integers(0, 5, 60))
        out = {key: np.full((3, 100), 7.0) for key in bezier.ORDERS}
        got = bezier.evaluate_lattice(P, points, out={key: x[:, 20:80] for key, x in out.items()})
        for key, (a, b) in bezier.ORDERS.items():
            ref = np.array([_bernstein_sum(P, points.u[i], points.v[j], a, b) for i, j in zip(points.iu, points.iv)])
            assert np.abs(got[key] - ref).max() <= 1e-14 * teapot.size(), (k, key)
            assert np.array_equal(out[key][:, 20:80].T, got[key])
            assert (out[key][:, :20] == 7.0).all() and (out[key][:, 80:] == 7.0).all()


def test_a_compacted_lattice_keeps_the_points_and_only_the_parameters_they_use():
    rng = np.random.default_rng(10)
    u, v = np.sort(rng.random(30)), np.sort(rng.random(20))
    iu, iv = rng.choice(30, 12), rng.choice(20, 12)
    small = bezier.Lattice(u, v, iu, iv).compacted()
    assert np.array_equal(small.u[small.iu], u[iu]) and np.array_equal(small.v[small.iv], v[iv])
    assert np.array_equal(small.u, np.unique(u[iu])) and np.array_equal(small.v, np.unique(v[iv]))
    whole = bezier.Lattice(u, v, np.arange(30), np.arange(30) % 20).compacted()
    assert whole.u is u and whole.v is v  # nothing to drop: no copy
