"""The composite height (core.height): sockets and graph contract, the gradient in patch
parameters, amplitude and pole fade, offset reduction and periodicity, settings validation."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from analytic_bump.core import height, patterns
from analytic_bump.core.expr import graph as g
from analytic_bump.core.expr.numpy_eval import evaluate

from .test_expr_diff import fd_check

IDS = list(patterns.LIBRARY)
EXPR = dict(pattern="EXPRESSION", expression="k*sin(2*pi*x)*cos(2*pi*y) + 0.2*abs(fract(x + y) - 0.5)",
            expression_params={"k": 0.8})
ODD = dict(matrix=(3.0, -1.0, 2.0, 5.0), offset=(0.37, -1.21), period_min=(-0.25, 1.0),
           period_max=(1.5, 2.25), amplitude=0.03)


def settings_for(pid, **kw):
    if pid == "EXPRESSION":
        return height.HeightSettings(**EXPR, **kw)
    return height.HeightSettings(pattern=pid, **kw)


ALL = IDS + ["EXPRESSION"]


# -- the contract ---------------------------------------------------------------------------

def test_common_sockets():
    names = [s.name for s in height.COMMON_SOCKETS]
    assert names == ["UV", "Pattern Matrix Row 1", "Pattern Matrix Row 2", "Pattern Offset",
                     "Period Min", "Period Max", "Amplitude", "Pole Fade", "Pole Axis"]
    comps = {s.name: s.components for s in height.COMMON_SOCKETS}
    assert comps["UV"] == ("u", "v", "") and comps["Pole Axis"] == ("pole_au", "pole_av", "pole_b")
    assert comps["Pattern Matrix Row 1"] == ("L00", "L01", "")
    assert comps["Pattern Matrix Row 2"] == ("L10", "L11", "")
    assert comps["Pattern Offset"] == ("t0", "t1", "") and comps["Amplitude"] == ("amplitude",)
    assert comps["Period Min"] == ("a0", "a1", "") and comps["Period Max"] == ("b0", "b1", "")
    for s in height.COMMON_SOCKETS:
        assert s.type in ("VECTOR", "FLOAT") and s.min < s.max and s.description
        if s.type == "VECTOR":
            assert len(s.default) == 3 and len(s.components) == 3
        else:
            assert isinstance(s.default, float) and len(s.components) == 1


@pytest.mark.parametrize("pid", ALL)
def test_height_graph_contract(pid):
    s = settings_for(pid)
    pattern = s.pattern_obj()
    hg = height.height_graph(pattern)
    assert hg is height.height_graph(pattern)  # cached
    assert hg.pattern is pattern and len(hg.gradient) == 2
    assert hg.sockets[: len(height.COMMON_SOCKETS)] == height.COMMON_SOCKETS
    extra = hg.sockets[len(height.COMMON_SOCKETS):]
    assert [(x.name, x.components) for x in extra] == [(p.label, (p.name,)) for p in pattern.params]
    fed = {c for x in hg.sockets for c in x.components if c}
    assert g.variables([hg.height, *hg.gradient]) <= fed  # every input is a socket
    assert re.fullmatch(r"[0-9a-f]{40}", hg.key)
    stages = {n.stage for n in g.topological([hg.height, *hg.gradient]) if n.op not in ("const", "var")}
    assert {"q", "f", "pattern", "fade", "gradient", "output"} <= stages
    if pid != "EXPRESSION":
        assert height.height_graph(pid) is hg  # by id, too


def test_keys_differ_and_are_stable():
    keys = {height.height_graph(pid).key for pid in IDS}
    assert len(keys) == len(IDS)
    hg = height.height_graph("WAVES")
    height._CACHE.clear()
    again = height.height_graph("WAVES")
    assert again is not hg and again.key == hg.key and again.height is hg.height


# -- gradient -------------------------------------------------------------------------------

@pytest.mark.parametrize("pid", ALL)
def test_amplitude_zero_gives_exactly_zero(pid):
    uv = np.random.default_rng(1).uniform(-0.5, 1.5, (5000, 2))
    pole = np.tile((0.0, 1.0, 0.0), (5000, 1))
    for kw in ({}, dict(pole_fade=0.3), ODD):
        kw = dict(kw, amplitude=0.0)
        h, gu, gv = height.evaluate(settings_for(pid, **kw), uv, pole)
        assert np.all(h == 0.0) and np.all(gu == 0.0) and np.all(gv == 0.0)


@pytest.mark.parametrize("pid", ALL)
def test_gradient_is_pattern_gradient_times_L(pid):
    """g = A ∇d̃(f(q(u))) · L exactly (f has Jacobian I): compare with d̃'s own gradient."""
    s = settings_for(pid, **ODD)
    pattern = s.pattern_obj()
    uv = np.random.default_rng(2).uniform(-1, 2, (4000, 2))
    h, gu, gv = height.evaluate(s, uv)
    L = np.array(s.matrix).reshape(2, 2)
    t = height.reduce_offset(s.offset, s.period_min, s.period_max)
    sq = uv @ L.T + t
    lo, hi = np.array(s.period_min), np.array(s.period_max)
    xy = lo + np.mod(sq - lo, hi - lo)
    d = height.pattern_node(pattern)
    dx, dy = height._pattern_gradient(pattern)
    env = dict(x=xy[:, 0], y=xy[:, 1], a0=lo[0], a1=lo[1], b0=hi[0], b1=hi[1], **s.param_values())
    dv, gx, gy = evaluate([d, dx, dy], env)
    A = s.amplitude
    scale = A * math.sqrt(np.mean(gx ** 2 + gy ** 2)) * np.abs(L).max()
    np.testing.assert_allclose(h, A * dv, atol=1e-12)
    np.testing.assert_allclose(gu, A * (gx * L[0, 0] + gy * L[1, 0]), atol=1e-9 * scale)
    np.testing.assert_allclose(gv, A * (gx * L[0, 1] + gy * L[1, 1]), atol=1e-9 * scale)


# Relative gradient error allowed in (u, v) (fd_check's measure, step 1e-6), about 20x what was
# measured (bpy 5.2.4 venv): WAVES 4.1e-10, DIMPLES 4.3e-10, SCALES 9.1e-9, TILES 4.5e-10,
# SCRATCHES 1.5e-9, ROUGH 5.5e-10, EXPRESSION 4.5e-10.
UV_FD_TOL = {"WAVES": 1e-8, "DIMPLES": 1e-8, "SCALES": 2e-7, "TILES": 1e-8, "SCRATCHES": 3e-8,
             "ROUGH": 1e-8, "EXPRESSION": 1e-8}


@pytest.mark.parametrize("pid", ALL)
def test_gradient_in_uv_matches_finite_differences(pid):
    s = settings_for(pid, pole_fade=0.15, **ODD)
    hg = height.height_graph(s.pattern_obj())
    rng = np.random.default_rng(3)
    n = 13_000
    uv = rng.uniform(-0.2, 1.2, (n, 2))
    pole = np.stack([np.zeros(n), np.ones(n), np.zeros(n)], -1)  # e = v: a pole along v = 0
    env = height.environment(hg, s.socket_values(), uv, pole)
    fd_check(hg.height, ("u", "v"), env, 1e-6, tol=UV_FD_TOL[pid])


# -- pole fade ------------------------------------------------------------------------------

@pytest.mark.parametrize("pid", IDS)
def test_pole_fade(pid):
    rng = np.random.default_rng(4)
    n = 3000
    u = rng.random(n)
    pole = np.tile((0.0, 1.0, 0.0), (n, 1))  # e = v
    fade = 0.2
    plain = height.HeightSettings(pattern=pid)
    faded = height.HeightSettings(pattern=pid, pole_fade=fade)
    # at the collapsed edge (e = 0) height and gradient vanish exactly
    uv0 = np.stack([u, np.zeros(n)], -1)
    h, gu, gv = height.evaluate(faded, uv0, pole)
    assert np.all(h == 0) and np.all(gu == 0) and np.all(gv == 0)
    # beyond the fade width nothing changes; inside it the height is scaled down
    for v, exact in ((0.25, True), (0.9, True), (0.05, False), (0.12, False)):
        uv = np.stack([u, np.full(n, v)], -1)
        a = height.evaluate(plain, uv, pole)
        b = height.evaluate(faded, uv, pole)
        if exact:
            for x, y in zip(a, b):
                np.testing.assert_array_equal(x, y)
        else:
            w = (v / fade) ** 2 * (3 - 2 * v / fade)
            np.testing.assert_allclose(b[0], w * a[0], atol=1e-15)
    # gradient -> 0 continuously towards the pole
    gmax = []
    for v in (1e-2, 1e-3, 1e-4):
        _, gu, gv = height.evaluate(faded, np.stack([u, np.full(n, v)], -1), pole)
        gmax.append(np.max(np.hypot(gu, gv)))
    assert gmax[2] < gmax[1] < gmax[0] and gmax[2] < 0.05 * gmax[0]
    # no pole (the default axis (0, 0, 1): e = 1) -> fade has no effect
    uv = rng.random((n, 2))
    for x, y in zip(height.evaluate(plain, uv), height.evaluate(faded, uv)):
        np.testing.assert_array_equal(x, y)


# -- offset reduction and periodicity --------------------------------------------------------

def test_reduce_offset():
    assert height.reduce_offset((0.25, -0.25), (0, 0), (1, 1)) == (0.25, 0.75)
    assert height.reduce_offset((1e7 + 0.5, -3.0), (0, 1), (1, 3)) == (0.5, 1.0)
    r = height.reduce_offset((123.456, -98.7), (-0.25, 1.0), (1.5, 2.25))
    for t, rr, w in zip((123.456, -98.7), r, (1.75, 1.25)):
        assert 0 <= rr < w and abs((t - rr) / w - round((t - rr) / w)) < 1e-9
    assert height.reduce_offset((-1e-300, 0.0), (0, 0), (1, 1))[0] in (0.0, 1.0 - 1e-300)
    with pytest.raises(ValueError):
        height.reduce_offset((0.0, 0.0), (0.0, 0.0), (0.0, 1.0))
    with pytest.raises(ValueError):
        height.reduce_offset((math.inf, 0.0), (0.0, 0.0), (1.0, 1.0))


@pytest.mark.parametrize("pid", IDS)
def test_huge_offsets_are_periodic(pid):
    """t and t + k (b - a) give the same height and gradient, for k up to 1e6 (float64)."""
    base = dict(ODD, offset=(0.37, -1.21))
    s = height.HeightSettings(pattern=pid, **base)
    uv = np.random.default_rng(5).random((3000, 2))
    ref = height.evaluate(s, uv)
    w = (1.75, 1.25)
    gscale = max(np.abs(ref[1]).max(), np.abs(ref[2]).max())
    for k in (1, -1, 37, -1000, 10**5, 10**6):
        t = (0.37 + k * w[0], -1.21 - 3 * k * w[1])
        got = height.evaluate(height.HeightSettings(pattern=pid, **dict(base, offset=t)), uv)
        # Every point (none of 3000 random ones lies within rounding of a jump).  Measured, worst
        # at k = 1e6 (the reduced offset's float64 rounding grows with k): |h - h_ref| <= 1.6e-8
        # of the amplitude (SCRATCHES), gradients <= 4.5e-8 of the largest (SCALES, SCRATCHES).
        np.testing.assert_allclose(got[0], ref[0], rtol=0, atol=1e-7 * s.amplitude)
        tol = 1e-6 * gscale
        np.testing.assert_allclose(got[1], ref[1], rtol=0, atol=tol)
        np.testing.assert_allclose(got[2], ref[2], rtol=0, atol=tol)
    vals = s.socket_values()
    assert vals["Pattern Offset"][0] < 1.75 and vals["Pattern Offset"][1] < 1.25


@pytest.mark.parametrize("pid", IDS)
def test_negative_coordinates_and_whole_periods(pid):
    """With an integer L and B = [0, 1]², (u, v) and (u, v) + integers are the same point of
    the pattern: patches join across edges, also for negative parameters."""
    s = height.HeightSettings(pattern=pid, matrix=(4.0, 1.0, -2.0, 3.0), offset=(0.2, 0.9))
    uv = np.random.default_rng(6).uniform(-5, -4, (3000, 2))
    a = height.evaluate(s, uv)
    b = height.evaluate(s, uv + (5.0, 7.0))
    # Every point; measured: |h| differences <= 5.3e-15, gradients <= 1.5e-12 of the largest
    # (SCRATCHES); the bounds are about 20x that.
    np.testing.assert_allclose(a[0], b[0], rtol=0, atol=1e-13)
    for x, y in zip(a[1:], b[1:]):
        np.testing.assert_allclose(x, y, rtol=0, atol=3e-11 * np.abs(x).max())


def test_periodicity_jump_of_expressions():
    ok = height.HeightSettings(pattern="EXPRESSION", expression="sin(2*pi*x)*cos(2*pi*y)")
    j = height.periodicity_jump(ok)
    assert j["x"] < 1e-12 and j["y"] < 1e-12 and j["grad_x"] < 1e-9 and j["scale"] > 0.9
    bad = height.HeightSettings(pattern="EXPRESSION", expression="x + 0.5*sin(pi*y)")
    j = height.periodicity_jump(bad)
    assert j["x"] == pytest.approx(1.0) and j["y"] < 1e-12
    assert j["grad_y"] == pytest.approx(math.pi)
    wide = height.HeightSettings(pattern="EXPRESSION", expression="x", period_min=(-1, 0),
                                 period_max=(3, 1))
    assert height.periodicity_jump(wide)["x"] == pytest.approx(4.0)
    assert height.periodicity_jump(patterns.WAVES)["x"] < 1e-9


# -- settings -------------------------------------------------------------------------------

def test_defaults_and_socket_values():
    s = height.HeightSettings()
    s.validate()
    assert s.pattern_obj() is patterns.WAVES
    vals = s.socket_values()
    hg = height.height_graph(s.pattern_obj())
    assert set(vals) == {x.name for x in hg.sockets} - set(height.PER_POINT_SOCKETS)
    assert vals["Pattern Matrix Row 1"] == (1.0, 0.0, 0.0)
    assert vals["Pattern Matrix Row 2"] == (0.0, 1.0, 0.0)
    assert vals["Amplitude"] == 0.01 and vals["Waves X"] == 4.0
    s = height.HeightSettings(pattern="DIMPLES", params={"cells": 12}, offset=(3.25, -0.5))
    vals = s.socket_values()
    assert vals["Cells"] == 12.0 and vals["Radius"] == patterns.DIMPLES.param("radius").default
    assert vals["Pattern Offset"] == (0.25, 0.5, 0.0)


def test_expression_settings():
    s = height.HeightSettings(**EXPR)
    s.validate()
    assert s.socket_values()["k"] == 0.8
    assert height.HeightSettings(**EXPR, params={"k": 0.5}).socket_values()["k"] == 0.5
    assert height.HeightSettings(**EXPR, params={"p_k": 0.25}).socket_values()["k"] == 0.25
    simple = height.HeightSettings(pattern="EXPRESSION", expression="k*sin(2*pi*x)",
                                   expression_params={"k": 2.0}, amplitude=0.5,
                                   matrix=(1, 0, 0, 1))
    uv = np.random.default_rng(7).random((100, 2))
    h, gu, gv = simple.pattern_obj() and height.evaluate(simple, uv)
    np.testing.assert_allclose(h, 0.5 * 2.0 * np.sin(2 * np.pi * uv[:, 0]), atol=1e-12)
    np.testing.assert_allclose(gu, 0.5 * 2.0 * 2 * np.pi * np.cos(2 * np.pi * uv[:, 0]), atol=1e-9)
    np.testing.assert_allclose(gv, 0.0, atol=1e-12)
    out = height.evaluate(simple, uv.reshape(4, 25, 2))
    assert all(o.shape == (4, 25) for o in out)


VALIDATION = [
    (dict(matrix=(1, 0, math.nan, 1)), "the pattern matrix must be finite"),
    (dict(matrix=(1, 0, 1)), "the pattern matrix must have 4 numbers"),
    (dict(matrix=(1e6, 0, 0, 1)), "pattern matrix entries must be within"),
    (dict(offset=(math.inf, 0)), "the pattern offset must be finite"),
    (dict(period_max=(1, 0)), "period max must exceed period min in y"),
    (dict(period_min=(2, 0)), "period max must exceed period min in x"),
    (dict(amplitude=math.nan), "amplitude must be a finite number"),
    (dict(amplitude=50.0), "amplitude must be a finite number within"),
    (dict(pole_fade=-0.1), "pole fade must be between 0 and 1"),
    (dict(params={"frequency": 2}), "has no parameter 'frequency' (its parameters: waves_x"),
    (dict(params={"sharpness": 3.0}), "Sharpness = 3 is outside [0, 1]"),
    (dict(params={"sharpness": math.inf}), "must be finite"),
    (dict(pattern="NOPE"), "unknown pattern 'NOPE'"),
    (dict(pattern="EXPRESSION", expression="x.y"), "attribute access"),
    (dict(pattern="EXPRESSION", expression="sin(x)", params={"k": 1}), "has no parameter 'k'"),
]


@pytest.mark.parametrize("kw,message", VALIDATION, ids=[m[:30] for _, m in VALIDATION])
def test_validate_messages(kw, message):
    with pytest.raises(ValueError) as info:
        height.HeightSettings(**kw).validate()
    assert message in str(info.value), str(info.value)
