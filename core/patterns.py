"""The height-pattern library: d̃ on the period rectangle B as expression graphs.

Each library pattern normalises its point to X = (x - a0)/(b0 - a0), Y = (y - a1)/(b1 - a1)
(graph inputs a0, a1 = period_min, b0, b1 = period_max) and is unit-periodic in (X, Y), so it is
periodic on any B and d∘q is continuous across B's edges.  Integer counts are rounded inside the
graph (floor(k + 0.5)), so a fractional socket value cannot break periodicity.  Values lie
roughly in [-1, 1] (some in [-1, 0] or [0, 1]) so that the amplitude is the height.

Everything is built from the ops of ``expr.graph`` and stays in float32-friendly ranges: the
node-tree backends evaluate in float32 (arguments of sin/cos are kept below ~10 rad by fract,
the noise hashes exact small-integer lattice coordinates with Blender's White Noise hash,
the graph op ``hash3``).  Structures a pattern repeats (a noise octave, a scale row, a groove)
are graph Functions (``expr.graph.call``): emitted once as a node group and instanced.

A ``Pattern`` is data for the other modules: ``height`` composes it with q, f, the pole fade and
the gradient; the node emitters name groups after ``label``; the UI shows ``params``.
"""

from __future__ import annotations

import hashlib
import math
import random
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

from .expr import graph as g
from .expr.graph import Node
from .expr.ops import OPS
from .expr.parse import ExpressionError, parse_expression, parse_parameters

TAU = 2.0 * math.pi


@dataclass(frozen=True)
class Param:
    """One pattern parameter: a FLOAT group input feeding the graph variable ``name``."""

    name: str  # graph var name (an identifier), e.g. "cells"
    label: str  # socket / UI name, e.g. "Cells"
    default: float
    min: float
    max: float
    description: str
    integer: bool = False  # rounded in the graph (floor(k + 0.5)); the UI may step by 1


@dataclass(frozen=True)
class Pattern:
    """A height pattern d̃(x, y) on B."""

    id: str  # 'WAVES', 'DIMPLES', 'SCALES', 'TILES', 'SCRATCHES', 'ROUGH' or 'EXPRESSION'
    label: str  # used in node group names: "AB Height · Waves"
    description: str
    params: tuple[Param, ...]
    creases: str  # where d̃ is not C1 (edges the shading shows as sharp lines)
    build: Callable  # build(x: Node, y: Node, p: dict[str, Node]) -> Node
    expression: str | None = None
    # unit_build(X, Y, p): d̃ in the unit coordinates X = (x - a0)/(b0 - a0), Y likewise, for a
    # pattern defined that way (build is then unit_build after _unit), so height.py can hand it
    # X, Y straight from q without going through x, y
    unit_build: Callable | None = None
    # True when unit_build is exactly 1-periodic in X and in Y for any input (integer counts
    # rounded in the graph, phases through fract, lattices wrapped), so wrapping the point into
    # B first (f) is the identity on d̃ and is left out of the emitted groups
    wraps_itself: bool = False

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(f"pattern {self.id} has no parameter {name!r}")

    def defaults(self) -> dict[str, float]:
        return {p.name: p.default for p in self.params}


# -- shared helpers ------------------------------------------------------------------------

def _unit(x: Node, y: Node) -> tuple[Node, Node]:
    """(X, Y): the point of B as a fraction of the period (unit-periodic coordinates)."""
    a0, a1, b0, b1 = g.var("a0"), g.var("a1"), g.var("b0"), g.var("b1")
    return (x - a0) / (b0 - a0), (y - a1) / (b1 - a1)


def _on_B(unit_build):
    """build(x, y, p) for a pattern defined in unit coordinates."""
    def build(x, y, p):
        return unit_build(*_unit(x, y), p)

    build.__name__ = unit_build.__name__
    return build


def _round(k: Node) -> Node:
    return g.floor(k + 0.5)


def _count(k: Node, lo: float = 1.0) -> Node:
    """An integer count >= lo from a float socket (rounded in the graph: keeps periodicity)."""
    return g.maximum(_round(k), lo)


def _even(k: Node) -> Node:
    """The nearest even count >= 2 (staggered rows repeat every two rows)."""
    return 2.0 * g.maximum(_round(k * 0.5), 1.0)


def _centred(t: Node) -> Node:
    """t - round(t) in [-0.5, 0.5): position relative to the nearest integer."""
    return g.fract(t + 0.5) - 0.5


def _square(t: Node) -> Node:
    return t * t


def _mod_int(t: Node, n) -> Node:
    """Floored t mod n for integer-valued t, n (>= 0): exact in float32 for t < 2^24,
    because (t + 0.5)/n stays at least 0.5/n away from an integer."""
    return t - n * g.floor((t + 0.5) / n)


# -- WAVES ---------------------------------------------------------------------------------

def _waves(X, Y, p):
    kx, ky = _round(p["waves_x"]), _round(p["waves_y"])
    c = 1.0 + 9.0 * g.clamp(p["sharpness"])  # crest narrowing factor (1 = plain sine)

    def train(phase):
        # cos, not sin: even in x and in y, so d̃(1 − x, y) = d̃(x, y) for whole wave counts and
        # the waves join where a patch meets another whose u runs the other way (the teapot's
        # bottom meets its body so: core.seams).
        # w in [0, 1]; w / (w + c (1 - w)) keeps 0 and 1 and narrows the crests for c > 1
        # (rational shaping; the denominator is >= min(1, c) >= 1, never 0)
        w = 0.5 + 0.5 * g.cos(TAU * g.fract(phase))
        return 2.0 * (w / (w + c * (1.0 - w))) - 1.0

    cross = g.clamp(p["cross"])
    main = train(kx * X + ky * Y)
    other = train(kx * Y - ky * X)  # the perpendicular direction (-ky, kx)
    return (main + cross * other) / (1.0 + cross)


WAVES = Pattern(
    id="WAVES",
    label="Waves",
    description="Parallel cosine waves with wave vector (Waves X, Waves Y) per period: whole "
    "numbers, so the waves wrap at B's edges and join at every seam of the teapot; Sharpness narrows the crests and flattens the "
    "troughs; Cross adds the perpendicular wave train.",
    params=(
        Param("waves_x", "Waves X", 4.0, -32.0, 32.0,
              "Whole waves across B along x (rounded); the wave direction is "
              "(Waves X, Waves Y)", integer=True),
        Param("waves_y", "Waves Y", 1.0, -32.0, 32.0,
              "Whole waves across B along y (rounded)", integer=True),
        Param("sharpness", "Sharpness", 0.3, 0.0, 1.0,
              "0: plain sine; towards 1: narrow crests and flat troughs"),
        Param("cross", "Cross", 0.0, 0.0, 1.0,
              "Weight of the perpendicular wave train (-Waves Y, Waves X)"),
    ),
    creases="None: C-infinity everywhere (fract only wraps the phase, where sin is periodic).",
    build=_on_B(_waves),
    unit_build=_waves,
    wraps_itself=True,
)


# -- DIMPLES -------------------------------------------------------------------------------

def _dimples(X, Y, p):
    n = _count(p["cells"])
    du, dv = _centred(n * X), _centred(n * Y)
    r = g.clamp(p["radius"], 0.01, 0.5)
    # round dimple: -(1 - rho^2)^2 inside radius r (C1 at the rim: value and slope vanish)
    rho2 = (_square(du) + _square(dv)) / _square(r)
    round_ = -_square(g.maximum(1.0 - rho2, 0.0))
    # egg crate: product of raised cosines, -1 at the cell centre, 0 (and flat) on cell edges
    egg = -0.25 * ((1.0 + g.cos(TAU * du)) * (1.0 + g.cos(TAU * dv)))
    return g.mix(round_, egg, g.clamp(p["crate"]))


DIMPLES = Pattern(
    id="DIMPLES",
    label="Dimples",
    description="A square grid of round dimples (hammered / golf-ball look); Egg Crate blends "
    "to a smooth cosine egg-crate filling the whole cell.  Values in [-1, 0].",
    params=(
        Param("cells", "Cells", 8.0, 1.0, 128.0, "Dimples per side of B (rounded)",
              integer=True),
        Param("radius", "Radius", 0.4, 0.05, 0.5, "Dimple radius as a fraction of the cell"),
        Param("crate", "Egg Crate", 0.0, 0.0, 1.0,
              "0: round dimples; 1: cosine egg crate"),
    ),
    creases="None (C1 everywhere): the round dimple's rim is C1 but not C2 (curvature jumps "
    "there); cell edges are smooth because the dimple and its slope vanish before them.",
    build=_on_B(_dimples),
    unit_build=_dimples,
    wraps_itself=True,
)


# -- SCALES --------------------------------------------------------------------------------

_SCALE_ROW = 0.5  # row spacing in scale widths: scales look round when rows = 2 x per row


def _scale_row_body(U, V, j, R, R2, edge):
    """The cushion of the nearest scale of row j at (U, V) (0 outside it): see _scales."""
    s = g.fract(j * 0.5)  # stagger: 0 on even rows, 0.5 on odd rows (exact)
    du = _centred(U - s)  # to the nearest scale of row j (Voronoi within the row)
    dw = (V - j) * _SCALE_ROW
    up = _square(dw - _SCALE_ROW)
    t_own = edge * (R2 - _square(du) - _square(dw))  # inside the own disc (free rim)
    t_left = _square(du + 0.5) + up - R2  # outside the next row's left disc
    t_right = _square(du - 0.5) + up - R2  # ... and its right disc
    t_seam = (0.5 - g.abs_(du)) * (2.0 * R)  # the seam to the row neighbour
    t1, t2, t3, t4 = (g.maximum(t, 0.0) for t in (t_own, t_left, t_right, t_seam))
    p12, p34 = t1 * t2, t3 * t4
    return (p12 * p34) / (p12 * (t3 + t4) + p34 * (t1 + t2))  # 1/(1/t1+1/t2+1/t3+1/t4)


FUNCTION_CACHE_ENTRIES = 16  # the graph Functions the patterns call, each made once (three)


@lru_cache(maxsize=FUNCTION_CACHE_ENTRIES)
def _made(label, params, body, differentiable, names):
    """A graph Function made once (lazily: diff imports graph, patterns imports both)."""
    from .expr.diff import function

    return function(label, params, body, differentiable, names)


def _scale_row():
    # one candidate row as a function: built once as a node group, called for rows j0, j0 + 1
    return _made("Scale Row", ("U", "V", "j", "R", "R2", "edge"), _scale_row_body,
                 ("U", "V"), ("Cushion",))


def _scales(X, Y, p):
    # Discs of radius R (in scale widths) centred at (i + s_j, j) in (U, V) = (n X, m Y), with
    # s_j = 0 / 0.5 on even / odd rows and isotropic metric (dU, 0.5 dV).  Row j + 1 lies on
    # row j.  The visible part of scale S is bounded by its own rim (free edge), the rims of
    # the two scales of the next row and the seam to its row neighbour; the height is the
    # "harmonic" combination 1 / sum(1 / t_k) of the four boundary functions t_k (all > 0
    # inside, one of them 0 on each boundary): smooth inside, 0 on every edge, so d̃ is
    # continuous with crease valleys along the scale outlines.
    n, m = _count(p["per_row"]), _even(p["rows"])
    R = g.clamp(p["radius"], 0.55, 0.75)  # >= 0.5 covers the plane, <= 0.75: 2 rows suffice
    R2 = _square(R)
    edge = g.clamp(p["edge"], 0.5, 16.0)
    U, V = n * X, m * Y
    # candidate rows: row j is visible only for V in [j - R/dr, j + 1 - sqrt(R^2 - 1/4)/dr]
    # (its rim bottom .. where the next row's rims cross), a window shorter than 2 rows
    j0 = g.floor(V + g.sqrt(R2 - 0.25) / _SCALE_ROW)
    row = _scale_row()
    best = None
    for k in (0.0, 1.0):
        h = g.call(row, 0, (U, V, j0 + k, R, R2, edge))
        best = h if best is None else g.maximum(best, h)
    return best * 6.0  # peak about 1 for the default radius (measured)


SCALES = Pattern(
    id="SCALES",
    label="Scales",
    description="Overlapping rows of round fish scales, rows staggered by half a scale, each "
    "row lying on the one below (towards -y); each visible scale is a rounded cushion.  "
    "Values in [0, ~1].  Scales look round when Rows = 2 x Scales per Row (on a square B).",
    params=(
        Param("per_row", "Scales per Row", 8.0, 1.0, 128.0, "Scales across B along x (rounded)",
              integer=True),
        Param("rows", "Rows", 16.0, 2.0, 256.0,
              "Rows of scales across B along y (rounded to an even number)", integer=True),
        Param("radius", "Radius", 0.62, 0.55, 0.75,
              "Scale radius in scale widths: larger overlaps more"),
        Param("edge", "Edge Sharpness", 3.0, 0.5, 16.0,
              "How steeply a scale falls at its free edge (against its covered side)"),
    ),
    creases="Along every scale outline (C0 valleys, height 0): the free rim arc of each scale, "
    "the rims of the two scales of the next row that cover it, and the short seam between "
    "neighbours in a row (where rows' discs overlap); d̃ is continuous everywhere.",
    build=_on_B(_scales),
    unit_build=_scales,
    wraps_itself=True,
)


# -- TILES ---------------------------------------------------------------------------------

def _tiles(X, Y, p):
    n, m = _count(p["per_row"]), _even(p["rows"])
    V = m * Y
    row = g.floor(V)
    eta = V - row  # 0 at the tile's top (tucked under the row above), 1 at its free edge
    xi = g.fract(n * X + g.fract(row * 0.5))  # across the tile; odd rows shifted half a tile
    lip = g.clamp(p["lip"], 0.01, 0.5)
    kappa = g.clamp(p["curvature"])
    # slope rising towards the free edge, turning down to 0 over the lip (C1 smoothstep)
    slope = eta * (1.0 - g.smoothstep(1.0 - lip, 1.0, eta))
    across = 1.0 - kappa + kappa * (4.0 * (xi * (1.0 - xi)))  # barrel: 1 mid-tile, 1-κ at sides
    return slope * across


TILES = Pattern(
    id="TILES",
    label="Tiles",
    description="Roof tiles: staggered rows of curved (barrel) tiles, each sloping up towards "
    "its free edge (towards +y, i.e. +y is downhill) and turning down over a lip to meet the "
    "next row.  Values in [0, 1].",
    params=(
        Param("per_row", "Tiles per Row", 10.0, 1.0, 128.0, "Tiles across B along x (rounded)",
              integer=True),
        Param("rows", "Rows", 12.0, 2.0, 256.0,
              "Rows of tiles across B along y (rounded to an even number)", integer=True),
        Param("curvature", "Curvature", 0.5, 0.0, 1.0,
              "Barrel curvature across a tile (0: flat tiles)"),
        Param("lip", "Lip", 0.15, 0.02, 0.5,
              "Fraction of a row over which the free edge turns down"),
    ),
    creases="Row lines (y = row boundaries): C0 kink where the lip meets the next tile's start; "
    "tile sides (x = tile boundaries, staggered per row): V-shaped valley where two barrels "
    "meet (absent when Curvature = 0).  Continuous everywhere.",
    build=_on_B(_tiles),
    unit_build=_tiles,
    wraps_itself=True,
)


# -- SCRATCHES -----------------------------------------------------------------------------

def _primitive_directions(limit: int = 4) -> list[tuple[int, int]]:
    """Integer directions (p, q) with gcd 1, |p|, |q| <= limit, one of each +-pair."""
    out = []
    for q in range(0, limit + 1):
        for p_ in range(-limit, limit + 1):
            if (q == 0 and p_ <= 0) or math.gcd(p_, q) != 1:
                continue
            out.append((p_, q))
    return out


def _bezout(p_: int, q: int) -> tuple[int, int]:
    """A pair (a, b) with q a - p b = 1 (exists since gcd(p, q) = 1; |p|, |q| are small)."""
    r = abs(p_) + abs(q) + 1
    for a in range(-r, r + 1):
        for b in range(-r, r + 1):
            if q * a - p_ * b == 1:
                return a, b
    raise ValueError(f"direction ({p_}, {q}) is not primitive")


def _scratch_table(seed: int, count: int) -> list[dict]:
    """Build-time random scratches: direction, offset, start, length, width, depth factors."""
    rng = random.Random(seed)  # random() is stable across Python versions
    dirs = _primitive_directions()
    out = []
    for _ in range(count):
        p_, q = dirs[int(rng.random() * len(dirs)) % len(dirs)]
        out.append(dict(p=p_, q=q, offset=rng.random(), start=rng.random(),
                        length=0.5 + rng.random(), width=0.6 + 0.8 * rng.random(),
                        depth=0.5 + 0.5 * rng.random()))
    return out


def _scratch_body(X, Y, rho_scale, inv_len, p, q, pn, qn, beta, offset, start, len_scale,
                  depth):
    """One groove (see _make_scratches_build): its depth profile at (X, Y)."""
    phi = q * X - p * Y - offset
    k = _round(phi)
    d = phi - k
    rho2 = _square(d) * rho_scale
    profile = _square(g.maximum(1.0 - rho2, 0.0))
    tau = g.fract(pn * X + qn * Y - beta * k + start)
    # scratch length: length x factor in B units, as a fraction of the line's sqrt(N), at
    # most the whole closed line (so the taper is 0 again where tau wraps)
    t = g.minimum(tau * g.maximum(inv_len * len_scale, 1.0), 1.0)
    taper = _square(4.0 * (t * (1.0 - t)))
    return depth * (taper * profile)


def _scratch():
    # one groove as a function: built once as a node group, called once per scratch
    return _made("Scratch", ("X", "Y", "rho_scale", "inv_len", "p", "q", "pn", "qn", "beta",
                             "offset", "start", "len_scale", "depth"),
                 _scratch_body, ("X", "Y"), ("Groove",))


def _make_scratches_build(seed: int, count: int):
    table = _scratch_table(seed, count)

    def build(X, Y, p):
        # Scratch i lies on the closed line q X - p Y = c (mod 1) of the unit torus (direction
        # (p, q) integer, so it wraps at B's edges).  phi = qX - pY - c; the nearest lift of the
        # line is k = round(phi), at distance |phi - k| / sqrt(N), N = p^2 + q^2.  The position
        # along the closed line is tau = fract((pX + qY)/N - k beta + start), beta = (pa+qb)/N
        # with q a - p b = 1 (Bezout): translating by -k (a, b) moves the point to the k = 0
        # lift, so tau is the same for every lift, i.e. periodic.  The scratch covers
        # tau in [0, len) with a C1 taper; its cross profile is -(1 - (dist/width)^2)^2.
        width = g.clamp(p["width"], 1e-4, 0.02)  # <= 0.5/(1.4 sqrt(32)): profile ends < 1/2
        inv_w2 = 1.0 / _square(width)
        inv_len = 1.0 / g.maximum(p["length"], 1e-3)
        scratch = _scratch()
        total = None
        for s in table:
            p_, q = s["p"], s["q"]
            N = p_ * p_ + q * q
            a, b = _bezout(p_, q)
            beta = (p_ * a + q * b) / N
            args = (X, Y, inv_w2 * (1.0 / (N * s["width"] ** 2)), inv_len, float(p_), float(q),
                    p_ / N, q / N, beta, s["offset"], s["start"], math.sqrt(N) / s["length"],
                    -s["depth"])
            h = g.call(scratch, 0, args)
            total = h if total is None else total + h
        return total

    return build


def make_scratches(seed: int = 7, count: int = 8) -> Pattern:
    """The SCRATCHES pattern for a build-time ``seed`` and ``count`` (baked into constants: a
    different seed or count is a different graph, hence a different node group)."""
    seed, count = int(seed), int(count)
    if not 1 <= count <= 64:
        raise ValueError(f"scratch count must be 1..64, got {count}")
    default = seed == 7 and count == 8
    unit_build = _make_scratches_build(seed, count)
    return Pattern(
        id="SCRATCHES",
        label="Scratches" if default else f"Scratches {seed}-{count}",
        description=f"{count} thin straight grooves at pseudo-random offsets, lengths and "
        f"angles (build-time seed {seed}); each runs along an integer direction so it wraps at "
        "B's edges.  Values in [-1, 0] (crossings add).",
        params=(
            Param("width", "Width", 0.006, 0.0005, 0.02,
                  "Groove half-width as a fraction of B (each groove varies around it)"),
            Param("length", "Length", 0.6, 0.05, 4.0,
                  "Typical groove length as a fraction of B's width (longer ones wrap)"),
        ),
        creases="None (C1): each groove's cross profile and end taper are C1 (curvature jumps "
        "at the groove's edges and ends).",
        build=_on_B(unit_build),
        unit_build=unit_build,
        # periodic by construction, but the grooves are thin: a point wrapped into one period
        # first keeps phi = qX - pY - c small, so float32 keeps the bits the steep profile needs
        # (unwrapped, the baked gradient missed the tests' 1e-4 by 1.2x at L = (3, 1; -1, 2))
        wraps_itself=False,
    )


SCRATCHES = make_scratches()


# -- ROUGH ---------------------------------------------------------------------------------

MAX_OCTAVES = 6
_SALT_STRIDE = 289.0  # hash z of octave i is seed + 289 i: distinct for seeds 0..288


def _perlin(X: Node, Y: Node, n: Node, salt: Node, gradient: bool = False):
    """Periodic 2D gradient noise with period n cells (quintic fade: C2), values ~[-1, 1];
    with ``gradient``, (value, d/dX, d/dY).

    Corner gradients are unit vectors at angle 2π·hash3(i, j, salt) of the wrapped integer
    lattice corner (i, j): Blender's White Noise hash, so one node per corner instead of a
    hash built from math nodes.  Lattice indices stay exact small integers in float32.

    The derivatives are written out (the product rule through the two lerps and the fade):
    about 33 nodes, against 52 from the mechanical reverse sweep, which does not see that
    d n_ij / d fx is the corner's gradient component.  tests/core/test_patterns.py checks them
    against finite differences like every pattern's."""
    P, Q = X * n, Y * n
    ci, cj = g.floor(P), g.floor(Q)
    fx, fy = P - ci, Q - cj
    i0, j0 = _mod_int(ci, n), _mod_int(cj, n)  # lattice indices wrapped by the period

    def next_index(k):  # (k + 1) mod n for an integer 0 <= k < n: 0 after the last cell
        return (k + 1.0) * g.less_than(k + 1.5, n)

    i1, j1 = next_index(i0), next_index(j0)

    def corner(i, j, ox, oy):
        ang = g.hash3(i, j, salt) * TAU
        gx, gy = g.cos(ang), g.sin(ang)
        return gx * (fx - ox) + gy * (fy - oy), gx, gy

    n00, g00x, g00y = corner(i0, j0, 0.0, 0.0)
    n10, g10x, g10y = corner(i1, j0, 1.0, 0.0)
    n01, g01x, g01y = corner(i0, j1, 0.0, 1.0)
    n11, g11x, g11y = corner(i1, j1, 1.0, 1.0)

    def fade(t):  # Perlin's quintic 6t^5 - 15t^4 + 10t^3 (C2)
        return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)

    def fade_slope(t):  # its derivative 30 t^2 (t - 1)^2
        return 30.0 * _square(t * (t - 1.0))

    def lerp(a, b, t):
        return a + t * (b - a)

    sx, sy = fade(fx), fade(fy)
    a = lerp(n00, n10, sx)
    b = lerp(n01, n11, sx)
    value = 1.4 * lerp(a, b, sy)  # 2D gradient noise peaks near +-0.7
    if not gradient:
        return value
    with g.stage("gradient"):
        dsx, dsy = fade_slope(fx), fade_slope(fy)
        ax = lerp(g00x, g10x, sx) + dsx * (n10 - n00)
        bx = lerp(g01x, g11x, sx) + dsx * (n11 - n01)
        ay = lerp(g00y, g10y, sx)
        by = lerp(g01y, g11y, sx)
        scale = 1.4 * n  # d fx / d X = n (floor is piecewise constant)
        return value, scale * lerp(ax, bx, sy), scale * (lerp(ay, by, sy) + dsy * (b - a))


@lru_cache(maxsize=1)
def _octave():
    # one octave as a function: emitted once as its own node group (value and exact gradient
    # in X, Y) and instanced per octave, instead of six inlined copies
    params = ("X", "Y", "n", "salt")
    outputs = _perlin(*(g.var(p) for p in params), gradient=True)
    return g.define_function("Rough Octave", params, outputs, ("Noise", "dNoise/dX", "dNoise/dY"),
                             {(0, 0): 1, (0, 1): 2})


def _rough(X, Y, p):
    octave = _octave()
    n0 = g.minimum(_count(p["cells"]), 64.0)  # octave 5 then has 2048 cells: fine in float32
    seed = g.clamp(_round(p["seed"]), 0.0, 288.0)
    octaves = p["octaves"]
    rough = g.clamp(p["roughness"])
    total, norm = None, None
    for i in range(MAX_OCTAVES):
        w = g.clamp(octaves - float(i), 0.0, 1.0) * g.power(rough, float(i))
        noise = g.call(octave, 0, (X, Y, n0 * float(2 ** i), seed + _SALT_STRIDE * i))
        term = w * noise
        total = term if total is None else total + term
        norm = w if norm is None else norm + w
    return 1.5 * (total / norm)  # averaging octaves narrows the range: back to about [-1, 1]


ROUGH = Pattern(
    id="ROUGH",
    label="Rough",
    description="Fractal periodic gradient noise (Perlin-style, quintic fade) with up to "
    f"{MAX_OCTAVES} octaves, each twice as fine; the lattice gradients come from Blender's "
    "White Noise hash of the wrapped integer lattice corners.  Values roughly in [-1, 1].",
    params=(
        Param("cells", "Cells", 6.0, 1.0, 64.0,
              "Noise cells per side of B for the first octave (rounded)", integer=True),
        Param("octaves", "Octaves", 4.0, 1.0, float(MAX_OCTAVES),
              "Number of octaves (fractional values fade the last one in)"),
        Param("roughness", "Roughness", 0.5, 0.0, 1.0,
              "Amplitude ratio from one octave to the next"),
        Param("seed", "Seed", 0.0, 0.0, 288.0, "Random seed (rounded; 289 distinct)",
              integer=True),
    ),
    creases="None: C2 everywhere (quintic fade); lattice lines are where floor switches, "
    "but value and first two derivatives agree there.",
    build=_on_B(_rough),
    unit_build=_rough,
)


LIBRARY: dict[str, Pattern] = {p.id: p for p in (WAVES, DIMPLES, SCALES, TILES, SCRATCHES, ROUGH)}


# -- user expressions ----------------------------------------------------------------------

def _expression_creases(node: Node) -> str:
    creases = (OPS[n.op].crease for n in g.topological([node]) if n.op in OPS)
    ops = sorted({c for c in creases if c is not None})
    if not ops:
        return "None from the expression itself (built from smooth operations only)."
    return ("Wherever an argument of these non-smooth operations switches branch: "
            + ", ".join(ops) + " (clamp, smoothstep, mod and // are built from min/max/floor).")


# identifier-like socket names of height.COMMON_SOCKETS: an expression parameter's socket
# (named after the parameter) must not take them (height.py checks this list is complete)
_RESERVED_LABELS = frozenset({"UV", "Amplitude"})


@lru_cache(maxsize=256)
def _expression_pattern(text: str, params: tuple) -> Pattern:
    names = [n for n, _ in params]
    node = parse_expression(text, names)
    digest = hashlib.sha1((g.structural_key([node]) + "|" + ",".join(names)).encode())
    label = f"Expression {digest.hexdigest()[:6]}"
    plist = []
    for name, value in params:
        lo, hi = min(-1e6, value), max(1e6, value)
        plist.append(Param("p_" + name, name, float(value), lo, hi,
                           f"Expression parameter '{name}'"))
    var_names = {name: "p_" + name for name in names}

    def build(x, y, p):
        mapping = {"x": x, "y": y}
        mapping.update({name: p[v] for name, v in var_names.items()})
        return g.substitute(node, mapping)

    return Pattern(
        id="EXPRESSION",
        label=label,
        description=f"User expression d(x, y) = {text.strip()}  (x, y in B; periodic only if "
        "the expression is: see periodicity_jump)",
        params=tuple(plist),
        creases=_expression_creases(node),
        build=build,
        expression=text,
    )


def expression_pattern(text: str, params: dict[str, float] | None = None) -> Pattern:
    """A Pattern for the user expression ``text`` in x, y (coordinates in B) and the named
    parameters ``params`` (name -> default value; graph var names get the prefix "p_" so they
    never clash with the height graph's inputs).  Raises ExpressionError for a bad expression.

    Unlike the library, the expression is used as written: it is periodic on B only if the
    user wrote it so (``height.periodicity_jump`` measures the jump at B's edges).
    """
    params = dict(params or {})
    for name in params:
        if name in _RESERVED_LABELS:
            raise ExpressionError(f"parameter name '{name}' is taken by an input of the height "
                                  "node group; choose another name")
    for name, value in params.items():
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(
            value
        ):
            raise ExpressionError(f"parameter '{name}' must be a finite number, got {value!r}")
    return _expression_pattern(text, tuple((str(k), float(v)) for k, v in params.items()))


def get_pattern(id: str, expression: str | None = None,
                expression_params: dict[str, float] | str | None = None) -> Pattern:
    """The Pattern for ``id``: a LIBRARY key or 'EXPRESSION' (then ``expression`` is the text and
    ``expression_params`` a dict or a parameter string "k=3, a=0.5")."""
    if id == "EXPRESSION":
        if not expression or not str(expression).strip():
            raise ExpressionError("the expression is empty")
        if isinstance(expression_params, str):
            expression_params = parse_parameters(expression_params)
        return expression_pattern(expression, expression_params)
    try:
        return LIBRARY[id]
    except KeyError:
        raise ValueError(
            f"unknown pattern {id!r}; choose one of {', '.join(LIBRARY)} or EXPRESSION"
        ) from None


__all__ = [
    "Param", "Pattern", "LIBRARY", "expression_pattern", "get_pattern", "make_scratches",
    "WAVES", "DIMPLES", "SCALES", "TILES", "SCRATCHES", "ROUGH", "MAX_OCTAVES",
]
