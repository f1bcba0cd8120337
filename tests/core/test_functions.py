"""The graph's newer pieces against independent float64 computations: Blender's White Noise
hash (hash3), functions called from graphs (call), the folding rules, the no-fade variant and
the library patterns' periodicity by construction (which lets the emitters drop f)."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from ..conftest import load_source_package

ab = load_source_package()
from analytic_bump.core import height, patterns  # noqa: E402
from analytic_bump.core.expr import diff  # noqa: E402
from analytic_bump.core.expr import graph as g  # noqa: E402
from analytic_bump.core.expr.numpy_eval import evaluate  # noqa: E402
from analytic_bump.core.expr.white_noise import white_noise3  # noqa: E402


# -- hash3: Blender's White Noise (3D Value) ----------------------------------------------------

def _lookup3_reference(x: float, y: float, z: float) -> float:
    """Jenkins' lookup3 ``final`` on the float32 bits, with Python integers (not numpy), and
    the float32 value Blender makes of the 32-bit result: an independent implementation."""
    M = 0xFFFFFFFF

    def rot(v, k):
        return ((v << k) | (v >> (32 - k))) & M

    words = [struct.unpack("<I", struct.pack("<f", v))[0] for v in (x, y, z)]
    a = b = c = (0xDEADBEEF + (3 << 2) + 13) & M
    a, b, c = (a + words[0]) & M, (b + words[1]) & M, (c + words[2]) & M
    for target, source, k in (("c", "b", 14), ("a", "c", 11), ("b", "a", 25), ("c", "b", 16),
                              ("a", "c", 4), ("b", "a", 14), ("c", "b", 24)):
        regs = {"a": a, "b": b, "c": c}
        t = regs[target] ^ regs[source]
        regs[target] = (t - rot(regs[source], k)) & M
        a, b, c = regs["a"], regs["b"], regs["c"]
    as_float32 = struct.unpack("<f", struct.pack("<f", float(c)))[0]  # round to float32
    return as_float32 / 4294967296.0  # float32(0xFFFFFFFF) is 2^32: an exact scaling


def test_white_noise_matches_an_independent_lookup3():
    rng = np.random.default_rng(11)
    points = np.concatenate([rng.integers(-3000, 3000, (300, 3)).astype(float),
                             rng.uniform(-50.0, 50.0, (300, 3)), [[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]]])
    points = points.astype(np.float32).astype(np.float64)  # what a float32 socket holds
    got = white_noise3(points[:, 0], points[:, 1], points[:, 2])
    ref = np.array([_lookup3_reference(*p) for p in points])
    np.testing.assert_array_equal(got, ref)
    assert 0.0 <= got.min() and got.max() <= 1.0
    assert 0.45 < got.mean() < 0.55 and len(np.unique(got)) == len(got)  # looks uniform, no repeats


def test_hash3_node_is_piecewise_constant_and_folds():
    x, y = g.var("x"), g.var("y")
    h = g.hash3(g.floor(x), g.floor(y), 5.0)
    assert diff.gradient(h * x, ("x",))[0] is h  # d(h x)/dx = h: nothing flows through the hash
    folded = g.hash3(2.0, 3.0, 4.0)
    assert folded.op == "const" and folded.value == _lookup3_reference(2.0, 3.0, 4.0)
    (v,) = evaluate([h], {"x": np.array([2.5, 2.9]), "y": np.array([3.1, 3.7])})
    assert v[0] == v[1] == _lookup3_reference(2.0, 3.0, 5.0)


# -- call: functions ---------------------------------------------------------------------------

def _bumpy(a, b, k):
    return g.sin(a * k) * b * b + a * g.cos(b)


FN = diff.function("Test Bumpy", ("a", "b", "k"), _bumpy, ("a", "b"), ("Bump",))


def test_call_value_and_gradient_match_finite_differences():
    u, v = g.var("u"), g.var("v")
    k = g.floor(g.var("k") + 0.5)  # not differentiable in u, v: a plain argument
    out = 2.0 * g.call(FN, 0, (u * 3.0 + v, u - v * v, k)) + g.call(FN, 0, (v, u, k + 1.0))
    du, dv = diff.gradient(out, ("u", "v"))
    rng = np.random.default_rng(5)
    env = {"u": rng.uniform(-2, 2, 500), "v": rng.uniform(-2, 2, 500), "k": 2.2}
    value, gu, gv = evaluate([out, du, dv], env)

    def direct(uu, vv):  # the same formula written out in numpy
        def bumpy(a, b, kk):
            return np.sin(a * kk) * b * b + a * np.cos(b)
        return 2.0 * bumpy(3.0 * uu + vv, uu - vv * vv, 2.0) + bumpy(vv, uu, 3.0)

    np.testing.assert_allclose(value, direct(env["u"], env["v"]), rtol=0, atol=1e-12)
    eps = 1e-6
    fd_u = (direct(env["u"] + eps, env["v"]) - direct(env["u"] - eps, env["v"])) / (2 * eps)
    fd_v = (direct(env["u"], env["v"] + eps) - direct(env["u"], env["v"] - eps)) / (2 * eps)
    # central differences at eps 1e-6 on values of order 10: measured error 2e-9
    np.testing.assert_allclose(gu, fd_u, rtol=0, atol=1e-7)
    np.testing.assert_allclose(gv, fd_v, rtol=0, atol=1e-7)
    # one node per output, shared by equal call sites; inline() gives the same numbers
    assert g.call(FN, 0, (u, v, k)) is g.call(FN, 0, (u, v, k))
    inlined = evaluate(g.inline([out, du, dv]), env)
    for a, b in zip(inlined, (value, gu, gv)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_call_refuses_what_it_cannot_differentiate():
    u = g.var("u")
    out = g.call(FN, 0, (u, u, u))  # k is not differentiable, but depends on u here
    with pytest.raises(ValueError, match="no derivative"):
        diff.gradient(out, ("u",))
    with pytest.raises(ValueError, match="takes 3 arguments"):
        g.call(FN, 0, (u,))
    with pytest.raises(ValueError, match="undeclared"):
        g.define_function("Bad", ("a",), (g.var("a") + g.var("zz"),))


def test_creases_inside_functions_are_found():
    fn = diff.function("Test Kink", ("a",), lambda a: g.abs_(a - 0.25), ("a",), ("Kink",))
    x = g.var("x")
    dist = diff.switching_distance([g.call(fn, 0, (x * 2.0,))], {"x": np.array([0.125, 0.5])}, ("x",))
    np.testing.assert_allclose(dist, [0.0, 0.375], atol=1e-12)  # |2x - 1/4| / 2


# -- folding ----------------------------------------------------------------------------------

def test_folding_rules_keep_the_value():
    x, y = g.var("x"), g.var("y")
    assert (x + y) - y is x and (y + x) - y is x  # (p + b) - b = p
    folded = 3.0 * (x * 0.5)
    assert folded.op == "mul" and {a.value for a in folded.args if a.op == "const"} == {1.5}
    assert (0.5 * x) * 4.0 is g.mul(2.0, x)
    assert x * 1.0 is x and x + 0.0 is x and (x * 0.0).op == "const"
    assert (g.sin(g.const(0.5)) * 2.0).op == "const"  # literal-only subtrees fold
    rng = np.random.default_rng(2)
    env = {"x": rng.uniform(-3, 3, 100), "y": rng.uniform(-3, 3, 100)}
    expr = 3.0 * (x * 0.5) + ((x + y) - y) * ((0.5 * x) * 4.0)
    (got,) = evaluate([expr], env)
    xs = env["x"]
    np.testing.assert_allclose(got, 1.5 * xs + xs * 2.0 * xs, rtol=1e-15, atol=1e-15)


# -- the height graph's variants ---------------------------------------------------------------

def _settings(pid, **kw):
    return height.HeightSettings(pattern=pid, matrix=(2.3, 0.4, -0.3, 1.9), offset=(0.37, 0.81),
                                 period_min=(-0.5, 0.25), period_max=(1.0, 1.5), **kw)


@pytest.mark.parametrize("pid", list(patterns.LIBRARY))
def test_no_fade_variant_is_the_composite_height(pid):
    """The variant without the fade stage computes amplitude · d̃(f(q(u, v))): checked against
    d̃ at the point wrapped into B by numpy's own floored modulo, and against the graph with
    the fade stage at fade 0; it has fewer nodes."""
    s = _settings(pid, pole_fade=0.0)
    rng = np.random.default_rng(7)
    uv = rng.uniform(0.0, 1.0, (3000, 2))
    full, lean = height.height_graph(pid, fade=True), height.height_graph(pid, fade=False)
    assert not lean.fade and lean.node_count() < full.node_count() - 10
    values = s.socket_values()
    h0 = evaluate([lean.height, *lean.gradient], height.environment(lean, values, uv))
    h1 = evaluate([full.height, *full.gradient], height.environment(full, values, uv))
    for a, b in zip(h0, h1):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * max(1.0, np.abs(b).max()))
    m, t = np.array(s.matrix).reshape(2, 2), np.array(values["Pattern Offset"][:2])
    lo, hi = np.array(s.period_min), np.array(s.period_max)
    q = uv @ m.T + t
    x = lo + np.mod(q - lo, hi - lo)
    env = dict(x=x[:, 0], y=x[:, 1], a0=lo[0], a1=lo[1], b0=hi[0], b1=hi[1],
               **s.param_values(patterns.LIBRARY[pid]))
    (d,) = evaluate([height.pattern_node(patterns.LIBRARY[pid])], env)
    # float64 rounding of the wrap itself (x near B's edges, steep grooves): measured 2e-15
    far = diff.switching_distance([lean.height], height.environment(lean, values, uv), ("u", "v")) > 1e-9
    assert far.mean() > 0.9
    np.testing.assert_allclose(h0[0][far], s.amplitude * d[far], rtol=0, atol=1e-12)
    assert height.settings_graph(s) is lean and height.settings_graph(_settings(pid, pole_fade=0.1)) is full


@pytest.mark.parametrize("pid", [p for p, pat in patterns.LIBRARY.items() if pat.wraps_itself])
def test_patterns_that_skip_f_are_periodic_by_construction(pid):
    """A pattern marked wraps_itself is 1-periodic in its unit coordinates for any parameter
    values (fractional counts included): shifting X, Y by whole periods changes nothing beyond
    float64 rounding, so leaving f out of the graph is exact."""
    pattern = patterns.LIBRARY[pid]
    X, Y = g.var("X"), g.var("Y")
    params = {p.name: g.var(p.name) for p in pattern.params}
    node = pattern.unit_build(X, Y, params)
    rng = np.random.default_rng(13)
    n = 4000
    env = {p.name: rng.uniform(p.min, p.max) for p in pattern.params}  # fractional counts too
    env.update(X=rng.uniform(0, 1, n), Y=rng.uniform(0, 1, n))
    (base,) = evaluate([node], env)
    far = diff.switching_distance([node], env, ("X", "Y")) > 1e-7
    assert far.mean() > 0.8
    for kx, ky in ((1, 0), (0, 1), (-3, 2), (17, -5)):
        (shifted,) = evaluate([node], dict(env, X=env["X"] + kx, Y=env["Y"] + ky))
        # measured: at most 4e-13 (the shift rounds X by up to 2e-15 times |∇d̃| ~ 1e2)
        np.testing.assert_allclose(shifted[far], base[far], rtol=0, atol=1e-10)


def test_rough_is_built_from_functions_with_the_white_noise_hash():
    hg = height.height_graph("ROUGH", fade=False)
    top = g.topological([hg.height, *hg.gradient])
    calls = [n for n in top if n.op == "call"]
    assert {g.function_of(n)[0].label for n in calls} == {"Rough Octave"}
    assert len({(n.name.split(":")[0], tuple(a.id for a in n.args)) for n in calls}) == patterns.MAX_OCTAVES
    octave = g.function_of(calls[0])[0]
    body = g.topological(list(octave.outputs))
    assert sum(n.op == "hash3" for n in body) == 4  # one hash per lattice corner
    assert not any(n.op in ("pow",) and n.stage == "pattern" for n in body)
    # graph nodes of the top graph and of one octave (the Blender group adds I/O and Combine
    # XYZ nodes: tests/blender/test_height_groups.py asserts the group's count)
    ops = [n for n in top if n.op not in ("const", "var")]
    inner = [n for n in body if n.op not in ("const", "var")]
    assert len(ops) + len(inner) <= 260, (len(ops), len(inner))  # measured 137 + 111 = 248
