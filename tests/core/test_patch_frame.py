"""core.patch_frame (the one definition behind the AB Patch Frame group) against independent
float64 computations: the Bernstein sums written out with binomial coefficients, core.bezier's
einsum evaluation, core.teapot's pole rule, and finite differences of the normal."""

from math import comb

import numpy as np

from analytic_bump.core import bezier, bump, patch_frame, teapot

POLES = [20, 21, 22, 23, 28, 29, 30, 31]  # v = 0 collapses (lid top, bottom centre)


def bernstein(t, i, order):
    """d^order/dt^order of C(3, i) t^i (1 - t)^(3 - i), by the product rule written out."""
    t = np.asarray(t, dtype=np.float64)

    def term(k, a, b):  # k-th derivative of t^a (1-t)^b
        total = np.zeros_like(t)
        for r in range(k + 1):
            if r > a or k - r > b:
                continue
            fa = np.prod(range(a - r + 1, a + 1)) * t ** (a - r)
            fb = np.prod(range(b - (k - r) + 1, b + 1)) * (-1.0) ** (k - r) * (1 - t) ** (b - (k - r))
            total = total + comb(k, r) * fa * fb
        return total

    return comb(3, i) * term(order, i, 3 - i)


def explicit(P, u, v, a, b):
    return sum(bernstein(u, i, a)[..., None] * bernstein(v, j, b)[..., None] * P[..., i, j, :]
               for i in range(4) for j in range(4))


def points(seed=7, per_patch=300):
    rng = np.random.default_rng(seed)
    k = np.repeat(np.arange(32), per_patch)
    return k, rng.random(k.size), rng.random(k.size)


def frame_at(k, u, v, exact=True):
    return patch_frame.evaluate(teapot.patches()[k], u, v, exact)


def test_derivatives_equal_the_bernstein_sums_on_every_patch():
    k, u, v = points()
    got = frame_at(k, u, v)
    P = teapot.patches()[k]
    for name, (a, b) in patch_frame.DERIVATIVES.items():
        ref = explicit(P, u, v, a, b)
        assert np.abs(got[name] - ref).max() <= 1e-12 * np.abs(ref).max(), name  # measured 3e-15
        assert np.abs(got[name] - bezier.evaluate(P, u, v)[name]).max() <= 1e-12 * np.abs(ref).max()
    assert got["Tangent U"] is got["dp_du"] and got["Tangent V"] is got["dp_dv"]


def test_normal_is_the_cores_with_its_pole_limit():
    k, u, v = points()
    ref = teapot.evaluate_points(k, u, v)["normal"]
    got = frame_at(k, u, v)["Normal"]
    band = np.isin(k, POLES) & (v < patch_frame.POLE_BAND)
    assert np.abs(got - ref)[~band].max() <= 1e-11  # measured 5e-13
    # inside the band it is the limit normal, O(v) away from n (measured 3e-7 deg on the teapot)
    kb = np.repeat(POLES, 50)
    ub = np.random.default_rng(1).random(kb.size)
    vb = np.tile(np.geomspace(1e-9, 0.99 * patch_frame.POLE_BAND, 50), len(POLES))
    inside = frame_at(kb, ub, vb)["Normal"]
    assert (bump.angle_deg(inside, teapot.evaluate_points(kb, ub, vb)["normal"]) <= 0.01).all()
    # exactly at the collapsed edge: the core's limit, which is +-z on the teapot's axis
    kp = np.repeat(POLES, 21)
    up = np.tile(np.linspace(0, 1, 21), len(POLES))
    at = frame_at(kp, up, np.zeros_like(up))
    assert np.isfinite(at["Normal"]).all()
    assert np.abs(at["Normal"] - teapot.evaluate_points(kp, up, np.zeros_like(up))["normal"]).max() <= 1e-12
    assert np.abs(np.abs(at["Normal"][:, 2]) - 1.0).max() <= 1e-9
    for name in ("Normal U", "Normal V"):
        assert np.isfinite(at[name]).all() and np.abs(at[name]).max() <= 1e-9  # faded to 0, no 0/0
    # ... and fade linearly inside the band (|m| floored at POLE_BAND |lim|), where float32's
    # 0/0 would be noise: at v = POLE_BAND / 100 they are about 1/100 of their size at the band
    near = frame_at(kp, up, np.full_like(up, patch_frame.POLE_BAND / 100))
    edge = frame_at(kp, up, np.full_like(up, 1.01 * patch_frame.POLE_BAND))
    for name in ("Normal U", "Normal V"):
        ratio = np.linalg.norm(near[name], axis=-1).max() / np.linalg.norm(edge[name], axis=-1).max()
        assert ratio <= 0.02, (name, ratio)


def test_normal_derivatives_against_finite_differences():
    k, u, v = points(seed=3, per_patch=60)
    h = 1e-6
    inner = (u > 2 * h) & (u < 1 - 2 * h) & (v > 0.01) & (v < 1 - 2 * h)  # clear of the pole band
    k, u, v = k[inner], u[inner], v[inner]
    got = frame_at(k, u, v)
    n = lambda du, dv: frame_at(k, u + du, v + dv)["Normal"]  # noqa: E731
    fd_u = (n(h, 0) - n(-h, 0)) / (2 * h)
    fd_v = (n(0, h) - n(0, -h)) / (2 * h)
    scale = max(np.abs(fd_u).max(), np.abs(fd_v).max())
    # measured: 1.4e-9 of the largest |n_u| (central differences, h = 1e-6)
    assert np.abs(got["Normal U"] - fd_u).max() <= 1e-7 * scale
    assert np.abs(got["Normal V"] - fd_v).max() <= 1e-7 * scale


def test_first_order_variant_is_the_exact_ones_prefix():
    k, u, v = points(per_patch=20)
    exact, first = frame_at(k, u, v, True), frame_at(k, u, v, False)
    assert set(patch_frame.EXACT_OUTPUTS) <= set(exact) and "Normal U" not in first
    for name in patch_frame.FIRST_ORDER_OUTPUTS:
        assert np.array_equal(exact[name], first[name])
    assert patch_frame.structural_key(True) != patch_frame.structural_key(False)
    assert "d2p_dv2" not in first


def test_casteljau_is_the_bernstein_curve():
    rng = np.random.default_rng(5)
    pts = [rng.normal(size=3) for _ in range(4)]
    t = np.linspace(0, 1, 17)
    got = patch_frame.casteljau(patch_frame.NumpyArithmetic(), pts, t, {0, 1, 2})
    for order, scale in zip((0, 1, 2), (1.0, 3.0, 6.0)):
        ref = sum(bernstein(t, i, order)[:, None] * pts[i] for i in range(4))
        assert np.abs(scale * got[order] - ref).max() <= 1e-13


def test_control_point_names_are_row_major_in_u():
    names = patch_frame.LEGACY_CONTROL_POINT_NAMES
    assert len(set(names)) == 16 and names[4 * 2 + 1] == "patch_cp_21"  # P[i=2][j=1]


def test_packed_control_points_hold_every_coordinate_once():
    """12 four-float attributes (EEVEE reads at most 15 per material); packed_slot and
    pack_control_points agree, against an independent float64 enumeration of the 48 floats."""
    names = patch_frame.CONTROL_POINT_NAMES
    assert len(set(names)) == 12 and not set(names) & set(patch_frame.LEGACY_CONTROL_POINT_NAMES)
    rng = np.random.default_rng(7)
    nets = rng.standard_normal((5, 4, 4, 3))
    packed = patch_frame.pack_control_points(nets)
    assert packed.shape == (5, 12, 4)
    slots = set()
    for i in range(4):
        for j in range(4):
            for c in range(3):
                k, comp = patch_frame.packed_slot(i, j, c)
                slots.add((k, comp))
                assert np.array_equal(packed[:, k, comp], nets[:, i, j, c])
    assert len(slots) == 48
