"""Crack-free variable-rate meshing of Bezier patches (pure numpy, no bpy).

Each patch k has an interior rate (n_u, n_v) >= 2 and one rate per edge ('u0', 'u1', 'v0',
'v1'; 'v0' is the edge v = 0, along u).  Its vertices are
* a boundary loop, counter-clockwise in (u, v): edge v0 at u = i / e_v0 (v = 0), then u1 at
  v = i / e_u1, v1 at u = (e_v1 - i) / e_v1, u0 at v = (e_u0 - i) / e_u0 (each edge starts at
  its first corner; corners are stored once);
* an inner grid at (i / n_u, j / n_v), 1 <= i <= n_u - 1, 1 <= j <= n_v - 1, meshed as quads.
Between the loop and the inner grid's outer ring, each side has a transition strip: the two
polylines are zipped by merging their segment midpoints, which makes the triangles
(A_k, A_k+1, B_j) and (A_k, B_j+1, B_j), counter-clockwise like the quads.  Where two segments'
midpoints tie (the strip's rows line up, as they do all along a side whose edge rate equals the
interior rate) their two triangles are one quad, stored from the corner that makes Blender cut
it along the cell's diagonal (below); fewer faces and corners for the same triangles.

Two patches sharing an edge give it the same edge rate, so both place vertices at the same
parameters i / e (the set is symmetric under t -> 1 - t, so a reversed neighbour matches too):
no T-junctions.  With the edge rate >= the patch's interior rate along it, no strip triangle
is wider along the edge than an interior cell (the midpoint merge keeps every triangle within
max(1/e, 1/n)); that is what ``core.planner``'s bound assumes.

A collapsed edge (the teapot's knob top and bottom centre) gets the interior rate; the strip's
triangles with two vertices on it (zero area in space) are dropped, so its points stay as in
``mesh_topology`` (one per u, some loose).

Each cell's quads have one diagonal, ``core.planner``'s choice (the one along the pattern's
crests errs less).  A quad is stored from corner 0 and cut along corner 0 to 2: diagonal +1
(the default) starts quads at (i, j), so they split along +u+v; diagonal -1 starts them at
(i+1, j), so they split along -u+v.  By default (``quads=False``) every quad is written as its
two triangles along that cut.  As quads, Blender (and so Cycles) would cut them there too,
except where the displaced quad folds (its two halves facing opposite ways), which Blender cuts
along 1-3: where p + h n folds over itself that undoes the planned cut (on the comparison camera's a-priori
plan at 1 px: 4,393 of 77,032 quads, and the twin's p99 screen error 0.321 px against 0.158 px
as triangles).
``quads=True`` keeps them (a uniform twin's as Blender triangulates it, for comparisons).

Local vertex order: boundary loop, then inner grid row by row (u fastest); patches follow
each other.  Arrays are int32 like ``mesh_topology``'s.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import bezier, mesh_topology
from .byte_cache import ByteCache
from .mesh_topology import ElementCounts

INDEX = np.int32
EDGES = ("u0", "u1", "v0", "v1")  # column order of edge-rate arrays
MIN_RATE = 2  # interior rate floor: the inner grid needs one row and column of its own
# Boundary sides in loop order, with the interior rate they run along ('u' or 'v').
_SIDES = (("v0", 0), ("u1", 1), ("v1", 0), ("u0", 1))
# The diagonal a side's strip quads (where its two rows line up) split along when ties in the
# zip go to the boundary first (from A_i+1 to the ring vertex at A_i's parameter; see _patch).
_STRIP_DIAGONAL = {"v0": -1, "u1": 1, "v1": -1, "u0": 1}
# Boundary vertices of one patch within 2^-WELD_BITS in u and v are one vertex (``build``); two
# distinct ones are at least 1 / (16 cells x 512 segments) ~ 1.2e-4 apart, 2^-24 ~ 6e-8.
WELD_BITS = 24
# Unsigned integers as wide as a row, for gathering rows (``corner_values``) as single words.
_ROW_VIEWS = {4: np.uint32, 8: np.uint64}


class InnerGrids(NamedTuple):
    """Per cell (arrays over the cells): the patch id, the rectangle origin (C, 2) + scale [0, 1]^2,
    the interior rates (C, 2) and the vertex its inner grid starts at."""

    patch: np.ndarray
    origin: np.ndarray
    scale: np.ndarray
    rates: np.ndarray
    start: np.ndarray


@dataclass(frozen=True)
class AdaptiveTopology(ElementCounts):
    """All patches' faces and edges; the interface ``mesh.build`` writes from (like
    MeshTopology's)."""

    rates: np.ndarray  # (K, 2) interior (n_u, n_v)
    edge_rates: np.ndarray  # (K, 4) per EDGES
    collapsed: tuple  # per patch: its collapsed edge or None
    vertex_uv: np.ndarray  # (V, 2) float64 (u, v) of every vertex
    vertex_patch: np.ndarray  # (V,) position of the vertex's patch in the patch list
    corner_verts: np.ndarray  # (C,) int32
    corner_edges: np.ndarray  # (C,) int32
    edge_verts: np.ndarray  # (E, 2) int32
    loop_starts: np.ndarray  # (F,) int32
    face_patch: np.ndarray  # (F,) int32
    patch_vertex_starts: np.ndarray  # (K+1,)
    # Per cell: its patch's position, its rectangle origin + scale [0, 1]^2, and the vertex its
    # inner grid starts at (the grid's (n_u - 1)(n_v - 1) vertices follow, row by row).
    cell_patch: np.ndarray  # (C,)
    cell_origin: np.ndarray  # (C, 2)
    cell_scale: np.ndarray  # (C,)
    cell_inner_start: np.ndarray  # (C,)
    # Each vertex's u and v as indices among its patch's distinct ones (``patch_lattice``: per
    # patch position, its vertices' distinct u and distinct v, sorted), for ``point_runs``.
    vertex_lattice: np.ndarray  # (V, 2) int32
    patch_lattice: tuple

    @property
    def vertex_count(self) -> int:
        return len(self.vertex_uv)

    @property
    def triangle_count(self) -> int:
        return self.corner_count - 2 * self.face_count

    def inner_grids(self, patch_ids) -> InnerGrids:
        """The cells' inner grids, ``patch_ids`` giving each patch position's id (for
        ``mesh.build.point_arrays``)."""
        return InnerGrids(np.asarray(patch_ids)[self.cell_patch], self.cell_origin, self.cell_scale, self.rates,
                          self.cell_inner_start)

    def point_runs(self, rows=slice(None)) -> list[tuple[int, int, bezier.Lattice]]:
        """The vertices ``rows`` (a slice or ascending indices) in runs of one patch, as
        ``teapot.evaluate_patch_points`` takes them: (start, stop) counted in ``rows``, and the
        run's ``bezier.Lattice`` (only the parameters its vertices use), with no sorting: the
        distinct parameters were found once, when the patch was meshed."""
        patch = self.vertex_patch[rows]
        index = self.vertex_lattice[rows]
        bounds = [0, *(np.flatnonzero(patch[1:] != patch[:-1]) + 1).tolist(), len(patch)]
        sizes = np.diff(self.patch_vertex_starts)
        out = []
        for a, b in zip(bounds[:-1], bounds[1:]):
            k = int(patch[a])
            points = bezier.Lattice(*self.patch_lattice[k], index[a:b, 0], index[a:b, 1])
            out.append((a, b, points if b - a == sizes[k] else points.compacted()))  # a whole patch uses all
        return out

    def corner_values(self, vertex_values: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Per-corner copy of a per-vertex array (V, ...) (``MeshTopology.corner_values``'s role;
        here the UV map is per vertex, not per shared grid point)."""
        values = np.ascontiguousarray(vertex_values)
        row = values.itemsize * int(np.prod(values.shape[1:], dtype=np.int64))
        if values.ndim > 1 and row in _ROW_VIEWS:  # rows gathered as one word each: 5x faster
            words = values.view(_ROW_VIEWS[row]).reshape(-1)[self.corner_verts]
            values = words.view(values.dtype).reshape((-1,) + values.shape[1:])
        else:
            values = values[self.corner_verts]
        if out is not None:
            out[...] = values
            return out
        return values


def check_rates(rates, edge_rates, collapsed) -> tuple[np.ndarray, np.ndarray, tuple]:
    rates = np.asarray(rates, dtype=np.int64).reshape(-1, 2)
    edge_rates = np.asarray(edge_rates, dtype=np.int64).reshape(-1, 4)
    collapsed = tuple(collapsed)
    if len(rates) != len(edge_rates) or len(rates) != len(collapsed) or not len(rates):
        raise ValueError("rates, edge rates and collapsed edges need one entry per patch")
    if rates.min() < MIN_RATE:
        raise ValueError(f"interior rates must be at least {MIN_RATE}")
    if edge_rates.min() < 1:
        raise ValueError("edge rates must be at least 1")
    for edge in collapsed:
        if edge is not None and edge not in EDGES:
            raise ValueError(f"unknown collapsed edge {edge!r}")
    return rates, edge_rates, collapsed


def _strip_midpoints(m: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint parameters of a strip's m boundary segments and of its inner ring's n - 2 (the
    ring of an interior rate n runs from 1 / n to (n - 1) / n); ties are exact float equalities
    of these same expressions, in ``_patch`` and in ``_strip_quads`` alike."""
    return (np.arange(m) + 0.5) / m, (np.arange(n - 2) + 1.5) / n


@functools.lru_cache(maxsize=4096)
def _strip_quads(m: int, n: int) -> int:
    """How many quads a strip of edge rate m and interior rate n has (its midpoint ties)."""
    mid_a, mid_b = _strip_midpoints(m, n)
    return int(np.isin(mid_b, mid_a).sum())


def counts(rates, edge_rates, collapsed, quads: bool = False) -> tuple[int, int, int]:
    """(vertices, faces, triangles) of the whole mesh (``quads`` as ``build``'s) without building
    it, as array arithmetic over the patches: each has its edge rates' boundary vertices and its
    (n_u - 1)(n_v - 1) inner grid, (n_u - 2)(n_v - 2) grid quads, and per side a strip of
    (n - 2) + m triangles (m: the side's edge rate, 0 where it is collapsed), of which ``quads``
    pairs the midpoint ties (``_strip_quads``).  Arrays, not a loop over the cells: a loop takes
    15 ms for the 512 cells of the comparison camera's a-priori plan, and every plan and every
    stored plan read back counts."""
    rates, edge_rates, collapsed = check_rates(rates, edge_rates, collapsed)
    inner = (rates[:, 0] - 1) * (rates[:, 1] - 1)
    grid_quads = (rates[:, 0] - 2) * (rates[:, 1] - 2)
    strip = np.zeros(len(rates), dtype=np.int64)
    paired = 0
    for side, axis in _SIDES:
        n = rates[:, axis]
        m = np.where([c != side for c in collapsed], edge_rates[:, EDGES.index(side)], 0)
        strip += (n - 2) + m
        if quads:  # per distinct (edge rate, interior rate); a collapsed side (m = 0 here) has none
            pairs, where = np.unique(np.stack([m, n], axis=1), axis=0, return_inverse=True)
            per_pair = np.array([_strip_quads(int(a), int(b)) if a else 0 for a, b in pairs.tolist()], dtype=np.int64)
            paired += int(per_pair[where.reshape(-1)].sum())
    grid_quads, strip = int(grid_quads.sum()), int(strip.sum())
    triangles = 2 * grid_quads + strip
    faces = grid_quads + strip - paired if quads else triangles
    return int(edge_rates.sum() + inner.sum()), faces, triangles


def _patch(nu: int, nv: int, e: dict, collapsed, diagonal: int = 1):
    """One patch: (uv (v, 2), triangles (t, 3), quads (q, 4)) in local vertex indices; quads
    start at the corner their ``diagonal`` (+1 or -1, see the module docstring) splits from.
    Assembled from cached parts (each side's parameters and strip, the inner grid and its
    quads): a new combination of rates costs a few array operations, not a meshing."""
    # Boundary loop, then the inner grid.
    uv_parts, side_start = [], {}
    start = 0
    for side, _ in _SIDES:
        uv_parts.append(_side_uv(side, e[side]))
        side_start[side] = start
        start += e[side]
    nb = start
    inner_uv, quads, ring = _inner(nu, nv, diagonal)
    uv = np.concatenate(uv_parts + [inner_uv])
    tris, strip_quads = [], [quads + nb]
    order = [s for s, _ in _SIDES]
    for idx, (side, axis) in enumerate(_SIDES):
        m, n = e[side], (nu, nv)[axis]
        nxt = order[(idx + 1) % 4]
        # The strip's vertices: its boundary segment's m + 1 (the next side's first closes it),
        # then the inner ring side's n - 1.
        ends = np.empty(m + n, dtype=np.int64)
        ends[:m] = np.arange(side_start[side], side_start[side] + m)
        ends[m] = side_start[nxt]
        ends[m + 1:] = ring[side] + nb
        tri, quad = _strip(m, n, _STRIP_DIAGONAL[side] != diagonal, side == collapsed)
        tris.append(ends[tri])
        strip_quads.append(ends[quad])
    return uv, np.concatenate(tris), np.concatenate(strip_quads)


@functools.lru_cache(maxsize=4096)
def _side_uv(side: str, m: int) -> np.ndarray:
    """(u, v) of a boundary side's m vertices, from its first corner on (read-only)."""
    t = np.arange(m, dtype=np.float64) / m
    r = (m - np.arange(m, dtype=np.float64)) / m  # the same floats as i / m, reversed
    side_uv = {"v0": (t, 0.0), "u1": (1.0, t), "v1": (r, 1.0), "u0": (0.0, r)}[side]
    out = np.stack(np.broadcast_arrays(*side_uv), axis=-1)
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=1024)
def _inner(nu: int, nv: int, diagonal: int):
    """The inner grid of interior rates (nu, nv): its (u, v), its quads and the inner ring's four
    sides (in the boundary's direction of travel), in indices from the grid's first vertex."""
    iu = np.arange(1, nu)
    jv = np.arange(1, nv)
    gu, gv = np.meshgrid(iu / nu, jv / nv)
    uv = np.stack([gu.ravel(), gv.ravel()], axis=-1)

    def inner(i, j):
        return (j - 1) * (nu - 1) + (i - 1)

    # Interior quads (i, j)-(i+1, j)-(i+1, j+1)-(i, j+1), i, j in 1..n-2.
    qj, qi = np.meshgrid(np.arange(1, nv - 1), np.arange(1, nu - 1), indexing="ij")
    qi, qj = qi.ravel(), qj.ravel()
    quads = np.stack([inner(qi, qj), inner(qi + 1, qj), inner(qi + 1, qj + 1), inner(qi, qj + 1)], axis=1)
    if diagonal < 0:
        quads = quads[:, [1, 2, 3, 0]]  # the same quad, counter-clockwise, from (i + 1, j)
    ring = {
        "v0": inner(iu, np.ones_like(iu)),
        "u1": inner(np.full_like(jv, nu - 1), jv),
        "v1": inner(iu[::-1], np.full_like(iu, nv - 1)),
        "u0": inner(np.ones_like(jv), jv[::-1]),
    }
    for a in (uv, quads, *ring.values()):
        a.setflags(write=False)
    return uv, quads, ring


@functools.lru_cache(maxsize=4096)
def _strip(m: int, n: int, ring_first: bool, collapsed: bool):
    """One side's transition strip between its m boundary segments (strip vertices 0..m) and the
    inner ring's n - 2 (strip vertices m + 1 .. m + n - 1): (triangles (t, 3), quads (q, 4)) in
    those strip indices (read-only).  The two polylines are zipped by merging their segments'
    midpoints; ties (where the rows line up) pair a boundary step with a ring step into a quad,
    whose cut is the cell's diagonal when the boundary goes first on sides whose
    _STRIP_DIAGONAL it is, the inner ring first on the others (``ring_first``).  A collapsed
    side keeps only the triangles with one corner on it (the others have zero area)."""
    outer = np.arange(m + 1)
    b = m + 1 + np.arange(n - 1)
    mid_a, mid_b = _strip_midpoints(m, n)
    tie = np.concatenate([np.full(m, int(ring_first)), np.full(n - 2, int(not ring_first))])
    mids = np.concatenate([mid_a, mid_b])
    # Where the rows do not line up, every step of the zip leans the way of the cell's diagonal
    # (the boundary's steps a third of a segment earlier, or later where the ring goes first):
    # a zip by midpoints alone leans either way, and a triangle leaning across the pattern's
    # crests errs like the other diagonal (up to 2.8 times the cell's estimate in the close-up).
    # Tied midpoints (the quads) keep their exact values.
    untied = ~np.isin(mid_a, mid_b)
    lean = np.concatenate([np.where(untied, (1.0 if ring_first else -1.0) / (2.0 * max(m, n)), 0.0),
                           np.zeros(n - 2)])
    events = np.lexsort((tie, mids + lean))
    is_a = events < m
    i_before = np.cumsum(is_a) - is_a  # A steps taken before each event
    j_before = np.cumsum(~is_a) - (~is_a)
    a_tri = np.stack([outer[i_before], outer[i_before + 1], b[j_before]], axis=1)
    b_tri = np.stack([outer[i_before], b[np.minimum(j_before + 1, n - 2)], b[j_before]], axis=1)
    tri = np.where(is_a[:, None], a_tri, b_tri)
    if collapsed:
        tri, quads = tri[~is_a], np.zeros((0, 4), dtype=np.int64)  # two corners at the pole: zero area in space
    else:
        sorted_mids = mids[events]
        first = np.flatnonzero(sorted_mids[1:] == sorted_mids[:-1])  # a tied pair starts here
        i, j = i_before[first], j_before[first]
        a_first = is_a[first][:, None]
        # Boundary first: (A_i+1, B_j+1, B_j, A_i), cut A_i+1 - B_j; ring first: (A_i, A_i+1,
        # B_j+1, B_j), cut A_i - B_j+1 (each the diagonal its two triangles share).
        quads = np.where(a_first, np.stack([outer[i + 1], b[j + 1], b[j], outer[i]], axis=1),
                         np.stack([outer[i], outer[i + 1], b[j + 1], b[j]], axis=1))
        paired = np.zeros(len(events), dtype=bool)
        paired[first] = paired[first + 1] = True
        tri = tri[~paired]
    tri, quads = np.ascontiguousarray(tri), np.ascontiguousarray(quads)
    tri.setflags(write=False)
    quads.setflags(write=False)
    return tri, quads


# Each patch's cells, meshed and welded (``_welded_cells``), are kept for the next build
# (``build``): a rebuild of the same plan reuses all of them, a re-plan after a camera move most.
# Bounded by bytes: a patch's arrays take from a few kB to 40 MB (512 x 512 segments).
PIECE_CACHE_BYTES = 256 << 20
_pieces = ByteCache(PIECE_CACHE_BYTES)


def build(rates, edge_rates, collapsed, cell_patch=None, origin=None, scale=None,
          diagonals=None, quads: bool = False) -> AdaptiveTopology:
    """The mesh topology of len(rates) cells: interior rates (C, 2), edge rates (C, 4) per
    EDGES, and per cell its collapsed edge or None.  A cell is a patch (the default) or the
    rectangle ``origin + scale [0, 1]^2`` of patch position ``cell_patch``: its vertices get
    the patch's (u, v), and vertices of one patch at the same (u, v) (where its cells meet)
    are welded (to within rounding: ``WELD_BITS``), so a patch stays one connected grid.

    Each run of cells of one patch is meshed on its own (``_welded_cells``: patches share no
    vertices) and kept (``PIECE_CACHE_BYTES``); the runs are then joined with index offsets,
    as ``mesh_topology.build`` joins its patches: vertices, corners and faces run patch after
    patch, and so do edges (each patch's cells' inner edges, then its welded loop edges).
    ``diagonals``: per cell +1 or -1, the diagonal its quads split along (default all +1).
    ``quads``: keep quads as quads (see the module docstring; default: their two triangles)."""
    rates, edge_rates, collapsed = check_rates(rates, edge_rates, collapsed)
    C = len(rates)
    diagonals = np.ones(C, dtype=np.int64) if diagonals is None else np.asarray(diagonals, dtype=np.int64)
    if diagonals.shape != (C,) or not np.isin(diagonals, (-1, 1)).all():
        raise ValueError("diagonals need one entry per cell, each +1 or -1")
    cell_patch = np.arange(C) if cell_patch is None else np.asarray(cell_patch, dtype=np.int64)
    origin = np.zeros((C, 2)) if origin is None else np.asarray(origin, dtype=np.float64)
    scale = np.ones(C) if scale is None else np.broadcast_to(np.asarray(scale, dtype=np.float64), (C,))
    bounds = [0, *(np.flatnonzero(cell_patch[1:] != cell_patch[:-1]) + 1).tolist(), C]
    runs = list(zip(bounds[:-1], bounds[1:]))
    keys = [(rates[a:b].tobytes(), edge_rates[a:b].tobytes(), collapsed[a:b], origin[a:b].tobytes(),
             scale[a:b].tobytes(), diagonals[a:b].tobytes(), bool(quads)) for a, b in runs]
    pieces = [_pieces.get(key) for key in keys]
    missing = [r for r, piece in enumerate(pieces) if piece is None]
    if missing:  # meshed together (one pass of array operations, not one per patch), then split
        cells = np.concatenate([np.arange(*runs[r]) for r in missing])
        run_of_cell = np.repeat(np.arange(len(missing)), [runs[r][1] - runs[r][0] for r in missing])
        together = _welded_cells(rates[cells], edge_rates[cells], tuple(collapsed[c] for c in cells.tolist()),
                                 run_of_cell, origin[cells], scale[cells], diagonals[cells], quads)
        for r, piece in zip(missing, _split(together, len(missing))):
            pieces[r] = piece
            _pieces.put(keys[r], piece, _frozen_bytes(piece))
    return _joined(pieces, cell_patch[bounds[:-1]], rates, edge_rates, collapsed, cell_patch, origin, scale)


def _split(topo: AdaptiveTopology, n: int) -> list[AdaptiveTopology]:
    """``topo`` of cells of n patches (positions 0..n-1, each one run of cells, its edges one run
    too: ``_welded_cells``' order) as n one-patch topologies in their own indices."""
    v = topo.patch_vertex_starts
    f = np.searchsorted(topo.face_patch, np.arange(n + 1))
    c = np.append(topo.loop_starts, topo.corner_count)[f]
    e = np.searchsorted(topo.vertex_patch[topo.edge_verts[:, 0]], np.arange(n + 1))
    cell = np.searchsorted(topo.cell_patch, np.arange(n + 1))
    out = []
    for k in range(n):
        v0, c0, e0, f0, k0 = int(v[k]), int(c[k]), int(e[k]), int(f[k]), int(cell[k])
        v1, c1, e1, f1, k1 = int(v[k + 1]), int(c[k + 1]), int(e[k + 1]), int(f[k + 1]), int(cell[k + 1])
        out.append(AdaptiveTopology(
            rates=topo.rates[k0:k1], edge_rates=topo.edge_rates[k0:k1], collapsed=topo.collapsed[k0:k1],
            vertex_uv=topo.vertex_uv[v0:v1].copy(), vertex_patch=np.zeros(v1 - v0, dtype=INDEX),
            corner_verts=topo.corner_verts[c0:c1] - INDEX(v0), corner_edges=topo.corner_edges[c0:c1] - INDEX(e0),
            edge_verts=topo.edge_verts[e0:e1] - INDEX(v0), loop_starts=topo.loop_starts[f0:f1] - INDEX(c0),
            face_patch=np.zeros(f1 - f0, dtype=INDEX), patch_vertex_starts=np.array([0, v1 - v0]),
            cell_patch=np.zeros(k1 - k0, dtype=np.int64), cell_origin=topo.cell_origin[k0:k1].copy(),
            cell_scale=topo.cell_scale[k0:k1].copy(), cell_inner_start=topo.cell_inner_start[k0:k1] - v0,
            vertex_lattice=topo.vertex_lattice[v0:v1].copy(), patch_lattice=topo.patch_lattice[k:k + 1]))
    return out


def _frozen_bytes(topo: AdaptiveTopology) -> int:
    """Make ``topo``'s arrays read-only (it is cached); their bytes."""
    total = 0
    values = list(vars(topo).values())
    while values:
        value = values.pop()
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
            total += value.nbytes
        elif isinstance(value, tuple):  # patch_lattice: arrays in tuples
            values.extend(value)
    return total


def _joined(pieces, positions, rates, edge_rates, collapsed, cell_patch, origin, scale) -> AdaptiveTopology:
    """One topology of patches' ``pieces`` (each patch position ``positions``' cells), with
    each piece's vertex, corner and edge indices offset by those of the pieces before it."""
    counts = [p.vertex_count for p in pieces]
    if sum(counts) > np.iinfo(INDEX).max // 4:
        raise ValueError("mesh too large for 32-bit indices")
    corner_verts, corner_edges, edge_verts, loop_starts, at = mesh_topology.joined(pieces, counts)
    vp = np.repeat(positions, counts).astype(INDEX)
    return AdaptiveTopology(
        rates=rates, edge_rates=edge_rates, collapsed=collapsed, vertex_uv=np.concatenate([p.vertex_uv for p in pieces]),
        vertex_patch=vp, corner_verts=corner_verts, corner_edges=corner_edges, edge_verts=edge_verts,
        loop_starts=loop_starts, face_patch=np.repeat(positions, np.diff(at[:, 3])).astype(INDEX),
        patch_vertex_starts=np.searchsorted(vp, np.arange(int(vp.max()) + 2)),
        cell_patch=cell_patch, cell_origin=origin, cell_scale=np.array(scale),
        cell_inner_start=np.concatenate([p.cell_inner_start + v0 for p, v0 in zip(pieces, at[:-1, 0].tolist())]),
        vertex_lattice=np.concatenate([p.vertex_lattice for p in pieces]),
        patch_lattice=tuple(lattice for p in pieces for lattice in p.patch_lattice))


def _welded_cells(rates, edge_rates, collapsed, cell_patch, origin, scale, diagonals, quads) -> AdaptiveTopology:
    """``build`` of checked per-cell arrays in one go: one cached template per distinct (rates,
    edge rates, collapsed edge, diagonal), tiled with offsets; only boundary-loop vertices and
    the edges between them (the few that cells can share) are searched for duplicates, and only
    the corners and edges that name them are looked up: the inner grids' vertices and edges get
    their indices by an offset per cell."""
    tiles = _tiles(rates, edge_rates, collapsed, diagonals, quads)
    _check_index_range(tiles)
    verts = _weld_vertices(tiles, cell_patch, origin, scale)
    corner_verts = _mesh_vertices(tiles, verts, "corners", tiles.count("corners"), "corners_on_loop")
    edge_verts, corner_edges = _weld_edges(tiles, verts)
    edge_verts, corner_edges = _edges_by_patch(edge_verts, corner_edges, verts.patch)
    if quads:
        loop_starts = _starts(tiles.tiled("sizes")).astype(INDEX)
    else:  # every face a triangle
        loop_starts = np.arange(0, 3 * int(tiles.count("sizes").sum()), 3, dtype=INDEX)
    vp = verts.patch
    vertex_starts = np.searchsorted(vp, np.arange(int(vp.max()) + 2))
    return AdaptiveTopology(
        rates=rates, edge_rates=edge_rates, collapsed=collapsed, vertex_uv=verts.uv, vertex_patch=vp.astype(INDEX),
        corner_verts=corner_verts, corner_edges=corner_edges, edge_verts=edge_verts, loop_starts=loop_starts,
        face_patch=np.repeat(cell_patch, tiles.count("sizes")).astype(INDEX), patch_vertex_starts=vertex_starts,
        cell_patch=cell_patch, cell_origin=origin, cell_scale=np.array(scale), cell_inner_start=verts.inner_base,
        **_lattices(verts.uv, vp, len(vertex_starts) - 1))


def _starts(n: np.ndarray) -> np.ndarray:
    """Exclusive running sum of per-cell counts: where each cell's entries start."""
    out = np.zeros(len(n), dtype=np.int64)
    np.cumsum(n[:-1], out=out[1:])
    return out


class _Tiles:
    """Cells as tiles of their templates (``bank``; ``tid``: each cell's template): per-cell
    lengths of a template array, and the cells' arrays one after another."""

    def __init__(self, bank: list, tid: np.ndarray):
        self.bank, self.tid = bank, tid
        self.per_cell = [bank[t] for t in tid.tolist()]

    def count(self, field: str) -> np.ndarray:
        """Per cell: the length of its template's array ``field``."""
        return np.array([len(getattr(t, field)) for t in self.bank], dtype=np.int64)[self.tid]

    def tiled(self, field: str, per_cell_offset=None, n=None) -> np.ndarray:
        """Each cell's template array ``field`` one after another, plus a per-cell offset
        repeated over the cell's ``n`` rows."""
        return _offset(np.concatenate([getattr(t, field) for t in self.per_cell]), per_cell_offset, n)

    def references(self, field: str, entry_starts, index_starts) -> tuple[np.ndarray, np.ndarray]:
        """The cells' ``LoopReferences`` ``field``: the positions they name in the tiled array
        (each cell's from ``entry_starts``) and the loop entries they name (each cell's from
        ``index_starts``)."""
        refs = [getattr(t, field) for t in self.per_cell]
        n = np.array([len(getattr(t, field).at) for t in self.bank], dtype=np.int64)[self.tid]
        at = _offset(np.concatenate([r.at for r in refs]), entry_starts, n)
        index = _offset(np.concatenate([r.index for r in refs]), index_starts, n)
        return at, index


def _offset(out: np.ndarray, per_cell_offset, n) -> np.ndarray:
    """``out`` (cells' rows one after another, ``n`` per cell) plus a per-cell offset (int32 like
    the templates' index arrays: half the memory traffic of int64)."""
    if per_cell_offset is not None:
        offset = np.repeat(np.asarray(per_cell_offset).astype(INDEX), n)
        out += offset[:, None] if out.ndim == 2 else offset
    return out


def _tiles(rates, edge_rates, collapsed, diagonals, quads) -> _Tiles:
    """The cells' templates, one per distinct (rates, edge rates, collapsed edge, diagonal); a
    collapsed edge takes the interior rate along it, whatever its edge rate says."""
    keys = []
    for (nu, nv), er, col, dg in zip(rates.tolist(), edge_rates.tolist(), collapsed, diagonals.tolist()):
        if col is not None:
            er = list(er)
            er[EDGES.index(col)] = nv if col[0] == "u" else nu
        keys.append((nu, nv, tuple(er), col, dg, bool(quads)))
    index_of = {}
    tid = np.array([index_of.setdefault(k, len(index_of)) for k in keys])
    return _Tiles([_template(*k) for k in index_of], tid)


def _check_index_range(tiles: _Tiles) -> None:
    vertices = int(tiles.count("uv_boundary").sum() + tiles.count("uv_inner").sum())
    if vertices > np.iinfo(INDEX).max // 4 or int(tiles.count("corners").sum()) > np.iinfo(INDEX).max:
        raise ValueError("mesh too large for 32-bit indices")


@dataclass(frozen=True)
class _WeldedVertices:
    """The mesh's vertices made from tiled cells (``_weld_vertices``)."""

    uv: np.ndarray  # (V, 2)
    patch: np.ndarray  # (V,) each vertex's patch position
    loop_count: np.ndarray  # per cell: its boundary loop's length
    loop_start: np.ndarray  # per cell: where its loop starts among all cells' loop vertices
    loop_vertex: np.ndarray  # every cell's loop vertex (cell after cell) -> its mesh vertex
    inner_base: np.ndarray  # per cell: its inner grid's first mesh vertex


def _weld_vertices(tiles: _Tiles, cell_patch, origin, scale) -> _WeldedVertices:
    """Vertices, cell by cell: its boundary loop's vertices not met in an earlier cell of its
    patch, then its inner grid (never shared).  Only the boundary loops (a fifth of the
    vertices) are welded: vertices of one patch at the same (u, v) are compared on a grid of
    2^-WELD_BITS (two cells place them at origin + scale t: equal to within rounding)."""
    nb_c, ni_c = tiles.count("uv_boundary"), tiles.count("uv_inner")
    b_start = _starts(nb_c)
    b_uv = tiles.tiled("uv_boundary") * np.repeat(scale, nb_c)[:, None] + np.repeat(origin, nb_c, axis=0)
    b_patch = np.repeat(cell_patch, nb_c)
    q = float(1 << WELD_BITS)
    key = (b_patch << (2 * WELD_BITS + 2)) | (np.rint(b_uv[:, 0] * q).astype(np.int64) << (WELD_BITS + 1)) \
        | np.rint(b_uv[:, 1] * q).astype(np.int64)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    kept = np.zeros(len(key), dtype=bool)
    kept[first] = True
    kept_c = np.add.reduceat(kept.astype(np.int64), b_start)  # every loop has 4 vertices at least
    inner_base = np.cumsum(kept_c) + _starts(ni_c)  # each cell's first inner vertex
    welded_before = np.cumsum(~kept) - ~kept  # welded loop vertices before each, in all cells ...
    welded_before -= np.repeat(welded_before[b_start], nb_c)  # ... and in its own cell's loop
    kept_at = np.repeat(inner_base - kept_c - b_start, nb_c) + np.arange(len(key)) - welded_before
    b_index = kept_at[first][inverse.reshape(-1)].astype(INDEX)  # boundary-loop vertex -> vertex
    V = int(inner_base[-1] + ni_c[-1])
    uv = np.empty((V, 2))
    uv[kept_at[kept]] = b_uv[kept]
    inner_rows = np.repeat(inner_base - _starts(ni_c), ni_c) + np.arange(int(ni_c.sum()))
    uv[inner_rows] = tiles.tiled("uv_inner") * np.repeat(scale, ni_c)[:, None] + np.repeat(origin, ni_c, axis=0)
    return _WeldedVertices(uv=uv, patch=np.repeat(cell_patch, kept_c + ni_c), loop_count=nb_c, loop_start=b_start,
                           loop_vertex=b_index, inner_base=inner_base)


def _mesh_vertices(tiles: _Tiles, verts: _WeldedVertices, field: str, n, references: str, width: int = 1):
    """The template index array ``field`` (local vertices, n rows of ``width`` per cell) in mesh
    vertices: inner ones by offset, boundary-loop ones (the template's ``references``) looked up."""
    out = tiles.tiled(field, verts.inner_base - verts.loop_count, n)
    at, loop_entry = tiles.references(references, _starts(n * width), verts.loop_start)
    out.reshape(-1)[at] = verts.loop_vertex[loop_entry]
    return out


def _weld_edges(tiles: _Tiles, verts: _WeldedVertices) -> tuple[np.ndarray, np.ndarray]:
    """(edge_verts, corner_edges): the edges not between two boundary-loop vertices (never
    shared) cell by cell, then the loops' edges, welded like their vertices."""
    ns_c, sh_c = tiles.count("edges_inner"), tiles.count("edges_loop")
    inner_edges = _mesh_vertices(tiles, verts, "edges_inner", ns_c, "edges_inner_on_loop", 2)
    loop_edges = verts.loop_vertex[tiles.tiled("edges_loop", verts.loop_start, sh_c)]
    a, b = loop_edges[:, 0].astype(np.int64), loop_edges[:, 1].astype(np.int64)
    _, first_e, inverse_e = np.unique(np.minimum(a, b) * len(verts.uv) + np.maximum(a, b), return_index=True,
                                      return_inverse=True)
    edge_verts = np.concatenate([inner_edges, loop_edges[first_e]])
    loop_edge_index = (len(inner_edges) + inverse_e.reshape(-1)).astype(INDEX)
    corner_edges = tiles.tiled("corner_edges", _starts(ns_c), tiles.count("corners"))
    at, loop_edge = tiles.references("corners_on_loop_edge", _starts(tiles.count("corners")), _starts(sh_c))
    corner_edges[at] = loop_edge_index[loop_edge]
    return edge_verts, corner_edges


def _edges_by_patch(edge_verts, corner_edges, vertex_patch) -> tuple[np.ndarray, np.ndarray]:
    """Edges patch by patch (each patch's inner edges, then its welded loop edges), so that every
    patch's elements are one run of each array (``_split``); the loop edges are already in
    patch order (sorted by vertex), the inner ones in cell order.  (A stable sort by patch: two
    sorted runs, merged.)"""
    order = np.argsort(vertex_patch[edge_verts[:, 0]], kind="stable")
    new_index = np.empty(len(order), dtype=INDEX)
    new_index[order] = np.arange(len(order), dtype=INDEX)
    return edge_verts[order], new_index[corner_edges]


def _lattices(uv: np.ndarray, patch: np.ndarray, n: int) -> dict:
    """``vertex_lattice`` and ``patch_lattice`` of vertices (u, v) of patch positions ``patch``
    (ascending, 0..n-1): one sort per patch and axis (3x faster than one lexsort by patch and
    value over all vertices: 4 against 13 ms for 86 k vertices)."""
    index = np.empty(uv.shape, dtype=INDEX)
    lattices = []
    bounds = np.searchsorted(patch, np.arange(n + 1)).tolist()
    for a, b in zip(bounds[:-1], bounds[1:]):
        distinct = []
        for axis in range(2):
            values = uv[a:b, axis]
            order = np.argsort(values)
            ordered = values[order]
            new = np.ones(len(order), dtype=bool)
            new[1:] = ordered[1:] != ordered[:-1]
            index[a + order, axis] = np.cumsum(new) - 1
            distinct.append(ordered[new])
        lattices.append(tuple(distinct))
    return {"vertex_lattice": index, "patch_lattice": tuple(lattices)}


@dataclass(frozen=True)
class LoopReferences:
    """The entries of a template's index array (read flat, ``at``) that name one of the cell's
    boundary-loop vertices or loop edges, and which (``index``): the entries ``build`` looks up
    once the loops are welded."""

    at: np.ndarray
    index: np.ndarray


@dataclass(frozen=True)
class CellTemplate:
    """One cell's faces and edges in local indices (its boundary loop's vertices first, then its
    inner grid's): ``_template``."""

    uv_boundary: np.ndarray  # (b, 2) the boundary loop's (u, v)
    uv_inner: np.ndarray  # (i, 2) the inner grid's, row by row
    corners: np.ndarray  # every face's corners' vertices, face after face
    sizes: np.ndarray  # corners per face
    edges_inner: np.ndarray  # (e, 2) the edges not between two boundary-loop vertices: never shared
    edges_loop: np.ndarray  # (l, 2) the edges between two: ``build`` welds them
    corner_edges: np.ndarray  # each corner's edge, edges_inner first, then edges_loop
    corners_on_loop: LoopReferences  # the corners naming a boundary-loop vertex
    edges_inner_on_loop: LoopReferences  # the edges_inner entries (flat) naming one
    corners_on_loop_edge: LoopReferences  # the corners whose edge is an edges_loop one (which)


def _loop_references(local: np.ndarray, nb: int) -> LoopReferences:
    at = np.flatnonzero(local < nb)  # where a boundary-loop vertex is named
    return LoopReferences(at, local[at].astype(INDEX))


@functools.lru_cache(maxsize=4096)
def _template(nu, nv, edges, collapsed, diagonal=1, quads=True) -> CellTemplate:
    """One cell's faces and edges in local indices, cached (re-plans reuse most templates).
    Without ``quads``, each quad is its two triangles along its 0-2 diagonal."""
    uv, tri, quad = _patch(nu, nv, dict(zip(EDGES, edges)), collapsed, diagonal)
    if not quads:
        tri = np.concatenate([quad[:, [0, 1, 2]], quad[:, [0, 2, 3]], tri])
        quad = quad[:0]
    corners = np.concatenate([quad.ravel(), tri.ravel()]).astype(np.int64)
    sizes = np.concatenate([np.full(len(quad), 4), np.full(len(tri), 3)]).astype(np.int64)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    nxt = np.arange(len(corners)) + 1
    nxt[starts + sizes - 1] = starts
    a, b = corners, corners[nxt]
    n = len(uv)
    key = np.minimum(a, b) * n + np.maximum(a, b)
    if n * n <= np.iinfo(np.int32).max:
        key = key.astype(np.int32)  # sorts faster
    # np.unique's result, 2-3x faster on the large cells' keys (its argsort and scatter):
    # sorted, deduplicated, and each key found in that list.
    unique = np.sort(key)
    unique = unique[np.concatenate(([True], unique[1:] != unique[:-1]))]
    corner_edges = np.searchsorted(unique, key)
    edge_verts = np.stack(np.divmod(unique, n), axis=1)
    nb = sum(edges)
    corner_edges = corner_edges.reshape(-1)
    # The edges between two boundary-loop vertices (the only ones two cells can share) last.
    on_loop = (edge_verts < nb).all(axis=1)
    order = np.argsort(on_loop, kind="stable")
    renumber = np.empty(len(order), dtype=np.int64)
    renumber[order] = np.arange(len(order))
    corner_edges = renumber[corner_edges]
    n_inner = len(order) - int(on_loop.sum())
    inner_edges, loop_edges = edge_verts[order[:n_inner]], edge_verts[order[n_inner:]]
    corner_on_loop_edge = np.flatnonzero(corner_edges >= n_inner)
    template = CellTemplate(
        uv_boundary=uv[:nb], uv_inner=uv[nb:], corners=corners.astype(INDEX), sizes=sizes.astype(INDEX),
        edges_inner=inner_edges.astype(INDEX), edges_loop=loop_edges.astype(INDEX),
        corner_edges=corner_edges.astype(INDEX), corners_on_loop=_loop_references(corners, nb),
        edges_inner_on_loop=_loop_references(inner_edges.reshape(-1), nb),
        corners_on_loop_edge=LoopReferences(corner_on_loop_edge,
                                            (corner_edges[corner_on_loop_edge] - n_inner).astype(INDEX)))
    for part in vars(template).values():
        for x in vars(part).values() if isinstance(part, LoopReferences) else (part,):
            x.setflags(write=False)
    return template


def clear_caches() -> None:
    """Forget every cached template and part (a first build's cost, for measurements and tests)."""
    for cached in (_template, _strip, _inner, _side_uv, _strip_quads):
        cached.cache_clear()
    _pieces.clear()


def edge_rates_for(rates, shared_edges, collapsed=None) -> np.ndarray:
    """Edge rates (K, 4) agreed across shared edges: each edge takes the larger of the two
    sides' interior rates along it.  ``shared_edges``: (position a, edge a, position b, edge b)
    tuples in patch-list positions (like ``teapot.shared_edges()``, remapped)."""
    rates = np.asarray(rates, dtype=np.int64).reshape(-1, 2)
    along = {"u0": 1, "u1": 1, "v0": 0, "v1": 0}
    out = np.stack([rates[:, along[e]] for e in EDGES], axis=1)
    pairs = [tuple(edge[:4]) for edge in shared_edges]
    if pairs:  # as arrays: a loop over the 1,216 cell edges of the comparison's plan takes 5 ms
        ka, ea, kb, eb = zip(*pairs)
        ka, kb = np.asarray(ka, dtype=np.int64), np.asarray(kb, dtype=np.int64)
        r = np.maximum(rates[ka, [along[e] for e in ea]], rates[kb, [along[e] for e in eb]])
        out[ka, [EDGES.index(e) for e in ea]] = r  # each cell edge is in one pair: no index repeats
        out[kb, [EDGES.index(e) for e in eb]] = r
    if collapsed is not None:
        for k, c in enumerate(collapsed):
            if c is not None:
                out[k, EDGES.index(c)] = rates[k, along[c]]
    return out


def edge_vertices(topo: AdaptiveTopology, k: int, edge: str) -> np.ndarray:
    """Vertex indices of patch position k's boundary edge ``edge``, ordered by increasing
    parameter along it (u for v0/v1, v for u0/u1), both corners included."""
    v0, v1 = topo.patch_vertex_starts[k], topo.patch_vertex_starts[k + 1]
    uv = topo.vertex_uv[v0:v1]
    col = 0 if edge[0] == "u" else 1
    on = np.flatnonzero(uv[:, col] == (0.0 if edge[1] == "0" else 1.0))
    return v0 + on[np.argsort(uv[on, 1 - col], kind="stable")]
