"""The composite height h(u, v) and its gradient in patch parameters: the single source of truth
for every backend (shader nodes, geometry nodes, numpy).

    s  = q(u, v) = L (u, v) + t                              stage "q"
    s' = f(s) = wrap(s, a, b) per coordinate (floored mod)   stage "f"
    d  = d̃(s')                                               stage "pattern"
         (a library pattern reads X = (s - a)/(b - a) directly, through fract unless it is
         1-periodic by construction: ``Pattern.unit_build`` / ``wraps_itself``)
    w  = 1 - [pole_fade > 0] (1 - smoothstep(0, max(pole_fade, 1e-6), e)),
         e = pole_au u + pole_av v + pole_b                  stage "fade"
    h  = amplitude · w · d                                   stage "output"
         (``height_graph(fade=False)``: h = amplitude · d, no fade stage, for pole_fade = 0)
    (dh/du, dh/dv) by ``expr.diff.gradient``                 stage "gradient"

floor' = 0 makes f's Jacobian the identity, so the gradient is (∇d̃ · L) w A + d A ∇w.  The
variable names of the graph inputs are a fixed contract with the node emitters (see
``COMMON_SOCKETS``).  ``e`` is the parameter distance to a patch's collapsed edge (the teapot's
knob top and bottom centre); the mesh supplies (pole_au, pole_av, pole_b) per vertex, (0, 0, 1)
meaning none, so the height and its gradient fade to 0 at a pole, identically for bump mapping
and true displacement.
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass, field

import numpy as np

from .byte_cache import EntryCache
from .expr import graph as g
from .expr.diff import gradient as _gradient
from .expr.numpy_eval import evaluate as _evaluate
from .patterns import _RESERVED_LABELS, LIBRARY, Pattern, get_pattern


@dataclass(frozen=True)
class Socket:
    """A group input of the height node group."""

    name: str
    type: str  # 'VECTOR' | 'FLOAT'
    default: float | tuple
    min: float
    max: float
    description: str
    components: tuple[str, ...]  # var names fed by X, Y, Z ('' = unused), or the FLOAT's var


COMMON_SOCKETS: tuple[Socket, ...] = (
    Socket("UV", "VECTOR", (0.0, 0.0, 0.0), -1e4, 1e4,
           "Patch parameters (u, v) (the UV map)", ("u", "v", "")),
    Socket("Pattern Matrix Row 1", "VECTOR", (1.0, 0.0, 0.0), -1e4, 1e4,
           "First row (L00, L01) of the pattern matrix L: s = L (u, v) + t", ("L00", "L01", "")),
    Socket("Pattern Matrix Row 2", "VECTOR", (0.0, 1.0, 0.0), -1e4, 1e4,
           "Second row (L10, L11) of the pattern matrix L", ("L10", "L11", "")),
    Socket("Pattern Offset", "VECTOR", (0.0, 0.0, 0.0), -1e4, 1e4,
           "Pattern offset t (reduced modulo the period before it gets here)", ("t0", "t1", "")),
    Socket("Period Min", "VECTOR", (0.0, 0.0, 0.0), -1e4, 1e4,
           "Lower corner (a, c) of the period rectangle B", ("a0", "a1", "")),
    Socket("Period Max", "VECTOR", (1.0, 1.0, 0.0), -1e4, 1e4,
           "Upper corner (b, d) of the period rectangle B", ("b0", "b1", "")),
    Socket("Amplitude", "FLOAT", 0.01, -10.0, 10.0,
           "Height scale: d = amplitude · d̃ (object units)", ("amplitude",)),
    Socket("Pole Fade", "FLOAT", 0.0, 0.0, 1.0,
           "Fade the height to 0 within this parameter distance of a collapsed patch edge "
           "(0 = off)", ("pole_fade",)),
    Socket("Pole Axis", "VECTOR", (0.0, 0.0, 1.0), -1e4, 1e4,
           "(au, av, b): e = au u + av v + b is the parameter distance to the patch's collapsed "
           "edge; (0, 0, 1) = none", ("pole_au", "pole_av", "pole_b")),
)

# sockets fed per point from the mesh, not from the settings
PER_POINT_SOCKETS = ("UV", "Pole Axis")

INPUT_NAMES = tuple(c for s in COMMON_SOCKETS for c in s.components if c)

AMPLITUDE_LIMIT = 10.0  # |amplitude| above this is rejected (the teapot is ~6 units across)
COORDINATE_LIMIT = 1e4  # |L entries|, |period corners| above this are rejected


def _check_param_names(pattern: Pattern):
    common = {s.name for s in COMMON_SOCKETS}
    for p in pattern.params:
        if p.name in INPUT_NAMES or p.name in ("x", "y"):
            raise ValueError(f"pattern {pattern.id}: parameter name {p.name!r} clashes with a "
                             "height-graph input")
        if p.label in common:
            raise ValueError(f"pattern {pattern.id}: parameter label {p.label!r} clashes with "
                             "a height-group socket")
    labels = [p.label for p in pattern.params]
    if len(set(labels)) != len(labels):
        raise ValueError(f"pattern {pattern.id}: parameter labels must be unique")


for _p in LIBRARY.values():
    _check_param_names(_p)
assert {s.name for s in COMMON_SOCKETS if s.name.isidentifier()} <= _RESERVED_LABELS



@functools.cache
def _input_nodes() -> tuple:
    """The contract's inputs as graph nodes, made in the stage "input" before any graph here
    reads them: a node keeps the stage it was first made in, and a pattern's d̃ alone
    (``pattern_node``) reads a0 .. b1 in the stage "pattern".  Made at the first graph built,
    not when the module is imported."""
    with g.stage("input"):
        return tuple(g.var(n) for n in INPUT_NAMES)


@dataclass(frozen=True)
class HeightGraph:
    """The graph of one pattern's composite height: what every backend emits or evaluates."""

    pattern: Pattern
    height: g.Node
    gradient: tuple[g.Node, g.Node]  # (dh/du, dh/dv)
    sockets: tuple[Socket, ...]
    key: str  # sha1 of the graph's structural key and the sockets: a content hash
    fade: bool = True  # whether the pole-fade stage is in the graph (see height_graph)

    def node_count(self) -> int:
        """Graph nodes (consts and vars included) of height and gradient together."""
        return len(g.topological([self.height, *self.gradient]))


def _param_socket(p) -> Socket:
    return Socket(p.label, "FLOAT", float(p.default), float(p.min), float(p.max),
                  p.description, (p.name,))


# Built graphs per (pattern, fade): the library's patterns twice each and the expressions in
# use fit many times over (an expression pattern is remembered up to patterns' own bound).
GRAPH_CACHE_ENTRIES = 64
_CACHE = EntryCache(GRAPH_CACHE_ENTRIES)


def height_graph(pattern: Pattern | str, fade: bool = True) -> HeightGraph:
    """The HeightGraph of ``pattern`` (a Pattern or a LIBRARY id), cached per pattern.

    ``fade=False`` is the variant without the pole-fade stage: the same sockets (Pole Fade and
    Pole Axis stay, unused), fewer nodes; right wherever the pole fade is 0 (``uses_fade``),
    where both variants compute the same h.  Its content hash differs, so it is its own group.
    """
    if isinstance(pattern, str):
        pattern = get_pattern(pattern)
    fade = bool(fade)
    hg = _CACHE.get((pattern, fade))
    if hg is not None:
        return hg
    _check_param_names(pattern)
    _input_nodes()
    with g.stage("input"):
        u, v = g.var("u"), g.var("v")
        L00, L01, L10, L11 = (g.var(n) for n in ("L00", "L01", "L10", "L11"))
        t0, t1 = g.var("t0"), g.var("t1")
        a0, a1, b0, b1 = (g.var(n) for n in ("a0", "a1", "b0", "b1"))
        amplitude, pole_fade = g.var("amplitude"), g.var("pole_fade")
        au, av, ab = g.var("pole_au"), g.var("pole_av"), g.var("pole_b")
        params = {p.name: g.var(p.name) for p in pattern.params}
    with g.stage("q"):
        s0 = L00 * u + L01 * v + t0
        s1 = L10 * u + L11 * v + t1
    if pattern.unit_build is not None:
        # the pattern reads unit coordinates X = (x - a0)/(b0 - a0): computed from s directly,
        # X = fract((s - a0)/(b0 - a0)) (the same floored modulo as wrap, in units of the
        # period), or with no wrap at all when the pattern is 1-periodic by construction
        with g.stage("f"):
            X, Y = (s0 - a0) / (b0 - a0), (s1 - a1) / (b1 - a1)
            if not pattern.wraps_itself:
                X, Y = g.fract(X), g.fract(Y)
        with g.stage("pattern"):
            d = pattern.unit_build(X, Y, params)
    else:
        with g.stage("f"):
            x, y = g.wrap(s0, a0, b0), g.wrap(s1, a1, b1)
        with g.stage("pattern"):
            d = pattern.build(x, y, params)
    if fade:
        with g.stage("fade"):
            e = au * u + av * v + ab
            ramp = g.smoothstep(0.0, g.maximum(pole_fade, 1e-6), e)
            w = 1.0 - g.less_than(0.0, pole_fade) * (1.0 - ramp)
        with g.stage("output"):
            h = amplitude * (w * d)
    else:  # the variant for pole_fade = 0, where w = 1: no fade nodes at all
        with g.stage("output"):
            h = amplitude * d
    gu, gv = _gradient(h, ("u", "v"))
    sockets = COMMON_SOCKETS + tuple(_param_socket(p) for p in pattern.params)
    text = g.structural_key([h, gu, gv]) + "\n" + repr(sockets)
    hg = HeightGraph(pattern, h, (gu, gv), sockets, hashlib.sha1(text.encode()).hexdigest(),
                     fade)
    _CACHE.put((pattern, fade), hg)
    return hg


def uses_fade(pole_fade: float) -> bool:
    """Whether settings with this pole fade need the fade stage (``height_graph(fade=...)``):
    the fade is off exactly at 0 (w = 1 - [pole_fade > 0] (...))."""
    return float(pole_fade) > 0.0


def settings_graph(settings: "HeightSettings") -> HeightGraph:
    """The HeightGraph variant for ``settings``: its pattern, with the fade stage only when the
    pole fade is on.  Callers that switch variants when the fade crosses 0 use this."""
    return height_graph(settings.pattern_obj(), fade=uses_fade(settings.pole_fade))


PATTERN_CACHE_ENTRIES = 64  # per pattern: d̃ alone and its gradient (as GRAPH_CACHE_ENTRIES)


@functools.lru_cache(maxsize=PATTERN_CACHE_ENTRIES)
def pattern_node(pattern: Pattern) -> g.Node:
    """d̃ alone, as a graph in the inputs x, y, a0, a1, b0, b1 and the pattern parameters."""
    _input_nodes()
    params = {p.name: g.var(p.name) for p in pattern.params}
    return pattern.build(g.var("x"), g.var("y"), params)


# -- settings --------------------------------------------------------------------------------

def reduce_offset(offset, period_min, period_max) -> tuple[float, float]:
    """The offset t reduced modulo the period, per coordinate, into [0, b - a), in float64.

    s = L u + t is periodic in t with period (b - a), so t and t + k (b - a) give the same
    height; reducing first keeps a huge t (1e7) out of the float32 node inputs, where it would
    destroy the fraction.  After reduction |s| <= |L u| + (b - a), and float32 resolves it to
    about |s| · 6e-8: with |L u + t| up to ~1e3 periods the position inside B keeps ~1e-4 of a
    period (relative), up to ~1e5 periods only ~1e-2.  ``math.fmod`` is exact, so the reduction
    itself loses nothing beyond the float64 representation of t.
    """
    out = []
    for t, a, b in zip(offset, period_min, period_max):
        t, w = float(t), float(b) - float(a)
        if not (math.isfinite(t) and math.isfinite(w)) or w <= 0.0:
            raise ValueError(f"cannot reduce offset {t!r} modulo period {w!r}")
        r = math.fmod(t, w)
        if r < 0.0:
            r += w
        if r >= w:  # -tiny + w rounds to w
            r = 0.0
        out.append(r)
    return tuple(out)


def _floats(name, value, n):
    try:
        vals = tuple(float(v) for v in value)
    except TypeError:
        raise ValueError(f"{name} must be a sequence of {n} numbers, got {value!r}") from None
    if len(vals) != n:
        raise ValueError(f"{name} must have {n} numbers, got {len(vals)}")
    for v in vals:
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {value!r}")
    return vals


FINITE_SAMPLES = 33  # per side of B, both edges included, where an expression must be finite
_finite_checked: dict = {}  # {(expression, parameter values, B): the refusal message or ''}


def _check_finite(pattern: Pattern, params: dict, lo, hi) -> None:
    """ExpressionError where d̃ or its gradient is NaN or ±inf at a point of a grid over B
    (pow(x, -1) at x = 0, ...), saying where; computed with numpy's warnings off (they would
    fill the console), once per expression, parameters and B."""
    key = (pattern.expression, tuple(sorted(params.items())), tuple(lo), tuple(hi))
    message = _finite_checked.get(key)
    if message is None:
        message = _finite_checked[key] = _non_finite(pattern, params, lo, hi)
        if len(_finite_checked) > 256:
            _finite_checked.pop(next(iter(_finite_checked)))
    if message:
        from .expr.parse import ExpressionError

        raise ExpressionError(message)


def _non_finite(pattern, params, lo, hi) -> str:
    t = np.linspace(0.0, 1.0, FINITE_SAMPLES)
    x, y = np.meshgrid(lo[0] + (hi[0] - lo[0]) * t, lo[1] + (hi[1] - lo[1]) * t)
    x[:, -1], y[-1, :] = hi[0], hi[1]  # the far edges exactly
    env = dict(a0=lo[0], a1=lo[1], b0=hi[0], b1=hi[1], **params, x=x, y=y)
    with np.errstate(all="ignore"):
        values = _evaluate([pattern_node(pattern), *_pattern_gradient(pattern)], env)
    for what, v in zip(("d̃", "its slope d/dx", "its slope d/dy"), values):
        bad = ~np.isfinite(v)
        if bad.any():
            i = np.flatnonzero(bad)[0]
            return (f"the expression is not finite on B: {what} is {v.flat[i]:g} at (x, y) = "
                    f"({x.flat[i]:g}, {y.flat[i]:g})")
    return ""


@dataclass
class HeightSettings:
    """What the user sets; one object drives the material, the displaced twin and numpy.

    ``params`` holds pattern parameter values by ``Param.name`` (missing ones take the
    default).  For the EXPRESSION pattern, ``expression_params`` (name -> value, e.g. from
    ``parse_parameters("k=3")``) declares the parameters and gives their values; ``params`` may
    override them by Param.name ("p_k") or by the name written in the expression ("k").
    The defaults suit the teapot: each patch is (u, v) in [0, 1]², L = I puts one period of B
    on a patch (the patterns carry their own counts per period: 8 scales a row, 8 dimples ...),
    amplitude 0.01 in object units (the teapot is about 6 units across), and a pole fade of
    0.05: d fades to 0 next to the knob top and the bottom centre, where a patch edge collapses
    to a point and the points of the edge would otherwise move apart (an open twin there).
    """

    pattern: str = "WAVES"
    expression: str = ""
    expression_params: dict = field(default_factory=dict)
    amplitude: float = 0.01
    matrix: tuple = (1.0, 0.0, 0.0, 1.0)  # row-major L; the patterns carry their own counts per period
    offset: tuple = (0.0, 0.0)
    period_min: tuple = (0.0, 0.0)
    period_max: tuple = (1.0, 1.0)
    pole_fade: float = 0.05
    params: dict = field(default_factory=dict)

    def pattern_obj(self) -> Pattern:
        """The Pattern (ExpressionError, a ValueError, for a bad expression)."""
        if isinstance(self.pattern, Pattern):
            return self.pattern
        pid = self.pattern
        if pid == "EXPRESSION":
            return get_pattern("EXPRESSION", self.expression, self.expression_params)
        return get_pattern(pid)

    def validate(self) -> None:
        """Raise ValueError with a clear message if anything is unusable."""
        pattern = self.pattern_obj()
        m = _floats("the pattern matrix", self.matrix, 4)
        if max(abs(v) for v in m) > COORDINATE_LIMIT:
            raise ValueError(f"pattern matrix entries must be within ±{COORDINATE_LIMIT:g}")
        _floats("the pattern offset", self.offset, 2)
        lo = _floats("period min", self.period_min, 2)
        hi = _floats("period max", self.period_max, 2)
        for axis, a, b in zip("xy", lo, hi):
            if not b > a:
                raise ValueError(f"period max must exceed period min in {axis} "
                                 f"(got min {a:g}, max {b:g})")
            if max(abs(a), abs(b)) > COORDINATE_LIMIT:
                raise ValueError(f"period corners must be within ±{COORDINATE_LIMIT:g}")
        amp = float(self.amplitude)
        if not math.isfinite(amp) or abs(amp) > AMPLITUDE_LIMIT:
            raise ValueError(f"amplitude must be a finite number within ±{AMPLITUDE_LIMIT:g}, "
                             f"got {self.amplitude!r}")
        fade = float(self.pole_fade)
        if not (math.isfinite(fade) and 0.0 <= fade <= 1.0):
            raise ValueError(f"pole fade must be between 0 and 1, got {self.pole_fade!r}")
        known = {p.name: p for p in pattern.params}
        by_label = {p.label: p for p in pattern.params} if pattern.id == "EXPRESSION" else {}
        for name, value in dict(self.params).items():
            p = known.get(name) or by_label.get(name)
            if p is None:
                allowed = ", ".join(known) or "none"
                raise ValueError(f"pattern {pattern.label} has no parameter {name!r} "
                                 f"(its parameters: {allowed})")
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"parameter {p.label} must be finite, got {value!r}")
            if not p.min <= value <= p.max:
                raise ValueError(f"parameter {p.label} = {value:g} is outside "
                                 f"[{p.min:g}, {p.max:g}]")
        if pattern.id == "EXPRESSION":  # after the parameters: their own messages first
            _check_finite(pattern, self.param_values(pattern), lo, hi)

    def param_values(self, pattern: Pattern | None = None) -> dict[str, float]:
        """Value of every pattern parameter by Param.name (defaults filled in)."""
        pattern = pattern or self.pattern_obj()
        out = {}
        for p in pattern.params:
            value = self.params.get(p.name)
            if value is None and pattern.id == "EXPRESSION":
                value = self.params.get(p.label)
            out[p.name] = float(p.default if value is None else value)
        return out

    def socket_values(self) -> dict:
        """{socket name: value} for every socket the settings drive, i.e. all but
        ``PER_POINT_SOCKETS`` (UV and Pole Axis come from the mesh).  VECTOR values are
        3-tuples; the offset is already reduced modulo the period (``reduce_offset``)."""
        pattern = self.pattern_obj()
        m = tuple(float(v) for v in self.matrix)
        lo = tuple(float(v) for v in self.period_min)
        hi = tuple(float(v) for v in self.period_max)
        t = reduce_offset(self.offset, lo, hi)
        values = {
            "Pattern Matrix Row 1": (m[0], m[1], 0.0),
            "Pattern Matrix Row 2": (m[2], m[3], 0.0),
            "Pattern Offset": (t[0], t[1], 0.0),
            "Period Min": (lo[0], lo[1], 0.0),
            "Period Max": (hi[0], hi[1], 0.0),
            "Amplitude": float(self.amplitude),
            "Pole Fade": float(self.pole_fade),
        }
        pv = self.param_values(pattern)
        for p in pattern.params:
            values[p.label] = pv[p.name]
        return values


def environment(hg: HeightGraph, values: dict, uv, pole_axis=None) -> dict:
    """numpy_eval inputs from socket values (missing ones: socket defaults), UVs and pole axis."""
    uv = np.asarray(uv, dtype=np.float64)
    if uv.shape[-1] != 2:
        raise ValueError(f"uv must have shape (..., 2), got {uv.shape}")
    pole = np.asarray((0.0, 0.0, 1.0) if pole_axis is None else pole_axis, dtype=np.float64)
    if pole.shape[-1] != 3:
        raise ValueError(f"pole_axis must have shape (..., 3), got {pole.shape}")
    env = {}
    for s in hg.sockets:
        if s.name == "UV":
            value = (uv[..., 0], uv[..., 1])
        elif s.name == "Pole Axis":
            value = (pole[..., 0], pole[..., 1], pole[..., 2])
        else:
            value = values.get(s.name, s.default)
        if s.type == "FLOAT":
            env[s.components[0]] = float(value)
        else:
            for comp, x in zip(s.components, value):
                if comp:
                    env[comp] = x
    return env


def evaluate(settings: HeightSettings, uv, pole_axis=None):
    """(height, dh/du, dh/dv) as float64 arrays of uv's leading shape, through numpy_eval on the
    same graph the node trees are built from, with the same socket values (so the offset is
    reduced modulo the period exactly as for the nodes: a huge t gives the periodic result)."""
    settings.validate()
    hg = settings_graph(settings)
    env = environment(hg, settings.socket_values(), uv, pole_axis)
    h, gu, gv = _evaluate([hg.height, *hg.gradient], env)
    return h, gu, gv


@functools.lru_cache(maxsize=PATTERN_CACHE_ENTRIES)
def _pattern_gradient(pattern: Pattern) -> tuple:
    return _gradient(pattern_node(pattern), ("x", "y"))


def periodicity_jump(pattern_or_settings, samples: int = 257) -> dict:
    """How far d̃ is from periodic on B: max |d̃(b, y) - d̃(a, y)| over y ('x') and
    max |d̃(x, d) - d̃(x, c)| over x ('y'), the same for the normal derivative across the edge
    ('grad_x', 'grad_y': a crease at the seam), and 'scale' = max |d̃| on a 61 x 61 grid, so a
    caller can warn when jump / scale is large.  Uses the settings' B and parameters, or for a
    bare Pattern B = [0, 1]² and the defaults."""
    if isinstance(pattern_or_settings, HeightSettings):
        pattern = pattern_or_settings.pattern_obj()
        params = pattern_or_settings.param_values(pattern)
        lo = tuple(float(v) for v in pattern_or_settings.period_min)
        hi = tuple(float(v) for v in pattern_or_settings.period_max)
    else:
        pattern = pattern_or_settings
        params = pattern.defaults()
        lo, hi = (0.0, 0.0), (1.0, 1.0)
    d = pattern_node(pattern)
    dx, dy = _pattern_gradient(pattern)
    base = dict(a0=lo[0], a1=lo[1], b0=hi[0], b1=hi[1], **params)
    t = (np.arange(samples) + 0.5) / samples
    ys = lo[1] + (hi[1] - lo[1]) * t
    xs = lo[0] + (hi[0] - lo[0]) * t

    def ev(x, y):
        return _evaluate([d, dx, dy], dict(base, x=x, y=y))

    left, right = ev(np.full_like(ys, lo[0]), ys), ev(np.full_like(ys, hi[0]), ys)
    bottom, top = ev(xs, np.full_like(xs, lo[1])), ev(xs, np.full_like(xs, hi[1]))
    r = (np.arange(61) + 0.381966) / 61  # an odd count and offset: no aliasing with lattices
    inner = ev(*np.meshgrid(lo[0] + (hi[0] - lo[0]) * r, lo[1] + (hi[1] - lo[1]) * r))
    return {
        "x": float(np.max(np.abs(right[0] - left[0]))),
        "y": float(np.max(np.abs(top[0] - bottom[0]))),
        "grad_x": float(np.max(np.abs(right[1] - left[1]))),
        "grad_y": float(np.max(np.abs(top[2] - bottom[2]))),
        "scale": float(np.max(np.abs(inner[0]))),
    }


__all__ = [
    "Socket", "COMMON_SOCKETS", "PER_POINT_SOCKETS", "INPUT_NAMES", "HeightGraph", "height_graph",
    "uses_fade", "settings_graph",
    "pattern_node", "HeightSettings", "reduce_offset", "evaluate", "environment",
    "periodicity_jump",
]
