"""Per-patch resolutions of the displaced twin, from the camera (pure numpy, no bpy).

Two plans share this module.  ``plan(measure=True, verify_triangles=N)``, the product's
(``bump.twin_plan``), plans to the tolerance: per cell and aspect ratio, the fewest triangles
whose *estimated* largest error is AIM times the tolerance.  The estimate is per triangle edge
(linear interpolation errs most at an edge's midpoint) and adds three terms: the undisplaced
surface's screen second derivatives at samples (``screen_hessians``, exact, as vectors); the
pattern's second differences measured at that edge's own step in that cell
(``pattern_second_differences``: a smooth crest costs its curvature, a crease its gradient
jump over the step, detail finer than the step its range) foreshortened by the cell's
|D pi T n|; and the displacement's first-order terms, bounded as below.  The a-priori plan's
rates are taken where they are cheaper (they meet the tolerance by a bound), and so is leaving
the pattern to the shading.  Cells off screen or facing away get the same estimate at
``offscreen_scale`` times the tolerance with the distance-based pixel size.  ``verify`` then
measures the twin's own triangles against the exact p + h n on screen (a fixed, seeded,
stratified sample) and refines once the cells over the tolerance; the plan carries what was
measured (``Plan.measured``).  docs/adaptive.md has the calibration and the figures.  The rest
of this docstring is the a-priori plan (``measure=False``):

Each patch is planned as SPLIT x SPLIT cells, each with its own rates along u and v (a patch's
part at a silhouette needs more than its part facing the camera); cells meet crack-free
(``core.adaptive_topology``), within a patch and across the teapot's 52 shared edges.

The twin is p^ = p + h n sampled at its vertices and interpolated linearly over its triangles.
For a triangle of parameter widths (du, dv) (the widest extent of its three vertices) the
linear interpolant of the screen position X(u, v) = pi(T p^(u, v)) is off by at most

    E = 1/8 (A_uu du^2 + 2 A_uv du dv + A_vv dv^2),   A_ab >= max |X_ab| over the triangle

(the interpolation error is -1/2 sum_i lambda_i D^2X[x_i - x, x_i - x]; the lambda-weighted
variance of u over three points within a width du is at most du^2 / 4).  With interior rates
(n_u, n_v) every interior triangle has du = 1/n_u, dv = 1/n_v, and so has every transition-strip
triangle of ``core.adaptive_topology`` (its edge rates are never below the interior rate), so
E(1/n_u, 1/n_v) <= tolerance is the plan's guarantee.

The A_ab are bounded per cell from
* the patch's own derivatives, sampled on an S x S grid per cell (they are polynomials of low degree,
  so a grid's maximum with a margin is their maximum);
* the pattern's, which may be far finer than the grid: |d~|, |grad d~| and |hess d~| over B are
  measured once per pattern and settings (``pattern_bounds``, per component) and composed with
  L, the pole fade and the amplitude: |h_uu| <= |A| sum |l_ui l_uj| max |hess_ij d~| and so on,
  l_u, l_v the columns of L;
* the displaced surface: p^_a = p_a + h_a n + h n_a and p^_ab - h_ab n = p_ab + h_a n_b + h_b n_a
  + h n_ab, each term bounded by its sampled norm (``displaced_derivative_bounds``; n_ab is not
  n_a n_b: on the teapot's rim, spout tip and foot it is up to 30 times larger);
* the projection: |X_ab| <= |D pi| |T| |p^_ab - h_ab n| + |D pi T n| |h_ab| + |D^2 pi| |T|^2 |p^_a| |p^_b|
  (the displacement along n is foreshortened by |D pi T n|: to nothing where the surface faces
  the camera, not at all at a silhouette), with the perspective |D pi| = f/z sqrt(1 + r^2), |D^2 pi| <= 2 f/z^2 sqrt(1 + r^2), r = |(x, y)|/z.

A pattern whose whole screen-space height is under the tolerance is not resolved (its
interpolation error is at most its range, max h - min h, foreshortened along n, plus max |h|
times n's turn across a triangle; the shading shows it): the plan takes the cheaper of "resolve
it" and "leave it to the shading" that meets the tolerance.

Each cell's quads are split along the diagonal the pattern bends least along (``diagonals``:
of the two diagonals of a cell, the one with the smaller max |h''| along it, from the
pattern's own Hessian samples).  The bound above holds for either diagonal; the choice only lowers the error that is
actually there (for Waves across the diagonal, the interpolation error along +u+v is four times
that along the crests).

Cells with no sample in the frame (with a margin of the samples' own spacing) or facing away
(even with the displaced normal tilted as far as it can be: ``displaced_tilt``; a height beyond
the curvature radius folds the surface over, and it may then face any way) are planned for
``offscreen_scale`` times the tolerance, with a distance-based pixel size (f / distance, as
Cycles dices off-screen geometry), never below the minimum rate: they still cast shadows and
show in reflections.  Rates above ``max_rate`` are clamped (reported in
``saturated``).  The total is capped before anything is built (``PlanTooLarge``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from . import adaptive_topology, height, mesh_topology, teapot

# Each patch is planned as SPLIT x SPLIT cells, each with its own rates (so a patch's part at a
# silhouette can be finer than its part facing the camera).
SPLIT = 4
# Samples per cell edge for the patch's own derivatives (bicubic: degree <= 3 per axis).
SAMPLES = 5
# Margin on the sampled maxima (SAMPLES^2 points per cell; the projection's factors and the
# patch's derivatives vary smoothly across a cell).  With 1.1 (and PATTERN_MARGIN 1.05) the
# measured screen error stays within 0.71 of the tolerance on tests/core/test_planner.py's
# cameras (max 1.42 px at 2 px, inside the pot's bounding box).
SAMPLE_MARGIN = 1.1
# Points per cell edge for the cell's largest curvature (edges included: creases peak there).
CURVATURE_SAMPLES = 9
# Finite-difference step (parameter units) for the normal's derivatives n_u, n_v.
NORMAL_STEP = 1e-4
# Pattern statistics: samples per side of B, and the margin on their maxima.  The Hessian is
# the forward difference of the analytic gradient over one grid step (so a crease counts as
# its gradient jump over that step: conservative for any coarser mesh).
PATTERN_GRID = 256
PATTERN_MARGIN = 1.05
OFFSCREEN_SCALE = 4.0  # like Cycles' offscreen_dicing_scale default
# The pattern's Hessian samples kept for choosing diagonals: every DIAGONAL_STRIDE-th of the
# PATTERN_GRID^2 (64 x 64 of them; the choice needs the pattern's directions, not its peaks).
DIAGONAL_STRIDE = 4
# A cell takes diagonal -1 only when it bends this much less along it (else Blender's default).
DIAGONAL_GAIN = 0.9
MAX_RATE = 512  # = mesh.build.MAX_RESOLUTION
# Triangles of the built twin measured on screen by ``verify`` (as many from each visible cell):
# 2,048 triangles at 4 points each.
VERIFY_TRIANGLES = 2048
MAX_TRIANGLES = 8_000_000  # default cap on the whole twin (about 0.5 GiB in Blender)
FRONT_MARGIN = 0.25  # radians added to the displaced normal's tilt bound (the samples' spacing)


class PlanTooLarge(ValueError):
    """The plan needs more triangles than allowed; raised before anything is allocated."""


@dataclass(frozen=True)
class Camera:
    """A camera at the render size: world_to_camera (4 x 4, the camera looking down -Z, +Y up
    as in Blender), the frame in pixels, and the projection: 'PERSP' with the focal length in
    pixels, or 'ORTHO' with pixels per world unit.  (cx, cy) is the frame's centre in pixels
    relative to the optical axis (lens shift)."""

    world_to_camera: np.ndarray
    width: int
    height: int
    kind: str = "PERSP"
    focal_px: float = 1000.0
    ortho_px_per_unit: float = 100.0
    shift_px: tuple = (0.0, 0.0)
    clip_start: float = 0.1

    def project(self, world_points: np.ndarray):
        """(pixel x, pixel y, depth) of world points; depth > 0 in front of the camera."""
        c = np.asarray(world_points, dtype=np.float64) @ self.world_to_camera[:3, :3].T + self.world_to_camera[:3, 3]
        depth = -c[..., 2]
        if self.kind == "ORTHO":
            s = self.ortho_px_per_unit
            x, y = s * c[..., 0], s * c[..., 1]
        else:
            safe = np.where(depth > 1e-12, depth, 1e-12)
            x, y = self.focal_px * c[..., 0] / safe, self.focal_px * c[..., 1] / safe
        return x - self.shift_px[0] + self.width / 2, y - self.shift_px[1] + self.height / 2, depth

    def position(self) -> np.ndarray:
        return np.linalg.inv(self.world_to_camera)[:3, 3]

    def view_direction(self) -> np.ndarray:
        """Unit direction the camera looks along, world space."""
        d = np.linalg.inv(self.world_to_camera)[:3, :3] @ np.array([0.0, 0.0, -1.0])
        return d / np.linalg.norm(d)


@dataclass
class Plan:
    """Rates per cell (``split`` x ``split`` cells per patch, see ``cells``; patches in the
    order of ``patches``) and what they promise.  A cell's rate n is n segments across the
    cell, n split segments per patch edge at that density."""

    patches: tuple  # teapot patch ids
    split: int
    rates: np.ndarray  # (C, 2) interior (n_u, n_v) per cell
    edge_rates: np.ndarray  # (C, 4) per adaptive_topology.EDGES
    visible: np.ndarray  # (C,) bool: planned at the full tolerance
    bound_px: np.ndarray  # (C,) the error bound of the chosen rates (pixels; off-screen: scaled)
    saturated: np.ndarray  # (C,) bool: clamped at max_rate (the bound may exceed the tolerance)
    tolerance_px: float
    offscreen_scale: float
    triangles: int
    vertices: int  # before the cells of a patch are welded: an upper bound (for the memory check)
    faces: int
    collapsed: tuple = field(default=())
    diagonals: np.ndarray | None = None  # (C,) +1 / -1 per cell (adaptive_topology); None: all +1
    # The finished twin's screen error as verified (``verify``): {'p99_px', 'max_px', 'samples',
    # 'refined_cells'}; None where it was not measured.
    measured: dict | None = None
    patch_set: object = None  # the patches' ``patch_set.PatchSet`` (None: the teapot's)

    def patch_rates(self) -> np.ndarray:
        """(K, 2) segments per patch edge at each patch's densest cell (cell rate x split)."""
        r = self.rates.reshape(len(self.patches), -1, 2).max(axis=1)
        return r * self.split

    def summary(self) -> dict:
        """Rates in segments per patch edge (cell rate x split), over all cells."""
        r = self.rates * self.split
        return {"min": int(r.min()), "median": float(np.median(r)), "max": int(r.max()),
                "triangles": int(self.triangles), "visible_cells": int(self.visible.sum()),
                "cells": int(len(self.rates)), "saturated_cells": int(self.saturated.sum()),
                "tolerance_px": float(self.tolerance_px), **measured_summary(self.measured)}

    def same_mesh(self, other: "Plan") -> bool:
        """Whether ``other`` gives the very same twin mesh: the same patches, cells, rates, edge
        rates and cuts (its bounds and visibility may differ: they only describe the plan)."""
        def cuts(plan):
            return np.ones(len(plan.rates), dtype=np.int64) if plan.diagonals is None else np.asarray(plan.diagonals)

        return (tuple(self.patches) == tuple(other.patches) and self.split == other.split
                and _set(self.patch_set) is _set(other.patch_set)
                and np.array_equal(self.rates, other.rates) and np.array_equal(self.edge_rates, other.edge_rates)
                and np.array_equal(cuts(self), cuts(other)))

    def topology(self, quads: bool = False):
        """The twin's ``adaptive_topology.AdaptiveTopology`` for this plan (``quads=True``: quads
        kept, as Blender would triangulate them, for comparisons: the twin itself is all
        triangles)."""
        cell_patch, origin, scale = cells(self.patches, self.split)
        return adaptive_topology.build(self.rates, self.edge_rates, self.collapsed, cell_patch, origin,
                                       np.full(len(cell_patch), scale), diagonals=self.diagonals, quads=quads)

    def to_dict(self) -> dict:
        """Plain lists and numbers (for a custom property or JSON); the rates and edge rates as
        flat lists, row after row (a nested list per cell is about half the JSON time of a
        large plan; ``from_dict`` reads either form)."""
        return {"patches": [int(k) for k in self.patches], "split": int(self.split),
                "rates": self.rates.reshape(-1).tolist(), "edge_rates": self.edge_rates.reshape(-1).tolist(),
                "visible": [bool(x) for x in self.visible],
                "bound_px": [float(x) for x in self.bound_px], "saturated": [bool(x) for x in self.saturated],
                "tolerance_px": float(self.tolerance_px), "offscreen_scale": float(self.offscreen_scale),
                "triangles": int(self.triangles), "vertices": int(self.vertices), "faces": int(self.faces),
                "diagonals": None if self.diagonals is None else [int(x) for x in self.diagonals],
                "measured": None if self.measured is None else dict(self.measured)}

    @classmethod
    def from_dict(cls, d: dict, patch_set=None) -> "Plan":
        """The plan ``to_dict`` wrote, for the patches of ``patch_set`` (the teapot's by
        default).  Its counts are recounted from the rates, so that they always describe the
        twin these rates build, whatever counts were stored with them."""
        patches = tuple(int(k) for k in d["patches"])
        split = int(d["split"])
        rates = np.array(d["rates"], dtype=np.int64).reshape(-1, 2)
        edge_rates = np.array(d["edge_rates"], dtype=np.int64).reshape(-1, 4)
        collapsed = cell_collapsed(patches, split, patch_set)
        vertices, faces, triangles = adaptive_topology.counts(rates, edge_rates, collapsed)
        return cls(patches=patches, split=split, rates=rates, edge_rates=edge_rates,
                   visible=np.array(d["visible"], dtype=bool), bound_px=np.array(d["bound_px"], dtype=np.float64),
                   saturated=np.array(d["saturated"], dtype=bool), tolerance_px=float(d["tolerance_px"]),
                   offscreen_scale=float(d["offscreen_scale"]), triangles=triangles, vertices=vertices, faces=faces,
                   collapsed=collapsed, patch_set=patch_set,
                   diagonals=None if d.get("diagonals") is None else np.array(d["diagonals"], dtype=np.int64),
                   measured=d.get("measured") if isinstance(d.get("measured"), dict) else None)


def measured_summary(measured: dict | None) -> dict:
    """The verified screen error as the panel and ``metrics.json``'s ``plan`` report it:
    'p99_px', 'max_px' (None where not measured) and 'samples' (0)."""
    m = measured or {}
    return {"p99_px": m.get("p99_px"), "max_px": m.get("max_px"), "samples": int(m.get("samples", 0)),
            "refined_cells": int(m.get("refined_cells", 0))}


_set = teapot.patch_set_or_teapot  # the plan's patches, the teapot's for None


def collapsed_of(patches, patch_set=None) -> tuple:
    edges = _set(patch_set).collapsed_edges()
    return tuple(mesh_topology.single_edge(edges[int(k)]) for k in patches)


def shared_edges_of(patches, patch_set=None) -> list:
    """The patch set's (the teapot's by default) shared edges among ``patches``, as positions in
    that list."""
    where = {int(k): i for i, k in enumerate(patches)}
    return [(where[ka], ea, where[kb], eb, rev) for ka, ea, kb, eb, rev in _set(patch_set).shared_edges()
            if ka in where and kb in where]


# -- the pattern's own bounds -----------------------------------------------------------------

def _pattern_key(settings: height.HeightSettings):
    pattern = settings.pattern_obj()
    return (pattern, tuple(sorted(settings.param_values(pattern).items())),
            tuple(float(x) for x in settings.period_min), tuple(float(x) for x in settings.period_max))


@functools.lru_cache(maxsize=32)
def _pattern_bounds(key) -> dict:
    pattern, params, lo, hi = key
    unit = height.HeightSettings(pattern=pattern, amplitude=1.0, matrix=(1.0, 0.0, 0.0, 1.0), offset=(0.0, 0.0),
                                 period_min=lo, period_max=hi, pole_fade=0.0, params=dict(params))
    n = PATTERN_GRID
    wx, wy = hi[0] - lo[0], hi[1] - lo[1]
    # An irrational offset keeps the grid off the patterns' own lattices.
    t = (np.arange(n) + 0.381966) / n
    x, y = np.meshgrid(lo[0] + wx * t, lo[1] + wy * t)
    step_x, step_y = wx / n, wy / n
    uv = np.stack([np.concatenate([x, x + step_x, x]), np.concatenate([y, y, y + step_y])], axis=-1)
    d, gx, gy = height.evaluate(unit, uv)  # with L = I, t = 0: d~ and its gradient in B
    d0 = np.split(d, 3)[0]
    gx0, gxx, gxy = np.split(gx, 3)
    gy0, gyx, gyy = np.split(gy, 3)
    hxx, hyy = (gxx - gx0) / step_x, (gyy - gy0) / step_y
    hxy = 0.5 * ((gxy - gx0) / step_y + (gyx - gy0) / step_x)

    def peak(a):
        a = np.abs(a[np.isfinite(a)])
        return PATTERN_MARGIN * float(a.max()) if a.size else 0.0

    lo, hi = float(np.nanmin(d0)), float(np.nanmax(d0))
    k = DIAGONAL_STRIDE
    hessian = np.stack([a[::k, ::k].ravel() for a in (hxx, hxy, hyy)])
    hessian = hessian[:, np.isfinite(hessian).all(axis=0)]
    hessian.setflags(write=False)
    return {"d": peak(d0), "x": peak(gx0), "y": peak(gy0), "xx": peak(hxx), "xy": peak(hxy), "yy": peak(hyy),
            "lo": lo, "hi": hi, "hessian": hessian}


def pattern_bounds(settings: height.HeightSettings) -> dict:
    """Maxima over B of |d~| ('d'), of each gradient component ('x', 'y') and of each Hessian
    entry ('xx', 'xy', 'yy'), with the settings' parameters (cached per pattern and B); and
    'lo', 'hi', the sampled min and max of d~ (no margin); 'hessian', (3, S) samples of
    (d~_xx, d~_xy, d~_yy) for ``diagonals``."""
    settings.validate()
    return _pattern_bounds(_pattern_key(settings))


def height_bounds(settings: height.HeightSettings, size: float = 1.0) -> dict:
    """Bounds on h = amplitude d~(f(L (u, v) + t)) and its derivatives in (u, v) (without the
    pole fade), in units of the size-1 teapot: keys 'h', 'u', 'v', 'uu', 'uv', 'vv'.
    The chain rule with L's entries: h_uu = l_u^T hess l_u <= sum |l_ui l_uj| max |hess_ij|."""
    b = pattern_bounds(settings)
    amp = abs(float(settings.amplitude)) / float(size)
    m00, m01, m10, m11 = (abs(float(x)) for x in settings.matrix)  # row-major L
    lu, lv = (m00, m10), (m01, m11)  # columns: ds/du, ds/dv

    def second(a, c):
        return a[0] * c[0] * b["xx"] + (a[0] * c[1] + a[1] * c[0]) * b["xy"] + a[1] * c[1] * b["yy"]

    return {"h": amp * b["d"], "u": amp * (lu[0] * b["x"] + lu[1] * b["y"]),
            "v": amp * (lv[0] * b["x"] + lv[1] * b["y"]), "uu": amp * second(lu, lu),
            "uv": amp * second(lu, lv), "vv": amp * second(lv, lv)}


def faded_height_bounds(settings: height.HeightSettings, pole_axes, size: float = 1.0) -> dict:
    """``height_bounds`` with the pole fade, per entry of ``pole_axes`` (``teapot.pole_axis``
    of a patch): h = w d with w the fade (a smoothstep of width ``pole_fade`` along the axis:
    |w'| <= 1.5 / fade, |w''| <= 6 / fade^2, 0 <= w <= 1), bounded by the product rule.  Keys as
    height_bounds', each an array over the axes ('h' a float)."""
    hb = height_bounds(settings, size)
    amp_d = abs(float(settings.amplitude)) / float(size) * pattern_bounds(settings)["d"]
    fade = float(settings.pole_fade)
    axes = np.asarray(pole_axes, dtype=np.float64).reshape(-1, 3)[:, :2]
    w1, w2 = (1.5 / fade, 6.0 / fade ** 2) if fade > 0 else (0.0, 0.0)
    wu, wv = np.abs(axes[:, 0]) * w1, np.abs(axes[:, 1]) * w1
    wuu, wuv, wvv = axes[:, 0] ** 2 * w2, np.abs(axes[:, 0] * axes[:, 1]) * w2, axes[:, 1] ** 2 * w2
    return {"h": hb["h"], "u": hb["u"] + amp_d * wu, "v": hb["v"] + amp_d * wv,
            "uu": hb["uu"] + 2 * hb["u"] * wu + amp_d * wuu,
            "uv": hb["uv"] + hb["u"] * wv + hb["v"] * wu + amp_d * wuv,
            "vv": hb["vv"] + 2 * hb["v"] * wv + amp_d * wvv}


def diagonals(settings: height.HeightSettings, rates) -> np.ndarray:
    """Per cell +1 or -1: the diagonal (see ``adaptive_topology``) a cell of interior ``rates``
    (C, 2) should split its quads along.  Along a cell diagonal (1/n_u, +-1/n_v) the pattern
    bends by h'' = (h_uu + 2 (+-r) h_uv + r^2 h_vv) / n_u^2, r = n_u / n_v, with h's Hessian in
    (u, v) = L^T (Hessian of d~) L; -1 where its max over the pattern's samples is clearly the
    smaller (``DIAGONAL_GAIN``)."""
    rates = np.asarray(rates, dtype=np.float64).reshape(-1, 2)
    hxx, hxy, hyy = pattern_bounds(settings)["hessian"]
    m00, m01, m10, m11 = (float(x) for x in settings.matrix)  # row-major L: l_u = (m00, m10), l_v = (m01, m11)
    huu = m00 * m00 * hxx + 2 * m00 * m10 * hxy + m10 * m10 * hyy
    huv = m00 * m01 * hxx + (m00 * m11 + m10 * m01) * hxy + m10 * m11 * hyy
    hvv = m01 * m01 * hxx + 2 * m01 * m11 * hxy + m11 * m11 * hyy
    out = np.ones(len(rates), dtype=np.int64)
    if not len(hxx):
        return out
    ratio = rates[:, 0] / rates[:, 1]
    for r in np.unique(ratio):
        plus = np.abs(huu + 2 * r * huv + r * r * hvv).max()
        minus = np.abs(huu - 2 * r * huv + r * r * hvv).max()
        if minus < DIAGONAL_GAIN * plus:
            out[ratio == r] = -1
    return out


# -- samples of the patches --------------------------------------------------------------------

def cells(patches, split: int):
    """(cell_patch (C,), origin (C, 2), scale) of every patch cut into split x split cells:
    cell c = k split^2 + j split + i covers u in [i, i+1]/split, v in [j, j+1]/split."""
    k, j, i = np.meshgrid(np.arange(len(patches)), np.arange(split), np.arange(split), indexing="ij")
    origin = np.stack([i.ravel(), j.ravel()], axis=1) / split
    return k.ravel(), origin, 1.0 / split


def cell_points(patches, split: int, t):
    """(patch id, u, v) of the points t x t of every cell (t in the cell's own [0, 1], u
    fastest), cell after cell in ``cells``' order."""
    cell_patch, origin, scale = cells(patches, split)
    t = np.asarray(t, dtype=np.float64)
    tu, tv = np.meshgrid(t, t)
    k = np.repeat(np.asarray(patches)[cell_patch], t.size * t.size)
    u = (origin[:, None, 0] + scale * tu.ravel()[None, :]).ravel()
    v = (origin[:, None, 1] + scale * tv.ravel()[None, :]).ravel()
    return k, u, v


def cell_edges(patches, split: int, patch_set=None) -> tuple:
    """Shared cell edges (cell a, edge a, cell b, edge b): between the cells of a patch, and
    across the teapot's shared patch edges (``shared_edges_of``), cell by cell.  Remembered per
    patch set and split (3.7 ms a plan otherwise)."""
    return _cell_edges(tuple(int(k) for k in patches), int(split), _set(patch_set))


@functools.lru_cache(maxsize=8)
def _cell_edges(patches: tuple, split: int, patch_set) -> tuple:
    S = split
    out = []

    def cell(k, i, j):
        return (k * S + j) * S + i

    for k in range(len(patches)):
        for j in range(S):
            for i in range(S):
                if i + 1 < S:
                    out.append((cell(k, i, j), "u1", cell(k, i + 1, j), "u0"))
                if j + 1 < S:
                    out.append((cell(k, i, j), "v1", cell(k, i, j + 1), "v0"))
    along = {"u0": lambda k, m: cell(k, 0, m), "u1": lambda k, m: cell(k, S - 1, m),
             "v0": lambda k, m: cell(k, m, 0), "v1": lambda k, m: cell(k, m, S - 1)}
    for ka, ea, kb, eb, rev in shared_edges_of(patches, patch_set):
        for m in range(S):
            out.append((along[ea](ka, m), ea, along[eb](kb, S - 1 - m if rev else m), eb))
    return tuple(out)


def cell_collapsed(patches, split: int, patch_set=None) -> tuple:
    """Per cell: the patch's collapsed edge where the cell lies on it, else None.  Remembered
    per patch set and split (1.2 ms a call otherwise; every plan, every stored plan read back)."""
    return _cell_collapsed(tuple(int(k) for k in patches), int(split), _set(patch_set))


@functools.lru_cache(maxsize=8)
def _cell_collapsed(patches: tuple, split: int, patch_set) -> tuple:
    S = split
    out = []
    for c in collapsed_of(patches, patch_set):
        for j in range(S):
            for i in range(S):
                on = {"u0": i == 0, "u1": i == S - 1, "v0": j == 0, "v1": j == S - 1}
                out.append(c if c is not None and on[c] else None)
    return tuple(out)


@functools.lru_cache(maxsize=8)
def _cell_samples(patches: tuple, split: int, samples: int, patch_set=None):
    """Per cell, samples x samples interior points: p, |p_a|, |p_ab|, n, |n_a|, |n_ab|, sin of
    the angle between p_u and p_v (object space, size 1, derivatives in patch parameters); and
    per cell its largest |principal curvature| ('kappa', on a finer grid with its edges)."""
    patch_set = _set(patch_set)
    cell_patch = cells(patches, split)[0]
    m = measured_samples(tuple(int(k) for k in patches), int(split), int(samples), patch_set)
    d = {"position": m["g"], "normal": m["n"], "dp_du": m["gu"], "dp_dv": m["gv"], "d2p_du2": m["guu"],
         "d2p_dudv": m["guv"], "d2p_dv2": m["gvv"]}
    nu, nv, nuu, nuv, nvv = (m[key] for key in ("nu", "nv", "nuu", "nuv", "nvv"))
    shape = (len(cell_patch), samples * samples)

    def norm(a):
        return np.linalg.norm(a, axis=-1).reshape(shape)

    # sin of the angle between p_u and p_v, and the largest |principal curvature| (the shape
    # operator's norm) per cell: the displaced normal's tilt (``plan``) needs both.  The
    # curvature peaks in creases at the cells' edges (the lid's rim: 5.75 on its edge, 4.13 at
    # the nearest interior sample), so its maximum is taken over a finer grid that reaches them.
    sin_uv = _curvature(d)[1]
    edge = cell_points(patches, split, np.linspace(0.002, 0.998, CURVATURE_SAMPLES))  # just inside: none on a pole
    kappa = _curvature(patch_set.evaluate_patch_points(*edge))[0].reshape(len(cell_patch), -1).max(axis=1)

    out = {"position": d["position"].reshape(shape + (3,)), "normal": d["normal"].reshape(shape + (3,)),
           "pu": norm(d["dp_du"]), "pv": norm(d["dp_dv"]), "puu": norm(d["d2p_du2"]), "puv": norm(d["d2p_dudv"]),
           "pvv": norm(d["d2p_dv2"]), "nu": norm(nu), "nv": norm(nv), "nuu": norm(nuu), "nuv": norm(nuv),
           "nvv": norm(nvv), "kappa": kappa, "sin_uv": sin_uv.reshape(shape)}
    for a in out.values():
        a.setflags(write=False)
    return out


# -- the planner -------------------------------------------------------------------------------

def _curvature(d: dict):
    """(largest |principal curvature|, sin of the angle between p_u and p_v) at the points of an
    ``evaluate_points`` result, from the fundamental forms."""
    pu, pv, nrm = d["dp_du"], d["dp_dv"], d["normal"]

    def dot(a, b):
        return np.einsum("...i,...i->...", a, b)

    E, F, G = dot(pu, pu), dot(pu, pv), dot(pv, pv)
    gram = np.maximum(E * G - F * F, 1e-300)
    L, M, N = dot(d["d2p_du2"], nrm), dot(d["d2p_dudv"], nrm), dot(d["d2p_dv2"], nrm)
    mean = (E * N - 2 * F * M + G * L) / (2 * gram)
    gauss = (L * N - M * M) / gram
    return np.abs(mean) + np.sqrt(np.maximum(mean * mean - gauss, 0.0)), np.sqrt(gram / np.maximum(E * G, 1e-300))


def displaced_derivative_bounds(s: dict, hmax, hu, hv):
    """Bounds at ``_cell_samples``' points ``s`` on |p^_u|, |p^_v| and on |p^_ab - h_ab n| (the
    rest of p^_ab, whose h_ab n term ``plan`` projects along n apart), for p^ = p + h n with
    |h| <= hmax, |h_u| <= hu, |h_v| <= hv: p^_a = p_a + h_a n + h n_a and
    p^_ab - h_ab n = p_ab + h_a n_b + h_b n_a + h n_ab.  (Pu, Pv, Ruu, Ruv, Rvv)."""
    Pu = s["pu"] + hu + hmax * s["nu"]
    Pv = s["pv"] + hv + hmax * s["nv"]
    Ruu = s["puu"] + 2 * hu * s["nu"] + hmax * s["nuu"]
    Ruv = s["puv"] + hu * s["nv"] + hv * s["nu"] + hmax * s["nuv"]
    Rvv = s["pvv"] + 2 * hv * s["nv"] + hmax * s["nvv"]
    return Pu, Pv, Ruu, Ruv, Rvv


def displaced_tilt(s: dict, hmax, hu, hv) -> np.ndarray:
    """At ``_cell_samples``' points ``s``, a bound (radians) on the angle between n and the
    normal of p^ = p + h n (|h| <= hmax, |h_u| <= hu, |h_v| <= hv).  The displaced tangents are
    p^_a = (I - h S) p_a + h_a n (S the shape operator, |S| <= kappa), so the angle is at most
        atan((1 + k) / (1 - k)^2 (|h_u| / |p_u| + |h_v| / |p_v|) / sin phi),  k = max |h| kappa,
    phi the angle between p_u and p_v; where k >= 1 (a height beyond the curvature radius) the
    displaced surface may fold over and face any way: pi.  (s's arrays are (cells, samples).)"""
    k = hmax * SAMPLE_MARGIN * s["kappa"][:, None]  # the cell's largest curvature
    slope = (hu / np.maximum(s["pu"], 1e-12) + hv / np.maximum(s["pv"], 1e-12)) / np.maximum(s["sin_uv"], 1e-12)
    return np.where(k < 1, np.arctan((1 + k) / np.maximum(1 - k, 1e-12) ** 2 * slope), np.pi)


def projection_factors(camera: Camera, cam, direction, reach: float = 0.0):
    """Bounds (c1, c2, cn), in pixels per unit, on the projection's |D pi|, |D^2 pi| and
    |D pi direction| anywhere within ``reach`` of camera-space points ``cam`` (x right, y up,
    -z forward; ``direction`` vectors there, in camera space).  Perspective, with z the
    depth, r = |(x, y)| / z and v_d a vector's change of depth:
        D pi v = f / z (v_x - x v_d / z, v_y - y v_d / z),
    so |D pi| <= f / z sqrt(1 + r^2) and |D^2 pi| <= f / z^2 (r + sqrt(1 + r^2)) <= 2 f / z^2
    sqrt(1 + r^2); within the reach z falls to z - reach and |(x, y)| grows by it, and
    (x', y') / z' differs from (x, y) / z by at most reach / z' + |(x, y)| reach / (z z').
    Orthographic: constant, and no second derivative."""
    d = np.asarray(direction, dtype=np.float64)
    if camera.kind == "ORTHO":
        k = camera.ortho_px_per_unit
        shape = d.shape[:-1]
        return np.full(shape, k), np.zeros(shape), k * np.hypot(d[..., 0], d[..., 1])
    near = max(float(camera.clip_start), 1e-9)
    f = camera.focal_px
    depth = -cam[..., 2]
    z = np.maximum(depth, near)
    z_in = np.maximum(depth - reach, near)  # the nearest depth within the reach
    xy = np.hypot(cam[..., 0], cam[..., 1])
    r_in = (xy + reach) / z_in
    c1 = f / z_in * np.sqrt(1 + r_in * r_in)
    c2 = 2.0 * f / z_in ** 2 * np.sqrt(1 + r_in * r_in)
    # In camera coordinates (the depth is -z) D pi v = f/z (v_x + x v_z / z, v_y + y v_z / z).
    cn = f / z_in * (np.hypot(d[..., 0] + cam[..., 0] * d[..., 2] / z, d[..., 1] + cam[..., 1] * d[..., 2] / z)
                     + np.abs(d[..., 2]) * (reach / z_in + xy * reach / (z * z_in)))
    return c1, c2, cn


# -- the measured plan ---------------------------------------------------------------------------

# Samples per cell edge of the undisplaced surface's screen second derivatives (bicubic patches:
# smooth across a cell, as the a-priori plan's SAMPLES).
MEASURE_SAMPLES = 5
# The candidate aspect ratios n_u : n_v of a cell (geometric, 1/8 to 8).
RATIOS = 2.0 ** np.arange(-3.0, 3.01, 0.5)
# Each cell's estimated largest error (a maximum over its samples and over the pattern's) is
# aimed at AIM times the tolerance: what is calibrated is the twin's measured p99 (within the
# tolerance) and max (under twice it).  Measured at 960 x 540 (Waves L = 6 I, 0.02, three
# cameras; Scales L = 2 I, 0.01; 0.5, 1 and 2 px; verified): 1.4 put the p99 at 0.73-0.95 of
# the tolerance and the max at 1.1-1.9; 1.6 put the p99 at 0.76-1.03 and the max up to 2.2.
AIM = 1.4
# Where the pattern creases (a cell whose measured error at its finest steps halves, not
# quarters, as the step halves: ``_crease_rows``), only the triangles across a crease err much,
# and fewer of them the finer the lattice.  Such a cell is planned to the twin's p99 instead:
# the PATTERN_QUANTILE of its points' second differences within AIM_CREASE times the tolerance,
# their max within AIM_MAX times it (smooth cells keep their max within AIM).  Measured at 1 px
# (bench/adaptive.py's rows, 1920 x 1080, 30,000 sampled triangles): Scales L = 2 I, 0.1 on the
# comparison camera, 2,980,145 triangles at p99 0.92, max 1.67 px, against 3,880,264 at 0.80 /
# 1.41 with every crease within AIM; Scales 0.01 on the close-up 1,799,681 at 0.87 / 1.81
# (2,510,142 at 0.74 / 1.51); Scales 0.05 on the whole-pot test view at 960 x 540, 4,797,070 at
# 0.95 / 1.78 (6,055,232 at 0.80 / 1.78).  AIM_CREASE 0.9 with AIM_MAX 1.9 put that view's p99
# at 1.06 px; AIM_MAX 2.0 put the close-up's max at 2.7 px.
PATTERN_QUANTILE = 0.9
AIM_CREASE = 0.8
AIM_MAX = 1.7
CREASE_RATIO = 1.5  # between a crease's 2 and a smooth crest's 1 (the table's curvature per halving)
# A sample counts for the measured plan where its displaced surface faces the camera to within
# this angle (radians): a little past the silhouette, as the cells' edges may be.
FACING_MARGIN = 0.2


@functools.lru_cache(maxsize=8)
def measured_samples(patches: tuple, split: int, n: int, patch_set=None) -> dict:
    """The undisplaced patches (of ``patch_set``, the teapot's for None) at n x n interior points
    of every cell (object space, size 1): p ('g') and its exact first and second derivatives in
    patch parameters ('gu', 'gv', 'guu', 'guv', 'gvv'), the unit normal ('n') and its
    derivatives ('nu', 'nv', 'nuu', 'nuv', 'nvv', central differences), read-only, what the
    measured plan displaces and projects for each camera; and the points ('patch', 'uv')."""
    ps = _set(patch_set)
    # Cells come patch by patch: runs of one patch, as evaluate_patch_points wants (15x faster
    # than evaluate_points' sum per point here); interior points, none on a pole.
    k, u, v = cell_points(patches, split, (np.arange(n) + 0.5) / n)
    d = ps.evaluate_patch_points(k, u, v)
    step = NORMAL_STEP
    # Central differences; the second ones lose ~4 eps / h^2 ~ 1e-7 to rounding (|n| = 1).

    def normal(du, dv):  # the unit normal a step (du, dv) away, in steps of NORMAL_STEP
        return ps.evaluate_patch_points(k, u + du * step, v + dv * step)["normal"]

    n0, east, west, north, south = d["normal"], normal(1, 0), normal(-1, 0), normal(0, 1), normal(0, -1)
    out = {"g": d["position"], "gu": d["dp_du"], "gv": d["dp_dv"], "guu": d["d2p_du2"], "guv": d["d2p_dudv"],
           "gvv": d["d2p_dv2"], "n": n0, "nu": (east - west) / (2 * step), "nv": (north - south) / (2 * step),
           "nuu": (east - 2 * n0 + west) / step ** 2, "nvv": (north - 2 * n0 + south) / step ** 2,
           "nuv": (normal(1, 1) - normal(1, -1) - normal(-1, 1) + normal(-1, -1)) / (4 * step * step),
           "patch": k, "uv": np.stack([u, v], axis=1)}
    out = {key: np.ascontiguousarray(a) for key, a in out.items()}
    for a in out.values():
        a.setflags(write=False)
    return out


def pattern_at_samples(settings: height.HeightSettings, patches: tuple, split: int, n: int, patch_set=None):
    """(h, h_u, h_v) at ``measured_samples``' points for unit amplitude (pole fade included),
    cached per pattern and placement."""
    return _pattern_at_samples(_second_difference_key(settings), patches, split, n, _set(patch_set))


@functools.lru_cache(maxsize=8)
def _pattern_at_samples(key, patches: tuple, split: int, n: int, patch_set):
    (pattern, params, lo, hi), matrix, offset, fade = key
    unit = height.HeightSettings(pattern=pattern, amplitude=1.0, matrix=matrix, offset=offset, period_min=lo,
                                 period_max=hi, pole_fade=fade, params=dict(params))
    m = measured_samples(patches, split, n, patch_set)
    out = height.evaluate(unit, m["uv"], patch_set.pole_axes()[m["patch"]])
    for a in out:
        a.setflags(write=False)
    return out


def screen_hessians(camera: Camera, T: np.ndarray, offset: np.ndarray, p, pu, pv, puu, puv, pvv):
    """Screen position (x, y pixels) and its second derivatives X_uu, X_uv, X_vv ((N, 2) each)
    of object-space points ``p`` and derivatives, with object-to-camera ``T`` (3 x 3) and
    ``offset``; and the depth.  Perspective: xi = x / w (w = -z the depth) has
    xi_a = (x_a - xi w_a) / w and xi_ab = (x_ab - xi w_ab - xi_a w_b - xi_b w_a) / w."""
    c = p @ T.T + offset
    cu, cv, cuu, cuv, cvv = (a @ T.T for a in (pu, pv, puu, puv, pvv))
    if camera.kind == "ORTHO":
        s = camera.ortho_px_per_unit
        X = s * c[:, :2]
        return X, s * cuu[:, :2], s * cuv[:, :2], s * cvv[:, :2], -c[:, 2]
    f = camera.focal_px
    w = np.maximum(-c[:, 2], 1e-12)[:, None]
    wu, wv, wuu, wuv, wvv = (-a[:, 2:3] for a in (cu, cv, cuu, cuv, cvv))
    xi = c[:, :2] / w
    xu = (cu[:, :2] - xi * wu) / w
    xv = (cv[:, :2] - xi * wv) / w
    xuu = (cuu[:, :2] - xi * wuu - 2 * xu * wu) / w
    xvv = (cvv[:, :2] - xi * wvv - 2 * xv * wv) / w
    xuv = (cuv[:, :2] - xi * wuv - xu * wv - xv * wu) / w
    return f * xi, f * xuu, f * xuv, f * xvv, w[:, 0]


def _ratio_errors(Xuu, Xuv, Xvv, cells: int, mask):
    """Per cell, aspect ratio (RATIOS) and diagonal (+1, -1): split^2 t^2 times the largest
    midpoint error over the cell's masked samples of a triangle with n_u = t sqrt(r),
    n_v = t / sqrt(r): 1/8 max(|X_uu| / r, |X_vv| r, |X_uu / r +- 2 X_uv + X_vv r|) (the
    interpolation error of a quadratic on a right triangle peaks at an edge's midpoint), the
    squared norms expanded in the samples' dot products (one pass per ratio, no vectors).
    (cells, ratios, 2)."""
    def dot(a, b):
        return np.where(mask, a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1], 0.0).reshape(cells, -1)

    aa, bb, cc, ab, ac, bc = (dot(Xuu, Xuu), dot(Xuv, Xuv), dot(Xvv, Xvv), dot(Xuu, Xuv), dot(Xuu, Xvv),
                              dot(Xuv, Xvv))
    out = np.empty((cells, len(RATIOS), 2))
    for i, r in enumerate(RATIOS):
        axes = np.maximum(aa / (r * r), cc * (r * r))
        even = aa / (r * r) + 4 * bb + cc * r * r + 2 * ac
        odd = 4 * ab / r + 4 * bc * r
        out[:, i, 0] = np.maximum(axes, even + odd).max(axis=1)
        out[:, i, 1] = np.maximum(axes, even - odd).max(axis=1)
    return np.sqrt(np.maximum(out, 0.0)) / 8.0


def _measured_rates(e, tol, split, max_rate):
    """From ``_ratio_errors`` ``e`` (cells, ratios, 2): per cell the integer rates of the
    fewest triangles whose estimated error is ``tol``, their diagonal and estimated error."""
    tol = np.broadcast_to(np.maximum(np.asarray(tol, dtype=np.float64), 1e-30), (len(e),))
    t2 = e / (split * split * tol[:, None, None])  # n_u n_v = t^2 for each ratio and diagonal
    flat = t2.reshape(len(e), -1)
    best = flat.argmin(axis=1)
    ri, di = np.divmod(best, 2)
    t = np.sqrt(flat[np.arange(len(e)), best])
    r = RATIOS[ri]
    rates = np.stack([t * np.sqrt(r), t / np.sqrt(r)], axis=1)
    rates = np.clip(np.ceil(rates - 1e-9), adaptive_topology.MIN_RATE, max_rate).astype(np.int64)
    diag = np.where(di == 0, 1, -1).astype(np.int64)
    # the estimate at the integer rates, along the chosen ratio's nearest entry
    ru, rv = rates[:, 0].astype(np.float64), rates[:, 1].astype(np.float64)
    tt = np.sqrt(ru * rv)
    rr = ru / rv
    near = np.abs(np.log(RATIOS)[None, :] - np.log(rr)[:, None]).argmin(axis=1)
    est = e[np.arange(len(e)), near, di] / (split * split * tt * tt)
    return rates, diag, est


def _solve(A_uu, A_uv, A_vv, tol):
    """Smallest n_u n_v (real) with 1/8 (A_uu/n_u^2 + 2 A_uv/(n_u n_v) + A_vv/n_v^2) <= tol:
    n_u : n_v = sqrt(A_uu) : sqrt(A_vv) minimises the product."""
    eps = 1e-30
    a = np.sqrt(np.maximum(A_uu, eps))
    b = np.sqrt(np.maximum(A_vv, eps))
    k = A_uu / a ** 2 + 2 * A_uv / (a * b) + A_vv / b ** 2
    s = np.sqrt(k / (8.0 * np.maximum(tol, eps)))
    return s * a, s * b


def _bound(A_uu, A_uv, A_vv, nu, nv):
    return (A_uu / nu ** 2 + 2 * A_uv / (nu * nv) + A_vv / nv ** 2) / 8.0


def _rates(A, cap, tol):
    """Real rates (K, 2) meeting geometry + min(pattern, cap) <= tol: the cheaper of resolving
    the pattern or not (where its whole height is under the tolerance); ``tol`` per row."""
    (gu, guv, gv), (fu, fuv, fv) = A  # geometry-only and full second-derivative bounds
    nu1, nv1 = _solve(fu, fuv, fv, tol)
    slack = tol - cap
    ok = slack > 0
    nu2, nv2 = _solve(gu, guv, gv, np.where(ok, slack, 1.0))
    use2 = ok & (nu2 * nv2 < nu1 * nv1)
    return np.stack([np.where(use2, nu2, nu1), np.where(use2, nv2, nv1)], axis=1)


def _bound_at(A, cap, rates):
    """The a-priori bound (pixels) of integer ``rates`` (K, 2), as ``_rates`` reads ``A`` and ``cap``."""
    (gu, guv, gv), (fu, fuv, fv) = A
    r_u, r_v = rates[:, 0].astype(np.float64), rates[:, 1].astype(np.float64)
    return np.minimum(_bound(fu, fuv, fv, r_u, r_v), _bound(gu, guv, gv, r_u, r_v) + cap)


def plan(settings: height.HeightSettings, camera: Camera, object_matrix=None, size: float = 1.0,
         tolerance_px: float = 1.0, patches=None, offscreen_scale: float = OFFSCREEN_SCALE,
         max_rate: int = MAX_RATE, max_triangles: int = MAX_TRIANGLES, split: int = SPLIT,
         measure: bool = False, verify_triangles: int = 0, patch_set=None) -> Plan:
    """Rates for the twin of a teapot (or of ``patch_set``'s patches) of ``size`` with
    ``object_matrix`` (object to world) seen by ``camera``, so that its triangles stay within
    ``tolerance_px`` of p + h n on screen: by the a-priori bound, or (``measure``) by the
    measured estimate, then (``verify_triangles``) verified on the twin itself."""
    tol, patches, M, lin, split = _checked_inputs(settings, tolerance_px, offscreen_scale, object_matrix, size,
                                                  split, patches, patch_set)
    cell_cap = max(adaptive_topology.MIN_RATE, int(max_rate) // split)
    s = _cell_samples(patches, split, SAMPLES, patch_set)
    h = _displaced_bounds(settings, s, patches, split, size, patch_set)
    view = _view(camera, s, h, lin, M, split)
    bounds = _apriori_bounds(s, h, view, split)
    visible = view["visible"]
    rates_v, rates_o, saturated = _apriori_rates(bounds, visible, tol, offscreen_scale, cell_cap)
    bound_o = _bound_at(bounds["off_A"], bounds["off_cap"], rates_o)
    if not measure:
        # Visible cells at least at the off-screen rates: both bounds hold there.
        rates = np.where(visible[:, None], np.maximum(rates_v, rates_o), rates_o)
        bound = np.where(visible, _bound_at(bounds["vis_A"], bounds["vis_cap"], rates), bound_o)
        return _finish(patches, split, rates, visible, bound, saturated, tol, offscreen_scale, max_triangles,
                       diagonals(settings, rates), patch_set)
    bound_v = _bound_at(bounds["vis_A"], bounds["vis_cap"], rates_v)
    diag_v, diag_o = np.split(diagonals(settings, np.concatenate([rates_v, rates_o])), 2)
    rates, bound, diag = _measured_plan(settings, camera, patches, split, size, lin, M, tol, offscreen_scale,
                                        cell_cap, s, h, view, bounds, (rates_v, bound_v, diag_v),
                                        (rates_o, bound_o, diag_o), patch_set)
    out = _finish(patches, split, rates, visible, bound, saturated, tol, offscreen_scale, max_triangles, diag,
                  patch_set)
    if verify_triangles:
        out = verify(out, settings, camera, M, size, verify_triangles, max_rate=max_rate, max_triangles=max_triangles)
    return out


def _apriori_rates(bounds, visible, tol, offscreen_scale, cell_cap):
    """Both a-priori plans in one solve: the visible cells' at the tolerance and every cell's
    distance-based one at ``offscreen_scale`` times it, clamped to ``cell_cap``; (visible
    rates, off-screen rates, per cell whether its plan was clamped)."""
    C = len(visible)
    stacked = tuple(tuple(np.concatenate(p) for p in zip(*pair)) for pair in zip(bounds["vis_A"], bounds["off_A"]))
    real = _rates(stacked, np.concatenate([bounds["vis_cap"], bounds["off_cap"]]),
                  np.concatenate([np.full(C, tol), np.full(C, tol * offscreen_scale)]))
    unclipped = np.ceil(real - 1e-9)
    both = np.clip(unclipped, adaptive_topology.MIN_RATE, cell_cap).astype(np.int64)
    over_cap = unclipped.max(axis=1) > cell_cap
    return both[:C], both[C:], np.where(visible, over_cap[:C], over_cap[C:])


def _checked_inputs(settings, tolerance_px, offscreen_scale, object_matrix, size, split, patches, patch_set):
    """(tolerance, patches, object matrix M, the object's linear part with its size, split),
    each checked: a clear ValueError for what cannot be planned."""
    tol = float(tolerance_px)
    if not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"the pixel size must be a positive number, got {tolerance_px!r}")
    if not (math.isfinite(offscreen_scale) and offscreen_scale >= 1):
        raise ValueError(f"the off-screen scale must be at least 1, got {offscreen_scale!r}")
    settings.validate()
    patches = tuple(int(k) for k in (range(len(_set(patch_set))) if patches is None else patches))
    M = np.eye(4) if object_matrix is None else np.asarray(object_matrix, dtype=np.float64)
    if M.shape != (4, 4) or not np.isfinite(M).all():
        raise ValueError("the object matrix must be a finite 4 x 4 matrix")
    lin = M[:3, :3] * float(size)
    if abs(np.linalg.det(lin)) < 1e-300:
        raise ValueError("the object's transform is singular (zero scale)")
    split = int(split)
    if not 1 <= split <= 16:
        raise ValueError(f"split must be between 1 and 16, got {split!r}")
    return tol, patches, M, lin, split


def _displaced_bounds(settings, s, patches, split, size, patch_set) -> dict:
    """Per cell (broadcast over its samples ``s``) the bounds on h and its derivatives (pole
    fade included) and on the displaced surface's derivatives (``displaced_derivative_bounds``);
    'h_range', the pattern's range (for leaving it to the shading), and 'turn', how far n turns
    across a cell's coarsest triangle times max |h|."""
    ps = _set(patch_set)
    cell_patch = cells(patches, split)[0]
    faded = faded_height_bounds(settings, [ps.pole_axis(k) for k in np.asarray(patches)[cell_patch]], size)
    hmax = faded["h"]
    hu, hv, huu, huv, hvv = (faded[key][:, None] for key in ("u", "v", "uu", "uv", "vv"))
    Pu, Pv, Ruu, Ruv, Rvv = displaced_derivative_bounds(s, hmax, hu, hv)
    pb = pattern_bounds(settings)
    # w d with the fade's 0 <= w <= 1 reaches 0 whatever d's sign.
    lo, hi = (min(pb["lo"], 0.0), max(pb["hi"], 0.0)) if settings.pole_fade > 0 else (pb["lo"], pb["hi"])
    amp = abs(float(settings.amplitude)) / float(size)
    return {"hmax": hmax, "hu": hu, "hv": hv, "Pu": Pu, "Pv": Pv, "Ruu": Ruu, "Ruv": Ruv, "Rvv": Rvv,
            "Huu": np.broadcast_to(huu, Pu.shape), "Huv": np.broadcast_to(huv, Pu.shape),
            "Hvv": np.broadcast_to(hvv, Pu.shape), "h_range": amp * PATTERN_MARGIN * (hi - lo),
            "turn": hmax * (s["nu"] + s["nv"]) / (adaptive_topology.MIN_RATE * split)}


def _view(camera, s, h, lin, M, split) -> dict:
    """Where the samples ``s`` are for ``camera``: per sample 'in_frame' (with a margin) and the
    projection's factors 'c1', 'c2', 'cn' (``projection_factors``, within the displacement's
    reach) and 'c1_off' (f / distance, Cycles' off-screen rule); per cell 'visible' (a sample in
    frame that may face the camera); 'sigma', |T| on object-space vectors."""
    W = camera.world_to_camera
    sigma = float(np.linalg.norm(W[:3, :3] @ lin, 2))
    hmax = h["hmax"]
    # The twin's points are p^ = p + h n, within ``reach`` (world units) of the samples' p.
    reach = hmax * sigma
    world = s["position"] @ lin.T + M[:3, 3]
    px, py, depth = camera.project(world)
    normal_w = s["normal"] @ np.linalg.inv(lin)  # inverse transpose, row vectors
    normal_w /= np.linalg.norm(normal_w, axis=-1, keepdims=True)
    if camera.kind == "ORTHO":
        to_cam = np.broadcast_to(-camera.view_direction(), world.shape)
        dist = np.full(depth.shape, np.inf)
    else:
        to_cam = camera.position() - world
        dist = np.linalg.norm(to_cam, axis=-1)
        to_cam = to_cam / np.maximum(dist, 1e-300)[..., None]
    # A sample may face the camera if a tilt of its normal as large as the displaced surface's
    # (plus a margin) turns it so, seen from the displaced point (up to reach / distance off).
    tilt = displaced_tilt(s, hmax, h["hu"], h["hv"])
    parallax = np.arcsin(np.minimum(reach / np.maximum(dist, 1e-300), 1.0))
    facing = np.einsum("...i,...i->...", normal_w, to_cam) > -np.sin(np.minimum(tilt + parallax + FRONT_MARGIN,
                                                                                   np.pi / 2))
    near = max(float(camera.clip_start), 1e-9)
    # The displacement along n looks foreshortened to nothing facing the camera, in full at a
    # silhouette: cn.
    n_cam = (s["normal"] @ lin.T) @ W[:3, :3].T
    cam = (world @ W[:3, :3].T) + W[:3, 3]
    c1, c2, cn = projection_factors(camera, cam, n_cam, reach)
    c1_off = c1 if camera.kind == "ORTHO" else camera.focal_px / np.maximum(dist - reach, near)
    # Frame margin: the samples' own spacing on screen (a patch peeking in between samples),
    # and how far the displacement can carry a point on screen.
    grid = np.stack([px, py], axis=-1).reshape(len(px), SAMPLES, SAMPLES, 2)
    spacing = np.maximum(np.linalg.norm(np.diff(grid, axis=1), axis=-1).max(axis=(1, 2)),
                         np.linalg.norm(np.diff(grid, axis=2), axis=-1).max(axis=(1, 2)))
    spacing = np.where(np.isfinite(spacing), spacing, 0.0)[:, None] + cn * hmax
    in_front = depth + reach > near
    in_frame = in_front & (px > -spacing) & (px < camera.width + spacing) & (py > -spacing) & (py < camera.height + spacing)
    return {"sigma": sigma, "in_frame": in_frame, "visible": (in_frame & facing).any(axis=1), "c1": c1, "c2": c2,
            "cn": cn, "c1_off": c1_off}


def _apriori_bounds(s, h, view, split) -> dict:
    """The a-priori plan's bounds per cell, in cell parameters: 'vis_A' over the in-frame
    samples with the perspective factors and 'off_A' over all samples with the distance-based
    one, each (geometry only, with the pattern) x (A_uu, A_uv, A_vv); 'vis_cap', 'off_cap': the
    error of leaving the pattern to the shading."""
    sigma = view["sigma"]

    def A(c1, c2, cn, mask, with_pattern):
        """Per cell the max over the masked samples of the three |X_ab| bounds."""
        if with_pattern:
            parts = ((h["Ruu"], h["Huu"], h["Pu"], h["Pu"]), (h["Ruv"], h["Huv"], h["Pu"], h["Pv"]),
                     (h["Rvv"], h["Hvv"], h["Pv"], h["Pv"]))
        else:
            parts = ((s["puu"], 0.0, s["pu"], s["pu"]), (s["puv"], 0.0, s["pu"], s["pv"]),
                     (s["pvv"], 0.0, s["pv"], s["pv"]))
        return [SAMPLE_MARGIN * np.where(mask, c1 * sigma * rest + cn * along_n + c2 * sigma * sigma * x * y, 0.0)
                .max(axis=1) / split ** 2 for rest, along_n, x, y in parts]

    c1, c2, cn, c1_off, in_frame = view["c1"], view["c2"], view["cn"], view["c1_off"], view["in_frame"]
    everywhere = np.ones(in_frame.shape, dtype=bool)
    # Not resolving the pattern: sum l_i p^_i - p^ = (sum l_i p_i - p) + sum l_i h_i (n_i - n)
    # + (sum l_i h_i - h) n.  The first is the geometry's own error (bounded apart); the last is
    # along n, at most h's range, foreshortened by cn; the middle is at most 'turn'.
    h_range, turn = h["h_range"], h["turn"]
    return {"vis_A": (A(c1, c2, cn, in_frame, False), A(c1, c2, cn, in_frame, True)),
            "vis_cap": SAMPLE_MARGIN * np.where(in_frame, h_range * cn + c1 * sigma * turn, 0.0).max(axis=1),
            "off_A": (A(c1_off, 0.0, c1_off * sigma, everywhere, False), A(c1_off, 0.0, c1_off * sigma, everywhere, True)),
            "off_cap": SAMPLE_MARGIN * (c1_off * sigma * (h_range + turn)).max(axis=1)}


# -- the pattern's second differences, measured per cell ---------------------------------------

# Steps (patch parameters) at which the pattern's second differences are measured: the cell's
# width, halved SCALE_STEPS - 1 times (split 4: 1/4 down to 1/512 of a patch edge, the finest
# rate).  Between two steps the curvature they imply is interpolated.
SCALE_STEPS = 8
# Jittered points per cell edge at which they are measured: POSITIONS_PER_WAVELENGTH a pattern
# wavelength (estimated from its range and largest slope), at least POSITIONS_MIN; a pattern that
# would need more than POSITIONS_MAX has features finer than the samples can be trusted with,
# and its cells keep the a-priori bound.
POSITIONS_PER_WAVELENGTH = 4
POSITIONS_MIN, POSITIONS_MAX = 6, 12


def pattern_wavelength(settings: height.HeightSettings) -> float:
    """A pattern wavelength in patch parameters: pi (max d~ - min d~) / (largest slope of d~ along
    u or v, through L); a sine's period exactly, a crease's neighbourhood's feature size."""
    b = pattern_bounds(settings)
    m00, m01, m10, m11 = (abs(float(x)) for x in settings.matrix)
    slope = max(m00 * b["x"] + m10 * b["y"], m01 * b["x"] + m11 * b["y"])
    return math.pi * (b["hi"] - b["lo"]) / slope if slope > 0 else math.inf


def _second_difference_key(settings: height.HeightSettings):
    return (_pattern_key(settings), tuple(float(x) for x in settings.matrix),
            tuple(float(x) for x in height.reduce_offset(settings.offset, settings.period_min, settings.period_max)),
            float(settings.pole_fade))


def pattern_second_differences(settings: height.HeightSettings, split: int, pole_axes, quantile=None) -> tuple:
    """The pattern's curvature along a triangle's edges, measured per cell at the step the
    triangle has: h(q) - (h(q - s e / 2) + h(q + s e / 2)) / 2 at jittered points q of the cell,
    for e along u, v and both diagonals and s from the cell's width down to SCALE_STEPS - 1
    halvings, read as the quadratic form -s^2 / 8 e^T H e of a Hessian H (exact for a quadratic;
    for a crease it is the gradient jump over the step, for detail finer than the step the
    height's range: what linear interpolation across that step actually misses).  Per cell of
    a patch (i, j) and per distinct pole axis (the fade), for unit amplitude, cached.

    Returns (table (rows, SCALE_STEPS, len(RATIOS), 4): max over the cell's points of |h_ee| for
    the edges e_u = (1/sqrt r, 0), e_v = (0, sqrt r), e_+- = (1/sqrt r, +-sqrt r), in patch
    parameters; rows: axis index * split^2 + j split + i; the index of each of ``pole_axes``
    in the rows; whether the points resolve the pattern (POSITIONS_MAX)).  With ``quantile``
    (0..1) that quantile over the cell's points instead of their max."""
    settings.validate()
    axes = np.asarray(pole_axes, dtype=np.float64).reshape(-1, 3)
    distinct, index = np.unique(axes, axis=0, return_inverse=True)
    wavelength = pattern_wavelength(settings)
    needed = POSITIONS_PER_WAVELENGTH / (int(split) * wavelength) if wavelength > 0 else math.inf
    positions = int(min(max(POSITIONS_MIN, math.ceil(needed)), POSITIONS_MAX))
    table = _second_differences(_second_difference_key(settings), int(split), tuple(map(tuple, distinct)),
                                positions, None if quantile is None else float(quantile))
    return table, np.asarray(index).reshape(-1), True


@functools.lru_cache(maxsize=8)
def _second_differences(key, split: int, axes: tuple, positions: int, quantile=None):
    S, K = split, SCALE_STEPS
    steps = (1.0 / S) * 0.5 ** np.arange(K)
    per_point = _second_difference_forms(key, split, axes, positions)  # (axes, K, S^2, P^2, R, 4)
    if quantile is None:
        table = per_point.max(axis=3)
    else:
        table = np.quantile(per_point, quantile, axis=3, method="higher")
    table = table.transpose(0, 2, 1, 3, 4).reshape(-1, K, len(RATIOS), 4)  # (axes * S^2, K, R, 4)
    # A coarser step errs at least as much as a finer one over all phases of the lattice; a step
    # that is a multiple of a periodic pattern's period sees no second difference at all (its
    # points all at one phase) while the twin's triangles there miss the whole range between.
    error = np.maximum.accumulate((table * (steps ** 2)[None, :, None, None])[:, ::-1], axis=1)[:, ::-1]
    # float32: the candidates are compared with the aim, to far better than its precision
    table = _quarter_octaves(error / (steps ** 2)[None, :, None, None]).astype(np.float32)  # (axes S^2, steps, R, 4)
    table.setflags(write=False)
    return table


@functools.lru_cache(maxsize=2)
def _second_difference_forms(key, split: int, axes: tuple, positions: int):
    """Per pole axis, step, cell, point, ratio and edge, |h_ee| at ``pattern_second_differences``'
    points, float32, read-only: (axes, SCALE_STEPS, split^2, positions^2, len(RATIOS), 4)."""
    (pattern, params, lo, hi), matrix, offset, fade = key
    unit = height.HeightSettings(pattern=pattern, amplitude=1.0, matrix=matrix, offset=offset, period_min=lo,
                                 period_max=hi, pole_fade=fade, params=dict(params))
    S, P, K = split, positions, SCALE_STEPS
    rng = np.random.default_rng(7)
    # Points of every cell (i, j) of a patch: a P x P grid, each point jittered within its square.
    a, b = np.meshgrid(np.arange(P), np.arange(P))
    local = (np.stack([a.ravel(), b.ravel()], axis=1) + rng.random((P * P, 2))) / P
    j, i = np.divmod(np.arange(S * S), S)
    q = (np.stack([i, j], axis=1)[:, None, :] + local[None, :, :]).reshape(-1, 2) / S  # (S^2 P^2, 2)
    steps = (1.0 / S) * 0.5 ** np.arange(K)
    dirs = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0]])
    offsets = (steps[:, None, None] / 2) * dirs[None, :, :]  # (K, 4, 2)
    pts = np.concatenate([q[None], (q[None, None, None] + offsets[:, :, None]).reshape(-1, len(q), 2),
                          (q[None, None, None] - offsets[:, :, None]).reshape(-1, len(q), 2)])  # (1 + 8K, N, 2)
    out = []
    for axis in axes:
        h = height.evaluate(unit, pts.reshape(-1, 2), np.broadcast_to(np.asarray(axis), (pts.size // 2, 3)))[0]
        h = h.reshape(len(pts), len(q))
        plus, minus = h[1:1 + 4 * K].reshape(K, 4, -1), h[1 + 4 * K:].reshape(K, 4, -1)
        D = h[0][None, None] - 0.5 * (plus + minus)  # (K, 4, N)
        s2 = steps[:, None] ** 2
        Huu, Hvv = -8 * D[:, 0] / s2, -8 * D[:, 1] / s2
        Huv = -2 * (D[:, 2] - D[:, 3]) / s2
        forms = []
        for r in RATIOS:
            forms.append(np.stack([np.abs(Huu / r), np.abs(Hvv * r), np.abs(Huu / r + 2 * Huv + Hvv * r),
                                   np.abs(Huu / r - 2 * Huv + Hvv * r)], axis=-1))  # (K, N, 4)
        f = np.stack(forms, axis=2)  # (K, N, R, 4)
        f = np.where(np.isfinite(f), f, 0.0)
        out.append(f.reshape(K, S * S, P * P, len(RATIOS), 4).astype(np.float32))
    forms_ = np.stack(out)
    forms_.setflags(write=False)
    return forms_



def _crease_rows(table) -> np.ndarray:
    """Per row of ``pattern_second_differences``' table, whether its pattern creases: its
    largest curvature entry at the finest step over CREASE_RATIO times the one an octave
    coarser (a smooth crest's stays, a crease's doubles with every halving)."""
    last = (SCALE_STEPS - 1) * STEPS_PER_OCTAVE
    fine = table[:, last].reshape(len(table), -1).max(axis=1)
    coarser = table[:, last - STEPS_PER_OCTAVE].reshape(len(table), -1).max(axis=1)
    return fine > CREASE_RATIO * np.maximum(coarser, 1e-30)


# The candidate rates' grid: t = 2^(j / STEPS_PER_OCTAVE - 1), the pattern's steps interpolated at
# the same quarter octaves (a ratio r = 2^(i/2 - 3) then puts every edge's step on that grid).
STEPS_PER_OCTAVE = 4


def _quarter_octaves(table):
    """``pattern_second_differences``' table (rows, SCALE_STEPS, R, 4) interpolated linearly at
    every 1 / STEPS_PER_OCTAVE of a step."""
    q = STEPS_PER_OCTAVE
    k = np.arange((SCALE_STEPS - 1) * q + 1) / q
    k0 = np.minimum(k.astype(np.int64), SCALE_STEPS - 2)
    w = (k - k0)[None, :, None, None]
    return table[:, k0] * (1 - w) + table[:, k0 + 1] * w


@functools.lru_cache(maxsize=4)
def _candidate_grid(cell_cap: int):
    """t of the candidates (J,) and, per ratio and candidate (R, J), the index into
    ``_quarter_octaves``' steps of the u edge, the v edge and the diagonals (clamped to the
    measured steps: coarser than the cell's width counts as the cell's width)."""
    q = STEPS_PER_OCTAVE
    top = int(math.ceil((math.log2(cell_cap * math.sqrt(RATIOS.max())) + 1) * q))
    j = np.arange(top + 1)
    t = 2.0 ** (j / q - 1)
    i = np.round(np.log2(RATIOS) * 2 + 6).astype(np.int64)  # RATIOS = 2^(i/2 - 3)
    # log2(t sqrt r) = (j + i) / q - 1 - 3/2 with q = 4; log2(t / sqrt r) = (j - i) / q - 1 + 3/2
    ku = j[None, :] + i[:, None] - 10
    kv = j[None, :] - i[:, None] + 2
    last = (SCALE_STEPS - 1) * q
    ku, kv = np.clip(ku, 0, last), np.clip(kv, 0, last)
    return t, ku, kv, np.minimum(ku, kv)


def _sampled_rates(geo, pattern, rows, extra, along_n, aim, split, cell_cap):
    """Per cell the integer rates of the fewest triangles whose error, estimated per edge from
    the undisplaced surface's screen second derivatives ``geo`` ((C, R, 2) as ``_ratio_errors``),
    the pattern's measured curvature at the edge's own step (``pattern``: ``_quarter_octaves``'
    table with the amplitude, its ``rows`` per cell) foreshortened by ``along_n`` (C,) and the
    first-order terms ``extra`` ((C, R) each for u, v and the diagonals), is within ``aim`` (C,);
    (rates, diagonals, error).  For each aspect ratio and diagonal the estimate is taken at
    every candidate t of ``_candidate_grid`` (n_u = t sqrt r, n_v = t / sqrt r) at once; the
    smallest t above the last one over ``aim``, between grid points log-linearly; then the
    cheapest of the integer rates."""
    assert STEPS_PER_OCTAVE == 4  # _candidate_grid's index arithmetic
    C, R = geo.shape[:2]
    t, ku, kv, kd = _candidate_grid(int(cell_cap))
    ratio = np.arange(R)[:, None]
    row = rows[:, None, None]
    an = along_n[:, None, None].astype(np.float32)
    ext_u, ext_v, ext_d = (e[:, :, None].astype(np.float32) for e in extra)
    geo = geo.astype(np.float32)
    # ``pattern``: one table, or (table, aim factor) pairs: each pattern estimate must be within
    # its factor times ``aim`` (the errors below are in units of ``aim``).
    criteria = ((pattern, 1.0),) if isinstance(pattern, np.ndarray) else tuple(pattern)
    scale = (1.0 / (split * split * t * t)).astype(np.float32)
    aim_ = np.asarray(aim, dtype=np.float64)[:, None, None]
    target = np.ones_like(aim_)
    J = len(t)
    best_t = np.empty((C, R, 2))
    est = np.empty((C, R, 2))
    for d, edge in ((0, 2), (1, 3)):
        err = None
        for table_, factor in criteria:
            axes = np.maximum(ext_u + an * table_[row, ku, ratio, 0], ext_v + an * table_[row, kv, ratio, 1])
            e_ = (geo[:, :, d, None] + np.maximum(axes, ext_d + an * table_[row, kd, ratio, edge]) / 8.0) * scale
            e_ = e_ / (aim_ * factor)
            err = e_ if err is None else np.maximum(err, e_)
        over = err > target
        # The last candidate over the aim (-1: none); the next one meets it.
        last = np.where(over.any(axis=-1), J - 1 - over[..., ::-1].argmax(axis=-1), -1)
        j = np.minimum(last + 1, J - 1)
        e1 = np.take_along_axis(err, j[..., None], axis=-1)[..., 0]
        e0 = np.take_along_axis(err, np.maximum(last, 0)[..., None], axis=-1)[..., 0]
        # log-linear between the two: the estimate falls about as t^-2 (t^-1 at a crease)
        between = (last >= 0) & (last + 1 < J) & (e0 > e1)
        e0, e1s = np.where(between, e0, 2.0), np.where(between, np.maximum(e1, 1e-300), 1.0)
        f = np.where(between, np.log(e0 / target[..., 0]) / np.log(e0 / e1s), 1.0)
        f = np.clip(f, 0.0, 1.0)
        best_t[..., d] = np.where(last >= 0, t[np.maximum(last, 0)] * (t[j] / t[np.maximum(last, 0)]) ** f, t[0])
        est[..., d] = np.minimum(e1, 1.0) * aim_[..., 0]
    sq = np.sqrt(RATIOS)[None, :, None]
    nu = np.clip(np.ceil(best_t * sq - 1e-9), adaptive_topology.MIN_RATE, cell_cap)
    nv = np.clip(np.ceil(best_t / sq - 1e-9), adaptive_topology.MIN_RATE, cell_cap)
    flat = (nu * nv).reshape(C, -1)
    best = flat.argmin(axis=1)
    cell = np.arange(C)
    rates = np.stack([nu.reshape(C, -1)[cell, best], nv.reshape(C, -1)[cell, best]], axis=1).astype(np.int64)
    diag = np.where(best % 2 == 0, 1, -1).astype(np.int64)
    return rates, diag, est.reshape(C, -1)[cell, best]


def _measured_plan(settings, camera, patches, split, size, lin, M, tol, offscreen_scale, cell_cap, s, h, view,
                   bounds, apriori_v, apriori_o, patch_set=None):
    """Every cell's rates from its estimated error per triangle edge, the cheapest option that
    meets the tolerance: (rates, estimated error px, diagonals).

    Visible cells, at the tolerance: the undisplaced surface's screen second derivatives at
    ``measured_samples``' points (``screen_hessians``, exact), plus the pattern's curvature
    measured at each edge's own step (``pattern_second_differences``) foreshortened by the
    cell's largest |D pi T n|, plus the first-order terms of the displacement (bounded); or
    leaving the pattern to the shading (the undisplaced surface within the tolerance less
    'vis_cap'); or the a-priori ``apriori_v``.  Other cells, at ``offscreen_scale`` times the
    tolerance with the distance-based pixel size: the same estimate from the a-priori
    geometry bound, or the a-priori ``apriori_o``.  Where the pattern's detail is finer than
    its samples resolve, only the a-priori plans."""
    n = MEASURE_SAMPLES
    patches = tuple(int(k) for k in patches)
    m = measured_samples(patches, int(split), n, patch_set)
    W = camera.world_to_camera
    T = W[:3, :3] @ lin
    offset = W[:3, :3] @ M[:3, 3] + W[:3, 3]
    visible = view["visible"]
    C = len(visible)
    # The displaced surface at the samples, all of its second derivatives but the pattern's
    # own curvature along n (h_ab n, measured apart at each edge's step): p^ = p + h n,
    # p^_a = p_a + h_a n + h n_a, p^_ab - h_ab n = p_ab + h_a n_b + h_b n_a + h n_ab.
    amp = abs(float(settings.amplitude)) / float(size)
    d, du, dv = (amp * a[:, None] for a in pattern_at_samples(settings, patches, int(split), n, patch_set))
    nrm, nu, nv = m["n"], m["nu"], m["nv"]
    X, Guu, Guv, Gvv, depth = screen_hessians(
        camera, T, offset, m["g"] + d * nrm, m["gu"] + du * nrm + d * nu, m["gv"] + dv * nrm + d * nv,
        m["guu"] + 2 * du * nu + d * m["nuu"], m["guv"] + du * nv + dv * nu + d * m["nuv"],
        m["gvv"] + 2 * dv * nv + d * m["nvv"])
    grid = X.reshape(C, n, n, 2)
    spacing = np.maximum(np.linalg.norm(np.diff(grid, axis=1), axis=-1).max(axis=(1, 2)),
                         np.linalg.norm(np.diff(grid, axis=2), axis=-1).max(axis=(1, 2)))
    spacing = np.repeat(np.where(np.isfinite(spacing), spacing, 0.0), n * n)
    near = max(float(camera.clip_start), 1e-9)
    shifted = X + np.array([camera.width / 2 - camera.shift_px[0], camera.height / 2 - camera.shift_px[1]])
    in_frame = ((depth > near) & (shifted[:, 0] > -spacing) & (shifted[:, 0] < camera.width + spacing)
                & (shifted[:, 1] > -spacing) & (shifted[:, 1] < camera.height + spacing))
    # Only samples whose displaced surface faces the camera (within FACING_MARGIN) are seen.
    world = (m["g"] + d * nrm) @ lin.T + M[:3, 3]
    tangent_u, tangent_v = (m["gu"] + du * nrm + d * nu) @ lin.T, (m["gv"] + dv * nrm + d * nv) @ lin.T
    normal = np.cross(tangent_u, tangent_v) * np.sign(np.einsum("ij,ij->i", np.cross(m["gu"], m["gv"]) @ lin.T,
                                                               nrm @ np.linalg.inv(lin)))[:, None]
    to_cam = (np.broadcast_to(-camera.view_direction(), world.shape) if camera.kind == "ORTHO"
              else camera.position() - world)
    cos = np.einsum("ij,ij->i", normal, to_cam) / np.maximum(
        np.linalg.norm(normal, axis=1) * np.linalg.norm(to_cam, axis=1), 1e-300)
    seen = in_frame & (cos > -math.sin(FACING_MARGIN))
    geo = _ratio_errors(Guu, Guv, Gvv, C, seen) * SAMPLE_MARGIN  # (C, ratios, 2), 1/8 included

    table, row_of_axis, trusted = pattern_second_differences(settings, split,
                                                             _set(patch_set).pole_axes()[np.asarray(patches)])
    rows = row_of_axis[cells(patches, split)[0]] * split * split + np.arange(C) % (split * split)
    pattern = amp * PATTERN_MARGIN * table
    crease = _crease_rows(table)
    if crease[rows].any():
        most, _, _ = pattern_second_differences(settings, split, _set(patch_set).pole_axes()[np.asarray(patches)],
                                                quantile=PATTERN_QUANTILE)
        # crease rows: their quantile within AIM_CREASE, their max within AIM_MAX; the others
        # as before (their max within AIM: AIM_MAX is looser)
        most = np.where(crease[:, None, None, None], most * (AIM / AIM_CREASE), table)
        pattern = ((amp * PATTERN_MARGIN * most, 1.0), (pattern, AIM_MAX / AIM))
    sigma, cn, c1_off = view["sigma"], view["cn"], view["c1_off"]
    r = RATIOS[None, :]

    def first_order_off():
        """Off screen, what the displacement adds to the undisplaced surface's second
        derivatives apart from the pattern's own curvature along n (h_a n_b and h n_ab, bounded
        per sample as the a-priori plan bounds them), along each edge: (u, v, diagonal)."""
        xu, xuv, xv = (SAMPLE_MARGIN * (c1_off * sigma * (R - g)).max(axis=1)
                       for R, g in ((h["Ruu"], s["puu"]), (h["Ruv"], s["puv"]), (h["Rvv"], s["pvv"])))
        return xu[:, None] / r, xv[:, None] * r, xu[:, None] / r + 2 * xuv[:, None] + xv[:, None] * r

    never = 10 ** 9  # the rates of an option that must not be picked

    def cheapest(options):
        cost = np.stack([o[0][:, 0].astype(np.float64) * o[0][:, 1] for o in options])
        pick = cost.argmin(axis=0)
        return tuple(np.choose(pick[:, None] if i == 0 else pick, [o[i] for o in options]) for i in range(3))

    def sampled(mask, geo_, extra_, along_n_, aim):
        """``_sampled_rates`` for the cells of ``mask`` (the others: never picked)."""
        rates_, diag_, est_ = np.full((C, 2), never, dtype=np.int64), np.ones(C, dtype=np.int64), np.zeros(C)
        at = np.flatnonzero(mask)
        if trusted and len(at):
            rates_[at], diag_[at], est_[at] = _sampled_rates(geo_[at], pattern, rows[at], tuple(e[at] for e in extra_),
                                                             along_n_[at], np.full(len(at), aim), split, cell_cap)
        return rates_, est_, diag_

    # Visible cells.
    along_n = SAMPLE_MARGIN * np.where(seen.reshape(cn.shape), cn, 0.0).max(axis=1)
    none = np.zeros((C, len(RATIOS)))
    options = [sampled(visible, geo, (none, none, none), along_n, AIM * tol)]
    slack = AIM * tol - bounds["vis_cap"]
    if (slack > 0).any():
        # Leaving the pattern to the shading: the undisplaced surface's own error (the
        # pattern's whole effect is in the cap).
        _, Puu, Puv, Pvv, _ = screen_hessians(camera, T, offset, m["g"], m["gu"], m["gv"], m["guu"], m["guv"],
                                              m["gvv"])
        plain = _ratio_errors(Puu, Puv, Pvv, C, in_frame) * SAMPLE_MARGIN
        r_g, d_g, est_g = _measured_rates(plain, np.maximum(slack, 1e-9), split, cell_cap)
        options.append((np.where((slack > 0)[:, None], r_g, never), est_g + bounds["vis_cap"], d_g))
    options.append(apriori_v)
    vis = cheapest(options)

    # The other cells: the a-priori geometry bound as the undisplaced surface's, per ratio.
    (gu, guv, gv), _ = bounds["off_A"]
    gu, guv, gv = (a[:, None] * split * split for a in (gu, guv, gv))  # patch parameters
    geo_off = np.maximum(np.maximum(gu / r, gv * r), gu / r + 2 * guv + gv * r) / 8.0
    off = cheapest([sampled(~visible, np.stack([geo_off, geo_off], axis=-1), first_order_off(),
                            SAMPLE_MARGIN * (c1_off * sigma).max(axis=1), AIM * tol * offscreen_scale), apriori_o])
    return tuple(np.where(visible[:, None] if i == 0 else visible, vis[i], off[i]) for i in range(3))


def verify(plan_: Plan, settings: height.HeightSettings, camera: Camera, object_matrix=None, size: float = 1.0,
           triangles: int = 4096, seed: int = 0, max_rate: int = MAX_RATE, max_triangles: int = MAX_TRIANGLES) -> Plan:
    """Measure the twin ``plan_`` builds (``twin_error.lattice_errors``: ``triangles`` of its
    triangles, as many from each visible cell, seeded, against the exact p + h n on screen),
    refine once the visible cells whose measured maximum exceeds the tolerance (their rates
    times sqrt(max / tolerance): the error falls as the square of the triangles' width), and
    measure those again; the plan returned carries what was measured last (``Plan.measured``)."""
    from . import twin_error

    M = np.eye(4) if object_matrix is None else np.asarray(object_matrix, dtype=np.float64)

    def measure(p, cells):
        budget = max(1, int(round(triangles * cells.sum() / max(1, plan_.visible.sum()))))  # the same per cell
        e, patch, uv = twin_error.lattice_errors(settings, camera, p, M, size, budget, seed, cells)
        return e, cell_of(patch, uv)

    def cell_of(patch, uv):
        where = np.full(len(_set(plan_.patch_set)), -1, dtype=np.int64)
        where[np.asarray(plan_.patches)] = np.arange(len(plan_.patches))
        S = plan_.split
        i = np.minimum((uv[:, 0] * S).astype(np.int64), S - 1)
        j = np.minimum((uv[:, 1] * S).astype(np.int64), S - 1)
        return (where[patch] * S + j) * S + i

    e, cell = measure(plan_, plan_.visible)
    worst = np.zeros(len(plan_.rates))
    np.maximum.at(worst, cell, e)
    over = plan_.visible & (worst > plan_.tolerance_px)
    refined = plan_
    if over.any():
        factor = np.sqrt(np.maximum(worst / plan_.tolerance_px, 1.0))
        rates = np.where(over[:, None], np.ceil(plan_.rates * factor[:, None] - 1e-9), plan_.rates)
        cap = max(adaptive_topology.MIN_RATE, int(max_rate) // plan_.split)
        rates = np.clip(rates, adaptive_topology.MIN_RATE, cap).astype(np.int64)
        refined = _finish(plan_.patches, plan_.split, rates, plan_.visible, np.maximum(plan_.bound_px, worst),
                          plan_.saturated, plan_.tolerance_px, plan_.offscreen_scale, max_triangles, plan_.diagonals,
                          plan_.patch_set)
        # The refined cells measured again (their budget's share), the others' samples kept
        # (the lattice a cell is sampled on changes only with its own rates).
        e_again, _ = measure(refined, over)
        e = np.concatenate([e[~over[cell]], e_again])
    refined.measured = {"p99_px": float(np.percentile(e, 99)) if len(e) else 0.0,
                        "max_px": float(e.max()) if len(e) else 0.0, "samples": int(len(e)),
                        "refined_cells": int(over.sum())}
    return refined


def _finish(patches, split, rates, visible, bound, saturated, tol, offscreen_scale, max_triangles,
            diagonals=None, patch_set=None) -> Plan:
    collapsed = cell_collapsed(patches, split, patch_set)
    edge_rates = adaptive_topology.edge_rates_for(rates, cell_edges(patches, split, patch_set), collapsed)
    vertices, faces, triangles = adaptive_topology.counts(rates, edge_rates, collapsed)
    if triangles > max_triangles:
        raise PlanTooLarge(
            f"the adaptive twin would need {triangles:,} triangles at this pixel size (limit "
            f"{max_triangles:,}); raise the pixel size or move the camera back")
    return Plan(patches=patches, split=split, rates=rates, edge_rates=edge_rates, visible=np.asarray(visible, dtype=bool),
                bound_px=np.asarray(bound, dtype=np.float64), saturated=np.asarray(saturated, dtype=bool),
                tolerance_px=tol, offscreen_scale=float(offscreen_scale), triangles=triangles,
                vertices=vertices, faces=faces, collapsed=collapsed, patch_set=patch_set,
                diagonals=None if diagonals is None else np.asarray(diagonals, dtype=np.int64))


def union(plans, max_triangles: int = MAX_TRIANGLES) -> Plan:
    """One plan good for every frame of a range: per patch the largest rates of the plans."""
    plans = list(plans)
    if not plans:
        raise ValueError("no plans to combine")
    first = plans[0]
    for p in plans[1:]:
        if p.patches != first.patches or p.split != first.split or _set(p.patch_set) is not _set(first.patch_set):
            raise ValueError("plans of different patch sets cannot be combined")
    rates = np.max([p.rates for p in plans], axis=0)
    visible = np.any([p.visible for p in plans], axis=0)
    bound = np.max([p.bound_px for p in plans], axis=0)
    saturated = np.any([p.saturated for p in plans], axis=0)
    out = _finish(first.patches, first.split, rates, visible, bound, saturated, first.tolerance_px,
                  first.offscreen_scale, max_triangles, first.diagonals, first.patch_set)  # one pattern: the first's choice
    measured = [p.measured for p in plans if p.measured is not None]
    if len(measured) == len(plans):
        # Each frame's twin as verified; the union's is finer in every cell, so these are its worst.
        out.measured = {"p99_px": max(m["p99_px"] for m in measured), "max_px": max(m["max_px"] for m in measured),
                        "samples": sum(int(m["samples"]) for m in measured),
                        "refined_cells": sum(int(m.get("refined_cells", 0)) for m in measured)}
    return out


def from_cell_rates(rates, split: int, patches=None, visible=None, max_triangles: int = MAX_TRIANGLES,
                    settings: height.HeightSettings | None = None, patch_set=None) -> Plan:
    """A plan with given interior rates per cell ((C, 2), or (C,) for both axes; cells as in
    ``cells``), edges agreed as ``plan`` agrees them; no error bound (0).  For measurements
    (``scripts/adaptive.py --measured-cells``), ``uniform`` and tests.  With ``settings``, quads split along the
    diagonals ``plan`` would choose for that pattern (else all +1).  ``patch_set``: as ``plan``'s."""
    patches = tuple(int(k) for k in (range(len(_set(patch_set))) if patches is None else patches))
    split = int(split)
    C = len(patches) * split * split
    rates = np.asarray(rates, dtype=np.int64)
    rates = np.stack([rates, rates], axis=1) if rates.ndim == 1 else rates.reshape(-1, 2)
    if len(rates) != C:
        raise ValueError(f"{len(patches)} patches at split {split} have {C} cells, got {len(rates)} rates")
    rates = np.maximum(rates, adaptive_topology.MIN_RATE)
    visible = np.ones(C, bool) if visible is None else np.asarray(visible, dtype=bool)
    return _finish(patches, split, rates, visible, np.zeros(C), np.zeros(C, bool), 0.0, 1.0, max_triangles,
                   None if settings is None else diagonals(settings, rates), patch_set)


def uniform(resolution: int, patches=None, settings: height.HeightSettings | None = None, patch_set=None) -> Plan:
    """The plan of a uniform twin (every rate ``resolution``), for comparisons; with
    ``settings``, its quads split along the diagonals ``plan`` would choose (the uniform twin
    itself, ``mesh.build.teapot_mesh``, keeps Blender's default, +1)."""
    patches = tuple(int(k) for k in (range(len(_set(patch_set))) if patches is None else patches))
    return from_cell_rates(np.full(len(patches), int(resolution)), 1, patches, max_triangles=10 ** 12, settings=settings,
                           patch_set=patch_set)


def cycles_dice_count(camera: Camera, object_matrix=None, size: float = 1.0, base_resolution: int = 16,
                      dicing_rate: float = 1.0, offscreen_scale: float = OFFSCREEN_SCALE, patches=None,
                      patch_set=None) -> int:
    """Triangles Cycles' adaptive subdivision would dice a uniform teapot mesh of
    ``base_resolution`` segments into, by its rule: each base quad's sides split into segments of
    ``dicing_rate`` pixels on screen (the longer of two opposite sides sets the quad's count
    along them), ``offscreen_scale`` times that outside the frame (and f / distance for a point
    behind the camera), two triangles per diced quad.  The sides are straight between the
    base vertices on the undisplaced surface (what Cycles measures), so this is the count, not a
    render of it."""
    ps = _set(patch_set)
    patches = tuple(int(k) for k in (range(len(ps)) if patches is None else patches))
    M = np.eye(4) if object_matrix is None else np.asarray(object_matrix, dtype=np.float64)
    r = int(base_resolution)
    t = np.linspace(0.0, 1.0, r + 1)
    gu, gv = np.meshgrid(t, t)
    k = np.repeat(np.asarray(patches), gu.size)
    d = ps.evaluate_patch_points(k, np.tile(gu.ravel(), len(patches)), np.tile(gv.ravel(), len(patches)))
    world = (d["position"] * float(size)) @ M[:3, :3].T + M[:3, 3]
    x, y, depth = camera.project(world)
    near = max(float(camera.clip_start), 1e-9)
    if camera.kind == "ORTHO":
        per_unit = np.full(depth.shape, camera.ortho_px_per_unit)
    else:
        per_unit = camera.focal_px / np.maximum(np.linalg.norm(world - camera.position(), axis=-1), near)
    shape = (len(patches), r + 1, r + 1)
    x, y, depth, per_unit = (a.reshape(shape) for a in (x, y, depth, per_unit))
    world = world.reshape(shape + (3,))
    front = depth > near

    def side(sl_a, sl_b):
        """Screen length of the sides between the grid points sl_a and sl_b (behind the camera:
        the world length at the distance's pixels per unit)."""
        on_screen = np.hypot(x[sl_a] - x[sl_b], y[sl_a] - y[sl_b])
        far = np.linalg.norm(world[sl_a] - world[sl_b], axis=-1) * np.maximum(per_unit[sl_a], per_unit[sl_b])
        return np.where(front[sl_a] & front[sl_b], on_screen, far)

    su = side((slice(None), slice(None), slice(1, None)), (slice(None), slice(None), slice(None, -1)))  # along u
    sv = side((slice(None), slice(1, None), slice(None)), (slice(None), slice(None, -1), slice(None)))  # along v
    len_u = np.maximum(su[:, :-1, :], su[:, 1:, :])  # (K, r, r): the quad's two u sides
    len_v = np.maximum(sv[:, :, :-1], sv[:, :, 1:])
    inside = front & (x >= 0) & (x <= camera.width) & (y >= 0) & (y <= camera.height)
    quad_in = inside[:, :-1, :-1] | inside[:, 1:, :-1] | inside[:, :-1, 1:] | inside[:, 1:, 1:]
    rate = np.where(quad_in, float(dicing_rate), float(dicing_rate) * float(offscreen_scale))
    n_u = np.maximum(1, np.ceil(len_u / rate - 1e-9))
    n_v = np.maximum(1, np.ceil(len_v / rate - 1e-9))
    return int(2 * (n_u * n_v).sum())


__all__ = ["Camera", "Plan", "PlanTooLarge", "plan", "union", "uniform", "from_cell_rates", "diagonals", "pattern_bounds", "OFFSCREEN_SCALE",
           "MAX_RATE", "MAX_TRIANGLES"]


def clear_caches() -> None:
    """Forget every table the planner memoises (pattern bounds, cell samples, second
    differences, candidate grids), so that the next plan costs what a session's first does."""
    for value in list(globals().values()):
        if callable(getattr(value, "cache_clear", None)):
            value.cache_clear()
