"""Scale/Rotation/Shear <-> L (core.mapping), checked against an independent matrix product."""

import math

import numpy as np
import pytest

from analytic_bump.core import mapping


def _product(su, sv, r, k):
    """R(r) · Shear(k) · diag(su, sv), multiplied out by numpy (not the product's formula)."""
    rot = np.array([[math.cos(r), -math.sin(r)], [math.sin(r), math.cos(r)]])
    shear = np.array([[1.0, k], [0.0, 1.0]])
    return (rot @ shear @ np.diag([su, sv])).ravel()


@pytest.mark.parametrize("seed", range(5))
def test_compose_is_the_product_and_decompose_inverts_it(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        su, sv = rng.uniform(0.01, 50.0), rng.uniform(-50.0, 50.0)
        r, k = rng.uniform(-math.pi, math.pi), rng.uniform(-5.0, 5.0)
        L = mapping.compose(su, sv, r, k)
        np.testing.assert_allclose(L, _product(su, sv, r, k), rtol=0, atol=1e-12 * 50 * 6)
        back = mapping.decompose(L)
        # measured: worst 4e-15 relative (decompose), 6e-14 absolute (round trip), compose exact
        np.testing.assert_allclose(back, (su, sv, r, k), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(mapping.compose(*back), L, rtol=0, atol=1e-10)


def test_any_matrix_round_trips_through_scale_rotation_shear():
    rng = np.random.default_rng(7)
    for _ in range(500):
        L = rng.uniform(-100, 100, 4)
        np.testing.assert_allclose(mapping.compose(*mapping.decompose(L)), L, rtol=0, atol=1e-9)


def test_identity_and_mirror():
    assert mapping.decompose((1, 0, 0, 1)) == (1.0, 1.0, 0.0, 0.0)
    su, sv, r, k = mapping.decompose((1, 0, 0, -1))
    assert (su, sv, r, k) == (1.0, -1.0, 0.0, -0.0) or (su, sv, r) == (1.0, -1.0, 0.0)


def test_driver_expressions_are_the_formula():
    """The four driver expressions evaluate (in a math-only namespace) to compose()."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        vals = dict(zip(mapping.MATRIX_VARIABLES, rng.uniform(-3, 3, 4)))
        env = {"cos": math.cos, "sin": math.sin, "__builtins__": {}, **vals}
        got = [eval(e, env) for e in mapping.MATRIX_EXPRESSIONS]  # noqa: S307 - our own constants
        np.testing.assert_allclose(got, _product(vals["su"], vals["sv"], vals["r"], vals["k"]), atol=1e-12)
