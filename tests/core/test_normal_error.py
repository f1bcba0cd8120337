"""The comparison's measures, on synthetic inputs whose answer is known: the id channel's
encoding, the exact normal of p + d n against finite differences of the displaced surface
(object size included), the back-face flip, the transform as a normal, the summary, and the
heat map's colour scale (core.normal_error, core.heatmap)."""

from __future__ import annotations

import numpy as np
import pytest

from analytic_bump.core import heatmap, height, normal_error, teapot

RNG = np.random.default_rng(17)


def _points(n=400, lo=0.05, hi=0.95):
    """Random (patch, u, v) away from the collapsed edges."""
    return RNG.integers(0, 32, n), RNG.uniform(lo, hi, n), RNG.uniform(lo, hi, n)


# -- the id channel ---------------------------------------------------------------------------

def test_id_encoding_round_trips_for_every_patch_method_and_side():
    codes, expect = [], []
    for method in range(6):
        for patch in range(32):
            for back in (False, True):
                codes.append(normal_error.encode_id(patch, method, back))
                expect.append((patch, back, method))
    codes = np.array(codes)
    assert len(set(codes.tolist())) == len(codes)  # every combination has its own code
    # the renderer writes the code as a float; anything within +-0.4 of it decodes the same
    for jitter in (0.0, 0.4, -0.4):
        valid, patch, back, method = normal_error.decode_id(codes + jitter)
        assert valid.all()
        assert list(zip(patch.tolist(), back.tolist(), method.tolist())) == expect
    valid, *_ = normal_error.decode_id(np.array([0.0, 0.3, -0.2]))  # the background
    assert not valid.any()


# -- the exact normal of p + d n --------------------------------------------------------------

def _fd_displaced_normal(settings, patch, u, v, size, eps=1e-6):
    """normalize(p^_u x p^_v) for p^ = size p + d n, by central differences of p^ itself."""
    pole = np.array([teapot.pole_axis(k) for k in range(32)])[patch]

    def surface(uu, vv):
        e = teapot.evaluate_points(patch, uu, vv)
        h, _, _ = height.evaluate(settings, np.stack([uu, vv], -1), pole)
        return size * e["position"] + h[:, None] * e["normal"]

    pu = (surface(u + eps, v) - surface(u - eps, v)) / (2 * eps)
    pv = (surface(u, v + eps) - surface(u, v - eps)) / (2 * eps)
    m = np.cross(pu, pv)
    return m / np.linalg.norm(m, axis=-1, keepdims=True)


def _angle(a, b):
    c = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


@pytest.mark.parametrize("size", [1.0, 2.5, 0.3])
def test_exact_normal_is_the_normal_of_the_displaced_surface(size):
    """Against finite differences of p^ = size p + d n (d in object units, as on the mesh)."""
    s = height.HeightSettings(pattern="WAVES", amplitude=0.03, matrix=(3.0, 1.0, -1.0, 2.0))
    patch, u, v = _points()
    got = normal_error.exact_normals(s, patch, u, v, size)
    ref = _fd_displaced_normal(s, patch, u, v, size)
    err = _angle(got, ref)
    # measured: <= 1.2e-6 deg (the differences' O(eps^2) and rounding); the dropped term d Dn
    # alone is a median 0.8 deg here (next test), so this cannot pass without it
    assert err.max() <= 1e-4, err.max()


def test_exact_normal_keeps_the_term_the_first_order_bump_drops():
    """The first-order normal (the same surface, the d Dn term dropped) differs measurably:
    a test of the exact normal that the first-order formula would also pass proves nothing."""
    from analytic_bump.core import bump

    s = height.HeightSettings(pattern="WAVES", amplitude=0.03, matrix=(3.0, 1.0, -1.0, 2.0))
    patch, u, v = _points()
    d = teapot.evaluate_points(patch, u, v)
    pole = np.array([teapot.pole_axis(k) for k in range(32)])[patch]
    _, gu, gv = height.evaluate(s, np.stack([u, v], -1), pole)
    first = bump.first_order_normal(d["dp_du"], d["dp_dv"], d["normal"], gu, gv)
    exact = normal_error.exact_normals(s, patch, u, v)
    assert np.median(_angle(first, exact)) > 0.2  # measured: 0.81 deg


def test_size_scales_the_surface_not_the_height():
    """At size 2.5 with the same d the bump is relatively smaller: the normals differ from
    size 1's (a size ignored, or applied to d as well, fails one of these)."""
    s = height.HeightSettings(pattern="WAVES", amplitude=0.03, matrix=(3.0, 1.0, -1.0, 2.0))
    patch, u, v = _points()
    one = normal_error.exact_normals(s, patch, u, v, 1.0)
    big = normal_error.exact_normals(s, patch, u, v, 2.5)
    assert np.median(_angle(one, big)) > 5.0  # measured: 20 deg
    flat = normal_error.exact_normals(height.HeightSettings(pattern="WAVES", amplitude=0.0), patch, u, v, 2.5)
    np.testing.assert_allclose(flat, teapot.evaluate_points(patch, u, v)["normal"], atol=1e-12)


# -- angle errors: back faces and the world transform -----------------------------------------

def _transform():
    c, s_ = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1.0]])
    M = np.eye(4)
    M[:3, :3] = R @ np.diag([2.0, 0.5, 1.3])
    M[:3, 3] = (0.3, -4.0, 2.0)
    return M


def test_angle_errors_are_zero_for_the_exact_normal_moved_as_a_normal():
    s = height.HeightSettings(pattern="DIMPLES", amplitude=0.02)
    patch, u, v = _points()
    M = _transform()
    exact = normal_error.exact_normals(s, patch, u, v)
    as_normal = exact @ np.linalg.inv(M[:3, :3])  # (M^-T n), row vectors
    front = np.zeros(len(patch), bool)
    err = normal_error.angle_errors(s, M, 3.0 * as_normal, patch, u, v, front)  # length ignored
    assert err.max() <= 1e-5, err.max()  # measured: ~1e-6 deg (arccos near 1)
    # moved as a tangent (M n), the normals are wrong under this non-uniform scale
    wrong = normal_error.angle_errors(s, M, exact @ M[:3, :3].T, patch, u, v, front)
    assert np.median(wrong) > 5.0


def test_back_faces_compare_with_the_flipped_normal():
    s = height.HeightSettings(pattern="DIMPLES", amplitude=0.02)
    patch, u, v = _points()
    exact = normal_error.exact_normals(s, patch, u, v)
    back = np.ones(len(patch), bool)
    assert normal_error.angle_errors(s, np.eye(4), -exact, patch, u, v, back).max() <= 1e-5
    assert normal_error.angle_errors(s, np.eye(4), exact, patch, u, v, back).min() >= 180 - 1e-5
    mixed = RNG.random(len(patch)) < 0.5
    shading = np.where(mixed[:, None], -exact, exact)
    assert normal_error.angle_errors(s, np.eye(4), shading, patch, u, v, mixed).max() <= 1e-5


def test_a_known_tilt_is_measured_as_that_angle():
    s = height.HeightSettings(pattern="DIMPLES", amplitude=0.02)
    patch, u, v = _points()
    exact = normal_error.exact_normals(s, patch, u, v)
    side = np.cross(exact, RNG.normal(size=exact.shape))
    side /= np.linalg.norm(side, axis=-1, keepdims=True)
    angles = RNG.uniform(0.01, 170.0, len(patch))
    r = np.radians(angles)[:, None]
    tilted = np.cos(r) * exact + np.sin(r) * side
    err = normal_error.angle_errors(s, np.eye(4), tilted, patch, u, v, np.zeros(len(patch), bool))
    np.testing.assert_allclose(err, angles, atol=1e-6)


def test_summary():
    a = np.arange(101, dtype=np.float64)  # 0..100
    out = normal_error.summary(np.concatenate([a, [np.nan, np.inf]]))
    assert out == {"median": 50.0, "p95": 95.0, "max": 100.0}
    assert normal_error.summary(np.array([np.nan])) == {"median": None, "p95": None, "max": None}


# -- the heat map's scale ---------------------------------------------------------------------

def test_heatmap_scale_is_logarithmic_and_clamped():
    lo, hi = 0.01, 10.0
    t = heatmap.scale_position(np.array([lo, hi, np.sqrt(lo * hi), 0.1, 1e-9, 0.0, 1e9, np.nan]), lo, hi)
    np.testing.assert_allclose(t, [0.0, 1.0, 0.5, 1 / 3, 0.0, 0.0, 1.0, 0.0], atol=1e-12)


def test_heatmap_colours_hit_the_anchors_and_the_background():
    lo, hi = 0.01, 10.0
    k = len(heatmap.ANCHORS) - 1
    at_anchors = lo * (hi / lo) ** (np.arange(k + 1) / k)  # the values at the anchor positions
    np.testing.assert_allclose(heatmap.colorize(at_anchors, lo, hi), heatmap.ANCHORS, atol=1e-12)
    # halfway (in log) between two anchors: the mean of their colours
    mid = np.sqrt(at_anchors[1] * at_anchors[2])
    np.testing.assert_allclose(heatmap.colorize(np.array([mid]), lo, hi)[0],
                               (heatmap.ANCHORS[1] + heatmap.ANCHORS[2]) / 2, atol=1e-12)
    values = np.array([[1.0, np.nan], [0.5, 2.0]])
    mask = np.array([[True, True], [False, True]])
    rgb = heatmap.colorize(values, lo, hi, mask)
    assert rgb.shape == (2, 2, 3)
    np.testing.assert_array_equal(rgb[0, 1], heatmap.BACKGROUND)  # NaN
    np.testing.assert_array_equal(rgb[1, 0], heatmap.BACKGROUND)  # masked out
    # brighter for larger errors (luminance increases along the scale)
    lum = heatmap.colorize(np.logspace(-2, 1, 50), lo, hi) @ np.array([0.2126, 0.7152, 0.0722])
    assert (np.diff(lum) > 0).all()


def test_heatmap_ticks_are_the_decades():
    assert heatmap.ticks(0.01, 10.0) == pytest.approx([0.01, 0.1, 1.0, 10.0])
    assert heatmap.ticks(0.05, 20.0) == pytest.approx([0.1, 1.0, 10.0])


def test_mesh_angle_errors_against_finite_differences_of_the_displaced_sphere():
    """The prepared-mesh reference on the unit sphere's closed-form frame (dn/du = dp/du there):
    the normal of p + h n taken by central differences of positions, float64, written here."""
    from analytic_bump.core import mesh_frames

    hs = height.HeightSettings(pattern="WAVES", amplitude=0.03)
    rng = np.random.default_rng(3)
    u, v = rng.uniform(0.05, 0.95, 50), rng.uniform(0.25, 0.75, 50)
    fr = mesh_frames.uv_sphere_frame(u, v)
    frame = {"dp_du": fr["dp_du"], "dp_dv": fr["dp_dv"], "normal": fr["normal"], "dn_du": fr["dp_du"],
             "dn_dv": fr["dp_dv"]}

    def displaced(uu, vv):
        h, _, _ = height.evaluate(hs, np.stack([uu, vv], -1))
        return mesh_frames.uv_sphere_frame(uu, vv)["position"] * (1.0 + h[:, None])

    e = 1e-6
    pu = (displaced(u + e, v) - displaced(u - e, v)) / (2 * e)
    pv = (displaced(u, v + e) - displaced(u, v - e)) / (2 * e)
    want = np.cross(pu, pv)
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    angles = normal_error.mesh_angle_errors(hs, np.eye(4), want, frame, u, v, np.zeros(50, bool))
    assert angles.max() < 1e-5  # measured 2e-7 deg (the differences' rounding)
    tilted = normal_error.mesh_angle_errors(hs, np.eye(4), fr["normal"], frame, u, v, np.zeros(50, bool))
    assert tilted.max() > 1.0  # the pattern does tilt it
