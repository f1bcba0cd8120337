"""The float64 reference normals: first-order bump and exact displacement."""

import numpy as np

from analytic_bump.core import bump, height, teapot

RNG = np.random.default_rng(3)


def _points(count=2000, lo=0.02):
    k = RNG.integers(0, 32, count)
    u, v = RNG.uniform(lo, 1 - lo, (2, count))
    return k, u, v, teapot.evaluate_points(k, u, v)


def _height(u, v, amp):
    """A smooth synthetic height in patch parameters, with its exact gradient."""
    w = 2 * np.pi * 3
    h = amp * np.sin(w * u) * np.cos(w * v)
    return h, amp * w * np.cos(w * u) * np.cos(w * v), -amp * w * np.sin(w * u) * np.sin(w * v)


def test_zero_gradient_gives_exactly_the_normal():
    _, _, _, d = _points()
    nb = bump.first_order_normal(d["dp_du"], d["dp_dv"], d["normal"], 0.0, 0.0)
    assert np.abs(nb - d["normal"]).max() <= 4e-16  # to rounding: normalize(|m| n) = n


def test_first_order_normal_is_the_seed_cross_product():
    _, u, v, d = _points()
    _, g1, g2 = _height(u, v, 0.05)
    n = d["normal"]
    ref = np.cross(d["dp_du"] + g1[:, None] * n, d["dp_dv"] + g2[:, None] * n)
    ref /= np.linalg.norm(ref, axis=-1, keepdims=True)
    got = bump.first_order_normal(d["dp_du"], d["dp_dv"], n, g1, g2)
    assert bump.angle_deg(got, ref).max() < 1e-9


def test_blender_bump_conventions():
    _, u, v, d = _points(200)
    _, g1, g2 = _height(u, v, 0.05)
    args = (d["dp_du"], d["dp_dv"], d["normal"])
    assert np.allclose(bump.first_order_normal(*args, g1, g2, invert=True),
                       bump.first_order_normal(*args, -g1, -g2), atol=1e-14)
    assert np.allclose(bump.first_order_normal(*args, g1, g2, distance=2.0),
                       bump.first_order_normal(*args, 2 * g1, 2 * g2), atol=1e-14)
    assert np.allclose(bump.first_order_normal(*args, g1, g2, strength=0.0), d["normal"], atol=1e-14)


def test_exact_displaced_normal_against_finite_differences():
    k, u, v, d = _points(500, lo=0.05)
    amp, eps = 0.03, 1e-6

    def surface(uu, vv):
        e = teapot.evaluate_points(k, uu, vv)
        return bump.displaced_position(e, _height(uu, vv, amp)[0])

    pu = (surface(u + eps, v) - surface(u - eps, v)) / (2 * eps)
    pv = (surface(u, v + eps) - surface(u, v - eps)) / (2 * eps)
    fd = np.cross(pu, pv)
    fd /= np.linalg.norm(fd, axis=-1, keepdims=True)
    h, hu, hv = _height(u, v, amp)
    exact = bump.displaced_normal(d, h, hu, hv)
    assert bump.angle_deg(exact, fd).max() < 1e-5


def test_first_order_error_shrinks_like_amplitude_squared():
    """Bump drops h Dn: its angle to the exact normal is ~ |h| kappa |grad h|, i.e. quadratic
    in the amplitude -- and it grows with the amplitude."""
    _, u, v, d = _points(3000, lo=0.05)
    errors = []
    for amp in (0.004, 0.002, 0.001):
        h, hu, hv = _height(u, v, amp)
        nb = bump.first_order_normal(d["dp_du"], d["dp_dv"], d["normal"], hu, hv)
        errors.append(np.median(bump.angle_deg(nb, bump.displaced_normal(d, h, hu, hv))))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 3.0) & (ratios < 5.0)), (errors, ratios)


def test_guard_at_the_pole_keeps_the_normal_out_of_the_surface():
    k = np.full(50, 21)
    u = np.linspace(0, 1, 50)
    d = teapot.evaluate_points(k, u, np.zeros(50))
    for g1 in (1e-3, 1.0, 1e3):
        nb = bump.first_order_normal(d["dp_du"], d["dp_dv"], d["normal"], g1, 0.5)
        assert np.isfinite(nb).all()
        # never tilted more than MAX_TILT_DEG from n, so never into the surface
        assert (bump.dot(nb, d["normal"]) >= np.cos(np.radians(bump.MAX_TILT_DEG)) - 1e-12).all()


def test_transform_normal_is_the_inverse_transpose():
    M = np.diag([2.0, -0.5, 3.0])
    n = np.array([[0.6, 0.0, 0.8]])
    tangent = np.array([[0.8, 0.0, -0.6]])
    out = bump.transform_normal(M, n)
    assert abs(bump.dot(out, tangent @ M.T)[0]) < 1e-14
    assert np.isclose(np.linalg.norm(out), 1.0)


def test_bump_agrees_with_displacement_to_first_order_and_degrades_with_amplitude():
    """Bump drops h Dn: against the displaced surface's exact normal its error is about
    |h| kappa |grad h| -- tiny at small amplitude, growing (quadratically) with it."""
    rng = np.random.default_rng(5)
    k = rng.integers(0, 32, 4000)
    u, v = rng.uniform(0.05, 0.95, (2, 4000))
    d = teapot.evaluate_points(k, u, v)
    pole = np.array([teapot.pole_axis(i) for i in range(32)])[k]
    kappa = bump.curvature_bound(d)
    medians, bounds = [], []
    for amplitude in (0.001, 0.01, 0.05):
        hs = height.HeightSettings(pattern="DIMPLES", amplitude=amplitude, matrix=(4.0, 0.0, 0.0, 4.0))
        h, hu, hv = height.evaluate(hs, np.stack([u, v], -1), pole)
        nb = bump.first_order_normal(d["dp_du"], d["dp_dv"], d["normal"], hu, hv)
        exact = bump.displaced_normal(d, h, hu, hv)
        angle = np.radians(bump.angle_deg(nb, exact))
        # |grad_s h| ~ |(hu, hv)| / |p_u|: the surface gradient's size
        grad_s = np.hypot(hu / np.linalg.norm(d["dp_du"], axis=-1), hv / np.linalg.norm(d["dp_dv"], axis=-1))
        bound = np.abs(h) * kappa * grad_s
        medians.append(np.median(angle))
        bounds.append(np.median(bound))
        assert np.median(angle) <= 3.0 * np.median(bound) + 1e-9
    assert medians[0] < medians[1] < medians[2]
    assert medians[2] / medians[0] > 100  # ~ (50)^2 = 2500 for a quadratic error
