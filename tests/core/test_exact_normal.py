"""n_u, n_v (core.shape), the exact bump normal (core.bump.exact_normal) and the fold/grazing
measure (core.fold), against independent float64 finite differences of n and of p^ itself."""

import numpy as np
import pytest

from analytic_bump.core import bump, fold, height, shape, teapot

RNG = np.random.default_rng(11)
POLES = [k for k in range(32) if teapot.collapsed_edges()[k]]  # lid top and bottom: v = 0


def _normal(k, u, v):
    return teapot.evaluate_points(k, u, v)["normal"]


def _every_patch(per_patch=60, lo=0.03):
    k = np.repeat(np.arange(32), per_patch)
    u, v = RNG.uniform(lo, 1 - lo, (2, k.size))
    return k, u, v


def test_normal_derivatives_match_finite_differences_on_every_patch():
    k, u, v = _every_patch()
    n_u, n_v = shape.teapot_point_derivatives(k, u, v)
    eps = 1e-6
    fd_u = (_normal(k, u + eps, v) - _normal(k, u - eps, v)) / (2 * eps)
    fd_v = (_normal(k, u, v + eps) - _normal(k, u, v - eps)) / (2 * eps)
    scale = np.maximum(np.linalg.norm(fd_u, axis=-1), np.linalg.norm(fd_v, axis=-1)).max()
    # measured: 2.2e-9 of the largest |n_u| (central differences, eps = 1e-6)
    for k_ in range(32):
        sel = k == k_
        assert np.abs(n_u[sel] - fd_u[sel]).max() <= 1e-7 * scale, k_
        assert np.abs(n_v[sel] - fd_v[sel]).max() <= 1e-7 * scale, k_


@pytest.mark.parametrize("patch", POLES)
def test_pole_limits_match_one_sided_differences(patch):
    """At the collapsed edge v = 0 the interior formula divides 0 by 0; the limits must match
    second-order one-sided differences of n from inside the patch, and the interior values
    close to the edge."""
    u = np.linspace(0.0, 1.0, 41)
    k = np.full(u.shape, patch)
    zero = np.zeros_like(u)
    n_u, n_v = shape.teapot_point_derivatives(k, u, zero)
    assert np.isfinite(n_u).all() and np.isfinite(n_v).all()
    h = 1e-4
    n0, n1, n2 = _normal(k, u, zero), _normal(k, u, zero + h), _normal(k, u, zero + 2 * h)
    fd_v = (-3 * n0 + 4 * n1 - n2) / (2 * h)
    eps = 1e-6
    fd_u = (_normal(k, np.clip(u + eps, 0, 1), zero) - _normal(k, np.clip(u - eps, 0, 1), zero)) / (
        np.clip(u + eps, 0, 1) - np.clip(u - eps, 0, 1))[:, None]
    size = np.linalg.norm(fd_v, axis=-1).max()
    assert size > 0.1  # the knob top and bottom are curved: n_v is far from 0 there
    # measured: |n_v - fd_v| <= 2.6e-8 (the O(h^2) error); |n_u - fd_u| <= 1e-9
    assert np.abs(n_v - fd_v).max() <= 1e-6 * size
    assert np.abs(n_u - fd_u).max() <= 1e-6 * size
    # continuity: the interior formula just inside the patch tends to the limit (closer than
    # v ~ 1e-5 it loses digits: n's rounding, ~1e-16 / |p_u|, is divided by |m| ~ v)
    for v_in in (1e-3, 1e-4):
        in_u, in_v = shape.teapot_point_derivatives(k, u, zero + v_in)
        # measured: 8.8 v_in (the next term of the expansion, v n_vv)
        assert np.abs(in_v - n_v).max() <= 20 * v_in * size
        assert np.abs(in_u - n_u).max() <= 20 * v_in * size


def _height(u, v, amp, w=2 * np.pi * 3):
    h = amp * np.sin(w * u) * np.cos(w * v)
    return h, amp * w * np.cos(w * u) * np.cos(w * v), -amp * w * np.sin(w * u) * np.sin(w * v)


def _fd_displaced_normal(k, u, v, amp, scale=1.0, eps=1e-6):
    def surface(uu, vv):
        e = teapot.evaluate_points(k, uu, vv)
        return e["position"] + scale * _height(uu, vv, amp)[0][..., None] * e["normal"]

    pu = (surface(u + eps, v) - surface(u - eps, v)) / (2 * eps)
    pv = (surface(u, v + eps) - surface(u, v - eps)) / (2 * eps)
    fd = np.cross(pu, pv)
    return fd / np.linalg.norm(fd, axis=-1, keepdims=True)


def _exact(k, u, v, amp, **kw):
    d = teapot.evaluate_points(k, u, v)
    n_u, n_v = shape.teapot_point_derivatives(k, u, v, d)
    h, hu, hv = _height(u, v, amp)
    return bump.exact_normal(d["dp_du"], d["dp_dv"], d["normal"], n_u, n_v, h, hu, hv, **kw), d


@pytest.mark.parametrize("amp", [0.005, 0.03])
def test_exact_normal_is_the_normal_of_the_displaced_surface(amp):
    k, u, v = _every_patch(40, lo=0.05)
    got, d = _exact(k, u, v, amp)
    fd = _fd_displaced_normal(k, u, v, amp)
    tilt = bump.angle_deg(fd, d["normal"])
    ok = tilt < 80  # beyond the 85-degree cap the guard acts, by design
    assert ok.mean() > 0.95
    # measured: 2.4e-6 degrees (central differences, eps = 1e-6)
    assert bump.angle_deg(got, fd)[ok].max() < 1e-4


def test_distance_and_invert_scale_the_height_as_well_as_its_gradient():
    k, u, v = _every_patch(10, lo=0.05)
    for distance, invert, scale in ((2.5, False, 2.5), (1.0, True, -1.0), (0.4, True, -0.4)):
        got, d = _exact(k, u, v, 0.01, distance=distance, invert=invert)
        fd = _fd_displaced_normal(k, u, v, 0.01, scale=scale)
        assert bump.angle_deg(got, fd).max() < 1e-4, (distance, invert)
    got, d = _exact(k, u, v, 0.02, strength=0.0)
    assert np.abs(got - d["normal"]).max() <= 1e-15


def test_exact_differs_from_first_order_by_the_dropped_term():
    """Not the first-order normal under another name: their difference is ~ |h| k |grad h|."""
    k, u, v = _every_patch(40, lo=0.05)
    got, d = _exact(k, u, v, 0.02)
    h, hu, hv = _height(u, v, 0.02)
    first = bump.first_order_normal(d["dp_du"], d["dp_dv"], d["normal"], hu, hv)
    assert np.median(bump.angle_deg(got, first)) > 0.1  # measured 1.5 degrees


def test_zero_height_gives_exactly_n_also_at_the_poles():
    u = np.linspace(0, 1, 30)
    for k, vv in ((np.full(30, POLES[0]), np.zeros(30)), (np.full(30, 5), np.full(30, 0.4))):
        d = teapot.evaluate_points(k, u, vv)
        n_u, n_v = shape.teapot_point_derivatives(k, u, vv, d)
        got = bump.exact_normal(d["dp_du"], d["dp_dv"], d["normal"], n_u, n_v, 0.0, 0.0, 0.0)
        assert np.abs(got - d["normal"]).max() <= 4e-16


def test_pole_stays_finite_and_outward_at_any_amplitude():
    u = np.linspace(0, 1, 50)
    for patch in POLES:
        k = np.full(50, patch)
        d = teapot.evaluate_points(k, u, np.zeros(50))
        n_u, n_v = shape.teapot_point_derivatives(k, u, np.zeros(50), d)
        for h, g1, g2 in ((1e-6, 1e-3, 0.5), (0.04, 1.0, -2.0), (5.0, 1e3, 1e3), (-5.0, 0.0, 0.0)):
            got = bump.exact_normal(d["dp_du"], d["dp_dv"], d["normal"], n_u, n_v, h, g1, g2)
            assert np.isfinite(got).all()
            assert (bump.dot(got, d["normal"]) >= np.cos(np.radians(bump.MAX_TILT_DEG)) - 1e-12).all()


def test_principal_curvatures_give_the_area_of_the_parallel_surfaces():
    """For every h, the parallel surface p + h n has area element (1 + h k1)(1 + h k2) |m|
    (Steiner): measured by finite differences of p + h n, independently of n_u, n_v."""
    k, u, v = _every_patch(20, lo=0.05)
    d = teapot.evaluate_points(k, u, v)
    n_u, n_v = shape.teapot_point_derivatives(k, u, v, d)
    k1, k2 = shape.principal_curvatures(d["dp_du"], d["dp_dv"], n_u, n_v)
    assert (k1 <= k2).all()
    eps = 1e-6
    m = np.cross(d["dp_du"], d["dp_dv"])
    for h in (-0.05, 0.02, 0.1):
        def s(uu, vv):
            e = teapot.evaluate_points(k, uu, vv)
            return e["position"] + h * e["normal"]
        pu = (s(u + eps, v) - s(u - eps, v)) / (2 * eps)
        pv = (s(u, v + eps) - s(u, v - eps)) / (2 * eps)
        ratio = bump.dot(np.cross(pu, pv), d["normal"]) / np.linalg.norm(m, axis=-1)
        # measured: 3e-8
        assert np.abs(ratio - (1 + h * k1) * (1 + h * k2)).max() < 1e-6, h


def test_fold_report_sees_the_fold_and_only_then():
    calm = fold.fold_report(height.HeightSettings(pattern="DIMPLES", amplitude=0.001))
    # (the pole points, of area weight ~1e-19, may tilt: a torn pole; not a fraction to report)
    assert calm.total < 1e-12 and calm.warning() == ""
    # A deep inward push beyond the spout's radius (~0.1 of the unit teapot's size in data
    # units ~ 0.3) folds the spout and handle: a positive fraction, and a message.
    deep = fold.fold_report(height.HeightSettings(pattern="DIMPLES", amplitude=1.0))
    assert deep.folded > 0.01 and "folds" in deep.warning()
    # Independently: 1 + h k <= 0 where h is below -1/k, checked at one curved point by FD.
    k = np.array([16])  # spout
    u, v = np.array([0.5]), np.array([0.5])
    d = teapot.evaluate_points(k, u, v)
    n_u, n_v = shape.teapot_point_derivatives(k, u, v, d)
    k1, k2 = shape.principal_curvatures(d["dp_du"], d["dp_dv"], n_u, n_v)
    kmax = max(abs(k1[0]), abs(k2[0]))
    h = -1.2 / kmax if abs(k2[0]) >= abs(k1[0]) and k2[0] > 0 else 1.2 / kmax

    def area(hh, eps=1e-5):
        def s(uu, vv):
            e = teapot.evaluate_points(k, uu, vv)
            return e["position"] + hh * e["normal"]
        pu = (s(u + eps, v) - s(u - eps, v)) / (2 * eps)
        pv = (s(u, v + eps) - s(u, v - eps)) / (2 * eps)
        return bump.dot(np.cross(pu, pv), d["normal"])[0]

    folded, _ = fold.classify(d, n_u, n_v, np.array([h]), np.zeros(1), np.zeros(1))
    assert area(0.0) > 0 and (area(h) > 0) != bool(folded[0])


def test_grid_derivatives_equal_the_point_derivatives_poles_included():
    """The mesh builder's fast grid path against the scattered-point path at the grid's (u, v)."""
    N = 6
    grid = teapot.evaluate_grid(N, second=True)
    g_u, g_v = shape.grid_derivatives(grid, teapot.patches(), N)
    t = np.linspace(0.0, 1.0, N + 1)
    vv, uu = np.meshgrid(t, t, indexing="ij")  # rows v, columns u
    k = np.repeat(np.arange(32), (N + 1) ** 2)
    p_u, p_v = shape.teapot_point_derivatives(k, np.tile(uu.ravel(), 32), np.tile(vv.ravel(), 32))
    assert np.abs(g_u.reshape(-1, 3) - p_u).max() < 1e-12
    assert np.abs(g_v.reshape(-1, 3) - p_v).max() < 1e-12
    assert np.abs(g_v[POLES, 0]).max() > 0.1  # the pole rows are in the comparison, and not zero


def test_grid_row_blocks_equal_the_point_evaluator_poles_included():
    """The mesh builder evaluates cache-sized blocks of grid rows (``rows``): each block against
    the scattered-point path at its own (u, v).  Rows in reverse order put the collapsed row
    v = 0 last, so a block row that took the v of the full grid's row would fail here."""
    N = 6
    P = teapot.patches()
    t = np.linspace(0.0, 1.0, N + 1)
    for rows in (slice(0, 2), slice(2, 7), slice(None, None, -1)):
        grid = teapot.evaluate_grid(N, second=True, rows=rows)
        g_u, g_v = shape.grid_derivatives(grid, P, N, rows)
        vv, uu = np.meshgrid(t[rows], t, indexing="ij")  # rows v, columns u
        assert np.array_equal(grid["uv"][..., 0], uu) and np.array_equal(grid["uv"][..., 1], vv)
        k = np.repeat(np.arange(32), uu.size)
        u, v = np.tile(uu.ravel(), 32), np.tile(vv.ravel(), 32)
        ref = teapot.evaluate_points(k, u, v)
        for name in ("position", "dp_du", "dp_dv", "d2p_du2", "d2p_dudv", "d2p_dv2", "normal"):
            # measured: <= 8.0e-15 (a different summation order)
            assert np.abs(grid[name].reshape(-1, 3) - ref[name]).max() <= 1e-12, (rows, name)
        first_only = teapot.evaluate_grid(N, rows=rows)["normal"]  # its own pole path
        assert np.abs(first_only.reshape(-1, 3) - ref["normal"]).max() <= 1e-12, rows
        p_u, p_v = shape.teapot_point_derivatives(k, u, v)
        # measured: <= 3.7e-14
        assert np.abs(g_u.reshape(-1, 3) - p_u).max() < 1e-12, rows
        assert np.abs(g_v.reshape(-1, 3) - p_v).max() < 1e-12, rows
    assert np.abs(g_v[POLES, -1]).max() > 0.1  # the reversed block's last row is the pole row


def _collapsed_patch(edge):
    """A random bicubic patch whose edge v = 0 (or u = 0) collapses to a point, with a limit
    normal that turns along the edge (unlike the teapot's poles, where n_u = 0 there)."""
    rng = np.random.default_rng(7)
    i, j = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")
    P = np.stack([i / 3.0, j / 3.0, 0.3 * np.sin(i + 2 * j)], axis=-1) + 0.05 * rng.normal(size=(4, 4, 3))
    P[:, 0] = P[0, 0]  # v = 0 collapses
    return P if edge == "v0" else P.transpose(1, 0, 2)


@pytest.mark.parametrize("edge", ["v0", "u0"])
def test_limits_on_a_patch_whose_limit_normal_turns(edge):
    from analytic_bump.core import bezier

    P = _collapsed_patch(edge)
    scale = float(bezier.patch_scale(P))
    t = np.linspace(0.05, 0.95, 19)
    zero = np.zeros_like(t)
    u, v = (t, zero) if edge == "v0" else (zero, t)

    def normal(uu, vv):
        d = bezier.evaluate(P, uu, vv)
        return bezier.unit_normal(d["dp_du"], d["dp_dv"], d["d2p_dudv"], d["d2p_du2"], d["d2p_dv2"], uu, vv, scale)

    d = bezier.evaluate(P, u, v)
    d["normal"] = normal(u, v)
    n_u, n_v = shape.point_derivatives(P, d, u, v, scale)
    h, eps = 1e-4, 1e-6
    if edge == "v0":  # across the edge: one-sided in v; along it: central in u
        across = (-3 * normal(u, v) + 4 * normal(u, v + h) - normal(u, v + 2 * h)) / (2 * h)
        along = (normal(u + eps, v) - normal(u - eps, v)) / (2 * eps)
        got_across, got_along = n_v, n_u
    else:
        across = (-3 * normal(u, v) + 4 * normal(u + h, v) - normal(u + 2 * h, v)) / (2 * h)
        along = (normal(u, v + eps) - normal(u, v - eps)) / (2 * eps)
        got_across, got_along = n_u, n_v
    assert np.linalg.norm(along, axis=-1).max() > 1.0  # the limit normal turns along the edge
    size = max(np.abs(across).max(), np.abs(along).max())
    # measured: 2e-7 of the size (the O(h^2) of the one-sided difference)
    assert np.abs(got_across - across).max() <= 1e-5 * size
    assert np.abs(got_along - along).max() <= 1e-5 * size


def test_the_defaults_do_not_warn_and_a_visible_fold_does():
    """Every library pattern at its defaults (the panel's grid, core.fold's own) stays quiet:
    measured, the largest is Scratches' grazing 0.55-0.74% (under 1%) and Waves' folded 0.003%
    (under 0.1%).  Waves at 0.05 folds on 0.6-0.7% of the teapot: that warns."""
    from analytic_bump.core import patterns

    for pid in patterns.LIBRARY:
        for resolution in (16, fold.RESOLUTION):
            r = fold.fold_report(height.HeightSettings(pattern=pid), resolution)
            assert r.total > 0 or pid in ("SCALES", "TILES"), (pid, r)  # the defaults do tilt somewhere
            assert r.warning() == "", (pid, resolution, r)
    loud = fold.fold_report(height.HeightSettings(pattern="WAVES", amplitude=0.05), 16)
    assert loud.folded > 3 * fold.FOLD_WARN_FRACTION and "folds" in loud.warning()
    # only grazing, 2.6-5.7%, no fold to speak of (Tiles at 0.05): warns too
    steep = fold.fold_report(height.HeightSettings(pattern="TILES", amplitude=0.05), 16)
    assert steep.folded < fold.FOLD_WARN_FRACTION and steep.warning() != ""


def test_fold_report_grazing_fraction_against_finite_differences():
    """The grazing fraction, recomputed from finite differences of p^ on the same grid."""
    hs = height.HeightSettings(pattern="WAVES", amplitude=0.04)  # smooth: no kinks for the differences
    N = 12
    report = fold.fold_report(hs, resolution=N)
    assert report.grazing > 0.01
    t = np.linspace(0.0, 1.0, N + 1)
    vv, uu = np.meshgrid(t, t, indexing="ij")
    k = np.repeat(np.arange(32), (N + 1) ** 2)
    u, v = np.tile(uu.ravel(), 32), np.tile(vv.ravel(), 32)
    pole = np.array([teapot.pole_axis(i) for i in range(32)])[k]
    eps = 1e-6

    def surface(a, b):
        e = teapot.evaluate_points(k, np.clip(a, 0, 1), np.clip(b, 0, 1))
        h = height.evaluate(hs, np.stack([np.clip(a, 0, 1), np.clip(b, 0, 1)], -1), pole)[0]
        return e["position"] + h[:, None] * e["normal"]

    du = np.clip(u + eps, 0, 1) - np.clip(u - eps, 0, 1)
    dv = np.clip(v + eps, 0, 1) - np.clip(v - eps, 0, 1)
    pu = (surface(u + eps, v) - surface(u - eps, v)) / du[:, None]
    pv = (surface(u, v + eps) - surface(u, v - eps)) / dv[:, None]
    d = teapot.evaluate_points(k, u, v)
    m = np.cross(d["dp_du"], d["dp_dv"])
    area = np.linalg.norm(m, axis=-1)
    fd = np.cross(pu, pv)
    tilt = bump.angle_deg(fd / np.maximum(np.linalg.norm(fd, axis=-1, keepdims=True), 1e-300), d["normal"])
    folded = bump.dot(fd, d["normal"]) <= 0  # p^ turned over: the fold (and its FD image)
    grazing = ~folded & (tilt >= fold.GRAZING_TILT_DEG)
    expect = area[grazing].sum() / area.sum()
    # measured: equal (0.04553 both): no grid point lies within rounding of the threshold
    assert abs(report.grazing - expect) <= 1e-3 * expect
