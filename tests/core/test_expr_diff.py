"""Symbolic differentiation (core.expr.diff): rules, conventions, sharing, stage tags, crease
detection, and the finite-difference check used by the pattern and height tests."""

from __future__ import annotations

import math
import random
import zlib

import numpy as np
import pytest

from analytic_bump.core.expr import diff
from analytic_bump.core.expr import graph as g
from analytic_bump.core.expr.numpy_eval import evaluate
from analytic_bump.core.expr.parse import ExpressionError, parse_expression

x, y = g.var("x"), g.var("y")


# -- the finite-difference check shared by the pattern and height tests -----------------------

def fd_check(node, names, env, step, *, margin=20.0, min_points=10_000, tol=1e-6):
    """Compare ``diff.gradient`` with 4th-order central differences (float64) at the points of
    ``env`` farther than ``margin * step`` from every switching surface (creases, jumps,
    singular guards), found mechanically by ``diff.switching_distance``.

    The error is |analytic - FD| / (|analytic| + RMS of the analytic gradient), max over points
    and inputs; returns (max error, number of points compared).
    """
    names = tuple(names)
    grads = diff.gradient(node, names)
    analytic = evaluate(grads, env)
    keep = diff.switching_distance([node], env, names) > margin * step
    kept = int(keep.sum())
    assert kept >= min_points, f"only {kept} points away from creases"
    scale = math.sqrt(sum(float(np.mean(a[keep] ** 2)) for a in analytic)) + 1e-300
    worst = 0.0
    for name, a in zip(names, analytic):
        base = np.asarray(env[name], dtype=np.float64)

        def f(k):
            return evaluate([node], dict(env, **{name: base + k * step}))[0]

        fd = (8.0 * (f(1) - f(-1)) - (f(2) - f(-2))) / (12.0 * step)
        err = np.abs(a - fd)[keep] / (np.abs(a[keep]) + scale)
        worst = max(worst, float(err.max()))
    assert worst <= tol, f"gradient vs finite differences: relative error {worst:.3g} > {tol}"
    return worst, kept


# -- random well-formed expressions -----------------------------------------------------------

_UNARY = [
    "sin(2.3*{a})", "cos(1.7*{a} + 0.4)", "exp(0.5*sin({a}))", "sqrt(0.3 + ({a})**2)",
    "abs({a})", "fract(1.5*{a})", "floor(2*{a})*0.3 + {a}", "smoothstep(-0.6, 0.9, {a})",
    "clamp({a}, -0.5, 0.7)", "sign({a})*0.2 + {a}", "pow({a}, 3)", "({a})**2", "-({a})",
    "mod({a}, 0.7)", "({a}) % 0.9", "({a}) // 0.4 + {a}", "pow(sqrt(1.2 + sin({a})), 0.5)",
]
_BINARY = [
    "({a} + {b})", "({a} - {b})", "({a} * {b})", "({a} / (1.5 + sin({b})))", "min({a}, {b})",
    "max({a}, {b})", "mix({a}, {b}, 0.3 + 0.2*sin({a}))", "({a} * k + a*{b})",
]
_LEAVES = ["x", "y", "x", "y", "k", "a", "pi", "(x - 0.37)", "(0.8*y - x)"]


def random_expression(rng: random.Random, depth: int) -> str:
    """A random expression text in x, y, k, a (every whitelisted function appears over a few)."""
    if depth == 0 or rng.random() < 0.15:
        leaf = rng.choice(_LEAVES + [f"{rng.uniform(-2, 2):.3f}"])
        return leaf
    if rng.random() < 0.5:
        return rng.choice(_UNARY).format(a=random_expression(rng, depth - 1))
    return rng.choice(_BINARY).format(a=random_expression(rng, depth - 1),
                                      b=random_expression(rng, depth - 1))


def random_expressions(seed: int = 2024, count: int = 20) -> list[str]:
    rng = random.Random(seed)
    out = []
    while len(out) < count:
        text = random_expression(rng, 4)
        if len(text) < 40:  # skip the trivial ones (a bare leaf, one call)
            continue
        grads = diff.gradient(parse_expression(text, ["k", "a"]), ["x", "y"])
        t = np.linspace(-1.0, 2.0, 101)
        vals = evaluate(grads, dict(x=t, y=t[::-1], k=1.3, a=0.4))
        if np.count_nonzero(vals[0]) + np.count_nonzero(vals[1]) > 100:  # really varies
            out.append(text)
    return out


EXPRESSIONS = random_expressions()


@pytest.mark.parametrize("text", EXPRESSIONS)
def test_random_expression_gradient_matches_finite_differences(text):
    node = parse_expression(text, ["k", "a"])
    rng = np.random.default_rng(zlib.crc32(text.encode()))
    n = 12_000
    env = dict(x=rng.uniform(-1, 2, n), y=rng.uniform(-1, 2, n), k=1.3, a=0.4)
    fd_check(node, ("x", "y"), env, 1e-5)


def test_random_expressions_are_deterministic_and_varied():
    assert random_expressions() == EXPRESSIONS
    nodes = [parse_expression(t, ["k", "a"]) for t in EXPRESSIONS]
    grads = [d for n in nodes for d in diff.gradient(n, ["x", "y"])]
    ops = {n.op for n in g.topological(nodes + grads)}
    # the set (with its gradients) exercises every operation kind of the graph an expression
    # can use (hash3 and call are the library's own: tests/core/test_functions.py)
    assert set(g.ARITY) - {"hash3", "call"} <= ops, set(g.ARITY) - ops


# -- rules --------------------------------------------------------------------------------

RULES = [
    # (expression, d/dx written out, sample range)
    (lambda: g.sin(x) * g.cos(2 * x), lambda t: np.cos(t) * np.cos(2 * t) - 2 * np.sin(t) * np.sin(2 * t), (-3, 3)),
    (lambda: g.exp(x) / (2.0 + x), lambda t: np.exp(t) / (2 + t) - np.exp(t) / (2 + t) ** 2, (-1, 1)),
    (lambda: g.sqrt(x), lambda t: 0.5 / np.sqrt(t), (0.1, 3)),
    (lambda: x ** 3.0, lambda t: 3 * t ** 2, (-2, 2)),
    (lambda: x ** 0.5, lambda t: 0.5 * t ** -0.5, (0.1, 3)),
    (lambda: x ** -2.0, lambda t: -2 * t ** -3, (0.5, 3)),
    (lambda: g.abs_(x - 0.5), lambda t: np.sign(t - 0.5), (-2, 2)),
    (lambda: g.minimum(x, 1 - x), lambda t: np.where(t < 0.5, 1.0, -1.0), (-2, 2)),
    (lambda: g.maximum(x * x, 0.25), lambda t: np.where(t * t > 0.25, 2 * t, 0.0), (-2, 2)),
    (lambda: g.fract(3 * x), lambda t: 3.0 + 0 * t, (-2, 2)),
    (lambda: g.floor(3 * x) + g.sign(x) + g.less_than(x, 0.2), lambda t: 0 * t, (-2, 2)),
    (lambda: -(x * x), lambda t: -2 * t, (-2, 2)),
    (lambda: x * x * x - x / 3.0, lambda t: 3 * t * t - 1 / 3, (-2, 2)),
]


@pytest.mark.parametrize("i", range(len(RULES)))
def test_rules(i):
    build, expected, (lo, hi) = RULES[i]
    node = build()
    (dx,) = diff.gradient(node, ["x"])
    t = np.linspace(lo, hi, 1001)
    (got,) = evaluate([dx], {"x": t})
    np.testing.assert_allclose(got, expected(t), rtol=1e-12, atol=1e-12)


def test_two_variables_and_missing_names():
    node = x * x * y + g.sin(y)
    dx, dy, dz = diff.gradient(node, ["x", "y", "z"])
    X, Y = np.meshgrid(np.linspace(-1, 1, 7), np.linspace(-2, 2, 5))
    gx, gy, gz = evaluate([dx, dy, dz], {"x": X, "y": Y})
    np.testing.assert_allclose(gx, 2 * X * Y)
    np.testing.assert_allclose(gy, X * X + np.cos(Y))
    assert g.is_const(dz, 0.0) and np.all(gz == 0)
    assert diff.gradient(x, ["x"]) == (g.const(1.0),)
    assert diff.gradient(g.const(3.0), ["x"]) == (g.const(0.0),)


def test_guards_follow_blender_conventions():
    # sqrt' = 0.5/sqrt with safe divide: 0 at 0 and below; x/0 derivative 0; x^0.5 at 0 -> 0
    (d1,) = diff.gradient(g.sqrt(x), ["x"])
    (d2,) = diff.gradient(x ** 0.5, ["x"])
    (d3,) = diff.gradient(1.0 / x, ["x"])
    (d4,) = diff.gradient(g.sqrt(x * x), ["x"])
    vals = evaluate([d1, d2, d3, d4], {"x": np.array([0.0, -1.0, 4.0])})
    np.testing.assert_array_equal(vals[0], [0.0, 0.0, 0.25])
    np.testing.assert_array_equal(vals[1], [0.0, 0.0, 0.25])
    np.testing.assert_array_equal(vals[2], [0.0, -1.0, -1.0 / 16.0])
    assert np.all(np.isfinite(vals[3]))


def test_zero_adjoint_gives_exact_zero():
    amp = g.var("amp")
    node = amp * (g.sqrt(x) + 1.0 / x + x ** -1.5 + g.sin(x) / g.cos(x))
    dx, = diff.gradient(node, ["x"])
    (v,) = evaluate([dx], {"x": np.array([0.0, 1e-30, 0.5, 2.0]), "amp": 0.0})
    assert np.all(v == 0.0)


def test_gradient_shares_nodes_and_tags_stage():
    n = g.sin(x * 1.25) * y
    dx, dy = diff.gradient(n, ["x", "y"])
    assert dy is g.sin(x * 1.25)  # reused forward node, not a copy
    assert g.cos(x * 1.25) in g.topological([dx])
    fresh = g.exp(g.sin(x * 9.875)) * g.cos(y * 3.5)  # nodes nobody has made before
    before = {m.id for m in g.topological([fresh])}
    dx, dy = diff.gradient(fresh, ["x", "y"])
    new = [m for m in g.topological([dx, dy]) if m.id not in before and m.op not in ("const", "var")]
    assert new and all(m.stage == "gradient" for m in new)
    # differentiating again builds nothing new (hash-consing)
    count = g.Node._counter
    assert diff.gradient(fresh, ["x", "y"]) == (dx, dy)
    assert g.Node._counter == count


def test_piecewise_constant_paths_are_pruned():
    n = g.floor(x * 7.0) * g.sin(g.floor(y * 3.0) + 0.5) + g.fract(x)
    dx, dy = diff.gradient(n, ["x", "y"])
    assert dx is g.const(1.0) and dy is g.const(0.0)


def test_wrap_has_unit_derivative():
    a, b = g.var("a"), g.var("b")
    w = g.wrap(x, a, b)
    (dx,) = diff.gradient(w, ["x"])
    assert dx is g.const(1.0)


# -- switching distance -------------------------------------------------------------------

def test_switching_distance_simple_cases():
    t = np.linspace(-1, 1, 11)
    X, Y = np.meshgrid(t, t)
    env = {"x": X, "y": Y}
    d = diff.switching_distance([g.abs_(x - 0.3)], env, ["x", "y"])
    np.testing.assert_allclose(d, np.abs(X - 0.3))
    d = diff.switching_distance([g.floor(4 * x)], env, ["x", "y"])
    np.testing.assert_allclose(d, np.abs(4 * X - np.round(4 * X)) / 4, atol=1e-15)
    d = diff.switching_distance([g.minimum(x, y)], env, ["x", "y"])
    np.testing.assert_allclose(d, np.abs(X - Y) / math.sqrt(2))
    d = diff.switching_distance([g.sin(x) + y], env, ["x", "y"])
    assert np.all(np.isinf(d))
    # a clamp of an input that is not differentiated never switches: ignored
    d = diff.switching_distance([x * g.clamp(g.var("k") - 4.0, 0.0, 1.0)], dict(env, k=4.0), ["x"])
    assert np.all(np.isinf(d))
    # singular guards: 1/x and sqrt(x) switch at 0 unless asked not to
    d = diff.switching_distance([1.0 / x], env, ["x"])
    np.testing.assert_allclose(d, np.abs(X))
    assert np.all(np.isinf(diff.switching_distance([1.0 / x], env, ["x"], singular=False)))


def test_fd_check_detects_a_wrong_gradient():
    # a deliberately broken rule must fail the check (the check is not vacuous)
    node = g.sin(3.0 * x) * y
    env = dict(x=np.random.default_rng(0).random(12_000), y=np.random.default_rng(1).random(12_000))
    fd_check(node, ("x", "y"), env, 1e-5)
    original = diff._local

    def broken(n, adj, active):
        out = original(n, adj, active)
        if n.op == "sin":
            return [(a, g.mul(piece, 1.0001), neg) for a, piece, neg in out]
        return out

    diff._local = broken
    try:
        fresh = g.sin(3.0 * x + 1e-9) * y  # a new graph, differentiated with the broken rule
        with pytest.raises(AssertionError, match="finite differences"):
            fd_check(fresh, ("x", "y"), env, 1e-5)
    finally:
        diff._local = original


def test_graph_folds_follow_blender_conventions():
    # fixes in graph.py: a folded negative base with a fractional exponent is 0 (safe_powf),
    # and -0.0 is stored as +0.0 whichever is made first (stable structural keys)
    assert g.power(-8.0, 1.0 / 3.0) is g.const(0.0)
    assert g.power(-2.0, 3.0) is g.const(-8.0)
    assert g.const(-0.0).value == 0.0 and math.copysign(1.0, g.const(-0.0).value) == 1.0
    # ... but a user's expression that asks for it is refused, not folded to 0 (a non-real power)
    with pytest.raises(ExpressionError, match="not a real number"):
        parse_expression("(-8) ** 0.5 + x")
