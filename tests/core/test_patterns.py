"""The pattern library (core.patterns): data, analytic gradients, periodicity on any B,
float32 behaviour, the scratch and noise constructions, user-expression patterns."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analytic_bump.core import height, patterns
from analytic_bump.core.expr import diff
from analytic_bump.core.expr import graph as g
from analytic_bump.core.expr import numpy_eval
from analytic_bump.core.expr.numpy_eval import evaluate
from analytic_bump.core.expr.parse import ExpressionError

from .test_expr_diff import fd_check

IDS = list(patterns.LIBRARY)


def pattern_env(pattern, n, *, lo=(0.0, 0.0), hi=(1.0, 1.0), params=None, seed=0, margin=0.0):
    rng = np.random.default_rng(seed)
    env = dict(a0=lo[0], a1=lo[1], b0=hi[0], b1=hi[1], **pattern.defaults())
    env.update(params or {})
    env["x"] = rng.uniform(lo[0] - margin, hi[0] + margin, n)
    env["y"] = rng.uniform(lo[1] - margin, hi[1] + margin, n)
    return env


def random_params(pattern, seed):
    """Parameter values drawn inside each range; integer ones deliberately fractional."""
    rng = np.random.default_rng(seed)
    out = {}
    for p in pattern.params:
        hi = min(p.max, p.min + 0.25 * (p.max - p.min)) if p.integer else p.max
        out[p.name] = float(rng.uniform(p.min, hi))
    return out


def evaluate32(outputs, env):
    """numpy_eval's ops, every value rounded to float32: what a float32 node tree computes."""
    values = {}
    outputs = g.inline(list(outputs))  # function calls expanded: every op rounded alike
    with np.errstate(all="ignore"):
        for n in g.topological(outputs):
            if n.op == "const":
                values[n.id] = np.float32(n.value)
            elif n.op == "var":
                values[n.id] = np.asarray(env[n.name], dtype=np.float32)
            else:
                args = [values[a.id] for a in n.args]
                values[n.id] = np.asarray(numpy_eval._OPS[n.op](*args)).astype(np.float32)
    return [values[o.id].astype(np.float64) for o in outputs]


# -- the data -------------------------------------------------------------------------------

def test_library_contents():
    assert IDS == ["WAVES", "DIMPLES", "SCALES", "TILES", "SCRATCHES", "ROUGH"]
    for pid, p in patterns.LIBRARY.items():
        assert p.id == pid and p.label and p.description and p.creases and p.expression is None
        names = [q.name for q in p.params]
        assert len(set(names)) == len(names) and len({q.label for q in p.params}) == len(names)
        for q in p.params:
            assert q.name.isidentifier() and q.name not in height.INPUT_NAMES + ("x", "y")
            assert q.min <= q.default <= q.max and q.description and q.label
            if q.integer:
                assert q.default == int(q.default) and q.min == int(q.min) and q.max == int(q.max)
        assert p.defaults() == {q.name: q.default for q in p.params}
        assert p.param(names[0]) is p.params[0]
        with pytest.raises(KeyError):
            p.param("nope")


# -- gradients ------------------------------------------------------------------------------

CASES = {
    "unit": dict(lo=(0.0, 0.0), hi=(1.0, 1.0), random=False),
    "odd": dict(lo=(-0.7, 2.0), hi=(1.3, 2.5), random=True),
}


# Relative gradient error allowed against 4th-order finite differences (fd_check's measure),
# about 20x (SCALES: 7x) the worst of the two cases measured (bpy 5.2.4 venv, numpy float64): WAVES 8.0e-11,
# DIMPLES 4.2e-11, SCALES 1.4e-7 (the stencil's truncation next to its creases), TILES 4.8e-11,
# SCRATCHES 7.8e-11, ROUGH 4.9e-11.  A wrong derivative rule gives errors of order 1.
FD_TOL = {"WAVES": 2e-9, "DIMPLES": 1e-9, "SCALES": 1e-6, "TILES": 1e-9, "SCRATCHES": 2e-9, "ROUGH": 1e-9}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("pid", IDS)
def test_gradient_matches_finite_differences(pid, case):
    pattern = patterns.LIBRARY[pid]
    c = CASES[case]
    params = random_params(pattern, 11) if c["random"] else None
    env = pattern_env(pattern, 14_000, lo=c["lo"], hi=c["hi"], params=params, seed=3, margin=0.3)
    step = 1e-5 * min(c["hi"][0] - c["lo"][0], c["hi"][1] - c["lo"][1])
    fd_check(height.pattern_node(pattern), ("x", "y"), env, step, tol=FD_TOL[pid])


# -- periodicity ----------------------------------------------------------------------------

@pytest.mark.parametrize("case", ["default", "random", "max", "min"])
@pytest.mark.parametrize("pid", IDS)
def test_continuous_across_the_edges_of_B(pid, case):
    pattern = patterns.LIBRARY[pid]
    if case == "default":
        s = height.HeightSettings(pattern=pid)
    else:
        params = {
            "random": random_params(pattern, 5),
            "max": {p.name: p.max for p in pattern.params},
            "min": {p.name: p.min for p in pattern.params},
        }[case]
        s = height.HeightSettings(pattern=pid, period_min=(-0.7, 2.0), period_max=(1.3, 2.45),
                                  params=params)
    jump = height.periodicity_jump(s, samples=1001)
    assert jump["scale"] > 0.01
    assert jump["x"] <= 1e-9 and jump["y"] <= 1e-9, jump
    # the same point of the torus seen from both sides: the same branch, the same slope
    assert jump["grad_x"] <= 1e-7 * (1 + jump["scale"]) and jump["grad_y"] <= 1e-7 * 1e3, jump


@pytest.mark.parametrize("pid", IDS)
def test_periodic_for_negative_and_shifted_coordinates(pid):
    pattern = patterns.LIBRARY[pid]
    lo, hi = (-0.5, 1.0), (1.25, 3.0)
    env = pattern_env(pattern, 5000, lo=lo, hi=hi, params=random_params(pattern, 2), seed=4)
    node = height.pattern_node(pattern)
    (base,) = evaluate([node], env)
    dist = diff.switching_distance([node], env, ("x", "y"))
    for kx, ky in ((-1, 0), (0, -3), (2, 1), (-7, 5)):
        shifted = dict(env, x=env["x"] + kx * (hi[0] - lo[0]), y=env["y"] + ky * (hi[1] - lo[1]))
        (v,) = evaluate([node], shifted)
        ok = dist > 1e-9  # points exactly on a jump may round to either side
        np.testing.assert_allclose(v[ok], base[ok], atol=1e-9)


@pytest.mark.parametrize("pid", IDS)
def test_values_are_in_a_height_like_range(pid):
    pattern = patterns.LIBRARY[pid]
    for params in (None, random_params(pattern, 9)):
        env = pattern_env(pattern, 40_000, params=params, seed=6)
        (v,) = evaluate([height.pattern_node(pattern)], env)
        assert np.all(np.isfinite(v))
        assert -2.0 <= v.min() and v.max() <= 1.5, (v.min(), v.max())
        assert v.max() - v.min() > 0.3 and np.std(v) > 0.01


@pytest.mark.parametrize("pid", [p.id for p in patterns.LIBRARY.values()
                                 if any(q.integer for q in p.params)])
def test_integer_parameters_are_rounded_in_the_graph(pid):
    pattern = patterns.LIBRARY[pid]
    q = next(q for q in pattern.params if q.integer)
    env = pattern_env(pattern, 2000, seed=8)
    node = height.pattern_node(pattern)
    base = q.default + 2.0
    (a,) = evaluate([node], dict(env, **{q.name: base}))
    (b,) = evaluate([node], dict(env, **{q.name: base + 0.3}))
    (c,) = evaluate([node], dict(env, **{q.name: base - 0.45}))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)


# -- sizes and float32 ----------------------------------------------------------------------

NODE_BUDGET = {"WAVES": 250, "DIMPLES": 250, "SCALES": 400, "TILES": 250, "SCRATCHES": 700,
               "ROUGH": 1700}


@pytest.mark.parametrize("pid", IDS)
def test_node_counts_stay_moderate(pid):
    hg = height.height_graph(pid)
    assert hg.node_count() <= NODE_BUDGET[pid]


@pytest.mark.parametrize("pid", IDS)
def test_float32_evaluation_agrees_with_float64(pid):
    """The node trees compute in float32: same graph, every value rounded to float32, must stay
    finite and close to float64 away from creases (the noise hash is exact, see below)."""
    hg = height.height_graph(pid)
    s = height.HeightSettings(pattern=pid, offset=(0.37, -12.6))
    uv = np.random.default_rng(12).random((20_000, 2))
    env = height.environment(hg, s.socket_values(), uv)
    outs = [hg.height, *hg.gradient]
    f64, f32 = evaluate(outs, env), evaluate32(outs, env)
    assert all(np.all(np.isfinite(v)) for v in f32)
    far = diff.switching_distance([hg.height], env, ("u", "v")) > 1e-5
    assert far.mean() > 0.5
    amp = s.amplitude
    assert np.max(np.abs(f32[0] - f64[0])[far]) <= 2e-4 * amp
    gscale = math.sqrt(np.mean(f64[1] ** 2 + f64[2] ** 2))
    for a, b in zip(f32[1:], f64[1:]):
        assert np.max(np.abs(a - b)[far]) <= 1e-2 * gscale


def test_noise_lattice_hash_is_exact_in_float32():
    """Rough's octave hashes integer lattice corners: the float32 evaluation (what the node
    trees compute) hashes exactly the same bits as float64, so the values agree exactly."""
    fn = patterns._octave()
    rng = np.random.default_rng(3)
    env = dict(X=rng.uniform(0.0, 1.0, 4000), Y=rng.uniform(0.0, 1.0, 4000), n=64.0 * 32,
               salt=5.0 + 289.0 * 5)
    corners = [n for n in g.topological(list(fn.outputs)) if n.op == "hash3"]
    assert len(corners) == 4
    h64 = evaluate(corners, env)
    h32 = evaluate32(corners, env)
    for a, b in zip(h64, h32):
        np.testing.assert_array_equal(a, b)
        assert 0.0 <= a.min() and a.max() <= 1.0 and np.std(a) > 0.2


def test_noise_is_periodic_per_octave_and_seeded():
    pattern = patterns.ROUGH
    env = pattern_env(pattern, 3000, seed=2)
    node = height.pattern_node(pattern)
    (a,) = evaluate([node], env)
    (b,) = evaluate([node], dict(env, seed=1.0))
    (c,) = evaluate([node], dict(env, octaves=1.0))
    assert np.std(a - b) > 0.1 and np.std(a - c) > 0.05


# -- scales and scratches -------------------------------------------------------------------

@pytest.mark.parametrize("radius", [0.55, 0.62, 0.75])
def test_scales_cover_the_plane(radius):
    """Every point lies on some visible scale: the height is 0 only on the outlines."""
    pattern = patterns.SCALES
    env = pattern_env(pattern, 50_000, params={"radius": radius}, seed=1)
    (v,) = evaluate([height.pattern_node(pattern)], env)
    assert np.mean(v <= 1e-6) < 2e-3 and v.min() >= 0.0


def test_scratch_directions_are_every_primitive_direction_once():
    """One of each +- pair of integer directions with gcd 1 and |p|, |q| <= 4, enumerated here
    from scratch: 24 pairs (of the 48 primitive vectors in [-4, 4]^2)."""
    dirs = patterns._primitive_directions()
    vectors = {(p, q) for p in range(-4, 5) for q in range(-4, 5) if math.gcd(p, q) == 1}
    assert len(vectors) == 48 and len(dirs) == 24 == len(set(dirs))
    assert {d for d in dirs} | {(-p, -q) for p, q in dirs} == vectors


def test_scratch_construction():
    for p_, q in patterns._primitive_directions():
        a, b = patterns._bezout(p_, q)
        assert q * a - p_ * b == 1 and math.gcd(p_, q) == 1
    assert patterns._scratch_table(7, 8) == patterns._scratch_table(7, 8)
    assert patterns._scratch_table(7, 8) != patterns._scratch_table(8, 8)
    other = patterns.make_scratches(seed=3, count=5)
    assert other.id == "SCRATCHES" and other.label == "Scratches 3-5"
    assert patterns.SCRATCHES.label == "Scratches"
    jump = height.periodicity_jump(other)
    assert jump["x"] <= 1e-9 and jump["y"] <= 1e-9
    with pytest.raises(ValueError):
        patterns.make_scratches(count=0)


# -- user expressions -----------------------------------------------------------------------

def test_expression_pattern():
    p = patterns.expression_pattern("k*sin(2*pi*x) + abs(y - 0.5)", {"k": 2.0})
    assert p.id == "EXPRESSION" and p.expression == "k*sin(2*pi*x) + abs(y - 0.5)"
    assert p.label.startswith("Expression ") and len(p.label) == len("Expression ") + 6
    assert [(q.name, q.label, q.default) for q in p.params] == [("p_k", "k", 2.0)]
    assert "abs" in p.creases
    # cached; the label depends on the graph and the parameter names, not on spacing or values
    assert patterns.expression_pattern("k*sin(2*pi*x) + abs(y - 0.5)", {"k": 2.0}) is p
    same = patterns.expression_pattern("k * sin(2*pi*x)+abs(y-0.5)", {"k": 5.0})
    assert same.label == p.label
    assert patterns.expression_pattern("k*sin(2*pi*x)", {"k": 2.0}).label != p.label
    smooth = patterns.expression_pattern("sin(x)")
    assert smooth.params == () and "None" in smooth.creases
    node = height.pattern_node(p)
    env = dict(x=np.array([0.25, 0.1]), y=np.array([0.0, 0.9]), p_k=3.0)
    (v,) = evaluate([node], env)
    np.testing.assert_allclose(v, 3.0 * np.sin(2 * np.pi * env["x"]) + np.abs(env["y"] - 0.5))
    # a parameter named like a height-graph input is fine: it is namespaced
    q = patterns.expression_pattern("u*x + amplitude", {"u": 1.0, "amplitude": 2.0})
    assert {x.name for x in q.params} == {"p_u", "p_amplitude"}
    height.height_graph(q)
    # ... but its socket is named after it, so the two socket-like names are refused
    for taken in ("UV", "Amplitude"):
        with pytest.raises(ExpressionError, match="taken by an input"):
            patterns.expression_pattern("x", {taken: 1.0})


def test_get_pattern():
    assert patterns.get_pattern("TILES") is patterns.TILES
    with pytest.raises(ValueError, match="unknown pattern 'NOPE'; choose one of WAVES"):
        patterns.get_pattern("NOPE")
    p = patterns.get_pattern("EXPRESSION", "a*x", "a=0.5")
    assert p.params[0].default == 0.5
    assert patterns.get_pattern("EXPRESSION", "a*x", {"a": 0.5}) is p
    with pytest.raises(ExpressionError, match="empty"):
        patterns.get_pattern("EXPRESSION", "")
    with pytest.raises(ExpressionError, match="unknown name 'b'"):
        patterns.get_pattern("EXPRESSION", "b*x")
    with pytest.raises(ExpressionError, match="finite"):
        patterns.expression_pattern("a*x", {"a": math.inf})


def test_period_warning_names_the_jump():
    from analytic_bump.core import height, seams

    periodic = height.HeightSettings(pattern="EXPRESSION", expression="sin(2*pi*x)*cos(2*pi*y)")
    assert seams.period_warning(periodic) == ""
    broken = height.HeightSettings(pattern="EXPRESSION", expression="x*x")
    message = seams.period_warning(broken)
    assert "opposite sides of B" in message and "jumps of 1 across x" in message
    for pid in ("WAVES", "DIMPLES", "SCALES", "TILES", "SCRATCHES", "ROUGH"):
        assert seams.period_warning(height.HeightSettings(pattern=pid)) == "", pid
