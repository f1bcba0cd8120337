"""A set of bicubic Bezier patches, oriented, with everything the product evaluates on them.

The teapot (``teapot``), the rest of Newell's tea set (``tea_set``) and imported patch files
(``bpt``) are each a ``PatchSet``: control nets (K, 4, 4, 3) indexed [i, j] with u along i and v
along j (see ``bezier``), already oriented (p_u x p_v pointing out of the solid: ``orientation``),
their collapsed edges (found from the control points), pole axes, shared edges and the grid,
point and cell evaluations the mesh builders, the planner and the measures read.
"""

from __future__ import annotations

import hashlib

import numpy as np

from . import bezier

# (a_u, a_v, b): e = a_u u + a_v v + b is the parameter distance to the collapsed edge.
POLE_AXIS = {"u0": (1.0, 0.0, 0.0), "u1": (-1.0, 0.0, 1.0), "v0": (0.0, 1.0, 0.0), "v1": (0.0, -1.0, 1.0)}
NO_POLE = (0.0, 0.0, 1.0)
EDGES = ("u0", "u1", "v0", "v1")
# Two patch edges are one shared edge where their points agree within this fraction of the set's
# size: neighbours share their boundary control points (rounding only, ~1e-16).
SHARED_EDGE_RTOL = 1e-9


class PatchSet:
    """Oriented control nets ``patches`` (K, 4, 4, 3) under the name ``model``; ``parts`` maps
    part names to patch indices (default: one part, 'ALL')."""

    def __init__(self, model: str, patches: np.ndarray, parts: dict | None = None, size: float | None = None):
        P = np.array(patches, dtype=np.float64)
        if P.ndim != 4 or P.shape[1:] != (4, 4, 3) or len(P) == 0:
            raise ValueError(f"patches must be (K, 4, 4, 3) with K >= 1, got {P.shape}")
        if not np.isfinite(P).all():
            raise ValueError("control points must be finite")
        P.setflags(write=False)
        self.model = str(model)
        self._P = P
        self._scales = bezier.patch_scale(P)
        self._scales.setflags(write=False)
        self.parts = {k: tuple(int(i) for i in v) for k, v in (parts or {"ALL": range(len(P))}).items()}
        pts = P.reshape(-1, 3)
        self._size = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))) if size is None else float(size)
        self._collapsed = tuple(tuple(bezier.collapsed_edges(p)) for p in P)
        self._shared = None
        self.key = hashlib.sha1(P.tobytes()).hexdigest()[:16]  # identity of the geometry

    def __len__(self) -> int:
        return len(self._P)

    def __repr__(self) -> str:
        return f"PatchSet({self.model!r}, {len(self)} patches)"

    def patches(self) -> np.ndarray:
        """The oriented control nets (K, 4, 4, 3) float64 (read-only)."""
        return self._P

    def patch_scales(self) -> np.ndarray:
        """Each patch's ``bezier.patch_scale`` (K,) (read-only): the length its relative
        tolerances (a vanishing p_u x p_v) are measured against."""
        return self._scales

    def size(self) -> float:
        """Diameter of the set's bounding box in data units (the 'size' of tolerances)."""
        return self._size

    def patch_ids(self, parts=None) -> np.ndarray:
        """Indices of the patches belonging to ``parts`` (all by default), in the data's order."""
        parts = set(self.parts) if parts is None else set(parts)
        unknown = parts - set(self.parts)
        if unknown:
            raise ValueError(f"unknown {self.model.lower()} part(s): {', '.join(sorted(unknown))}")
        return np.array(sorted(k for p in parts for k in self.parts[p]), dtype=np.int64)

    def collapsed_edges(self) -> tuple[tuple[str, ...], ...]:
        """Per patch, its collapsed edges ('u0', 'u1', 'v0', 'v1'): edges whose four control
        points coincide; most patches have none."""
        return self._collapsed

    def pole_axis(self, patch: int) -> tuple[float, float, float]:
        """The collapsed-edge axis of a patch (NO_POLE where it has none), for the pole fade."""
        edges = self._collapsed[patch]
        if len(edges) > 1:
            raise ValueError(f"patch {patch} has more than one collapsed edge")
        return POLE_AXIS[edges[0]] if edges else NO_POLE

    def pole_axes(self) -> np.ndarray:
        """``pole_axis`` of every patch, (K, 3)."""
        return np.array([self.pole_axis(k) for k in range(len(self))])

    def open_edges(self) -> tuple[tuple[int, str], ...]:
        """(patch, edge) of every edge no other patch shares and that is not collapsed: the
        set's open boundary, or where a patch meets another without a shared edge (a handle's
        end on a body)."""
        shared = {(k, e) for ka, ea, kb, eb, _ in self.shared_edges() for k, e in ((ka, ea), (kb, eb))}
        return tuple((k, e) for k in range(len(self)) for e in EDGES
                     if (k, e) not in shared and e not in self._collapsed[k])

    def evaluate_grid(self, resolution: int, ids=None, second: bool = False,
                      rows: slice = slice(None)) -> dict[str, np.ndarray]:
        """p, p_u, p_v, unit normal n (limit value at collapsed edges) on each patch's grid.

        Arrays have shape (len(ids), R [v], N+1 [u], 3) for the R grid rows ``rows`` (a slice of
        0..N, all by default; each row's values do not depend on which others are evaluated, so a
        large grid can be evaluated a cache-sized block of rows at a time); 'uv' is (R, N+1, 2).
        The vector arrays are views with u the fastest-varying index in memory and each component
        contiguous (not C-contiguous).
        """
        ids = np.arange(len(self._P)) if ids is None else np.asarray(ids)
        P = self._P[ids]
        names = _FIRST + (_SECOND if second else ())
        out = _grid(P, resolution, names, rows)
        t = np.linspace(0.0, 1.0, resolution + 1)
        uu, vv = np.meshgrid(t, t[rows])  # (v rows, u columns)
        scale = self._scales[ids][:, None, None]

        def second_derivatives(k):
            # Only for the patches k that need the normal's limit (those with a collapsed edge);
            # each patch's values do not depend on which others are evaluated with it.
            return {n: out[n][k] for n in _SECOND} if second else _grid(P[k], resolution, _SECOND, rows)

        out["normal"] = _grid_normal(out, uu, vv, scale, second_derivatives)
        out["uv"] = np.stack([uu, vv], axis=-1)
        return out

    def evaluate_points(self, patch: np.ndarray, u, v) -> dict[str, np.ndarray]:
        """Everything at scattered (patch index, u, v) points: derivatives and the unit normal."""
        patch = np.asarray(patch)
        out = bezier.evaluate(self._P[patch], u, v)
        out["normal"] = _normal(out, u, v, self._scales[patch])
        return out

    def shared_edges(self) -> tuple[tuple[int, str, int, str, bool], ...]:
        """Patch edges that two patches share: (k1, edge1, k2, edge2, reversed), where ``reversed``
        says the second runs the other way.  Collapsed edges are left out."""
        if self._shared is not None:
            return self._shared
        t = np.linspace(0.0, 1.0, 9)
        P = self._P
        curves = []
        for k in range(len(P)):
            for edge in EDGES:
                if edge in self.collapsed_edges()[k]:
                    continue
                uv = edge_uv(edge, t)
                pts = bezier.evaluate(P[k], uv[:, 0], uv[:, 1])["position"]
                curves.append((k, edge, pts))
        tol = SHARED_EDGE_RTOL * self.size()
        found = []
        for i, (k1, e1, c1) in enumerate(curves):
            for k2, e2, c2 in curves[i + 1:]:
                for rev, c in ((False, c2), (True, c2[::-1])):
                    if np.abs(c1 - c).max() <= tol:
                        found.append((k1, e1, k2, e2, rev))
        self._shared = tuple(found)
        return self._shared

    def evaluate_cell_grids(self, patch, origin, scale, nu: int, nv: int) -> dict[str, np.ndarray]:
        """``evaluate_patch_points`` on the inner grids of cells of one shape (``adaptive_topology``'s
        cells): cell c is the rectangle origin[c] (2,) + scale[c] [0, 1]^2 of patch index patch[c],
        its grid the points origin + scale (i / nu, j / nv), 0 < i < nu, 0 < j < nv, row by row
        (u fastest), cells one after another.  Each cell is its own Bezier patch
        (``bezier.sub_patch``), so its grid is a tensor product: each quantity is two matrix
        products over all the cells at once (the sums over i, then over j), not a sum per point.
        The same keys as ``evaluate_patch_points`` ((M, 3), each component contiguous) and 'u', 'v'
        (M,)."""
        patch = np.asarray(patch, dtype=np.int64).reshape(-1)
        origin = np.asarray(origin, dtype=np.float64).reshape(-1, 2)
        scale = np.broadcast_to(np.asarray(scale, dtype=np.float64), patch.shape)
        C, T, S = len(patch), nu - 1, nv - 1
        Q = bezier.sub_patch(self._P[patch], origin, scale)  # (C, 4 [i], 4 [j], 3)
        tu, tv = np.arange(1, nu) / nu, np.arange(1, nv) / nv
        # ``_grid``'s two basis products in the other order (over i first, as one 2-D product for all
        # the cells): _grid's own order costs 34% more on a block of 113 cells of 12 x 12 (3.07
        # against 2.29 ms), 18% on 12 of 35 x 35; it wins only on blocks of a few large cells.
        rows = np.ascontiguousarray(Q.transpose(2, 0, 3, 1)).reshape(4 * C * 3, 4)  # (j, c, x) x i
        basis = bezier.bases(np.concatenate((tu, tv)))  # (T + S, 3 [order], 4)
        half = {}
        out = {}
        for name, (a, b) in _ORDERS.items():
            if a not in half:  # the sum over i: (4 [j], C * 3 * T)
                half[a] = (rows @ basis[:T, a].T).reshape(4, C * 3 * T)
            grid = (basis[T:, b] @ half[a]).reshape(S, C, 3, T)  # the sum over j
            # d/du = d/dt / scale (t the piece's own parameter); (3, C, S, T): components apart
            grid = grid.transpose(2, 1, 0, 3) * (scale ** -(a + b))[None, :, None, None]
            out[name] = grid.reshape(3, -1).T
        shape = (C, S, T)
        u = origin[:, 0, None, None] + scale[:, None, None] * tu[None, None, :]
        v = origin[:, 1, None, None] + scale[:, None, None] * tv[None, :, None]
        out["u"], out["v"] = np.broadcast_to(u, shape).reshape(-1), np.broadcast_to(v, shape).reshape(-1)
        out["normal"] = _normal(out, out["u"], out["v"], np.repeat(self._scales[patch], S * T))
        return out

    def evaluate_patch_points(self, patch, u, v, runs=None) -> dict[str, np.ndarray]:
        """``evaluate_points`` for many points of few patches (the adaptive twin's fast path): the
        same keys and values up to rounding, normal (with its pole limits) included.  ``patch``: one
        index, or one per point, best in runs of equal indices (each run is evaluated with
        ``bezier.evaluate_lattice``; points in more runs than 32 are sorted by patch first and their
        results put back in order); the arrays are (M, 3) with each component contiguous.
        ``runs``: the points' runs of one patch as (start, stop, their ``bezier.Lattice``), where
        the caller knows them (the adaptive twin's topology does); by default found from ``patch``,
        each run's lattice by sorting its parameters."""
        u = np.asarray(u, dtype=np.float64).reshape(-1)
        v = np.asarray(v, dtype=np.float64).reshape(-1)
        ids = np.broadcast_to(np.asarray(patch, dtype=np.int64), u.shape)
        P = self._P
        if runs is None:
            cuts = np.flatnonzero(ids[1:] != ids[:-1]) + 1
            if len(cuts) >= len(P):  # scattered over the patches: one run per patch instead
                order = np.argsort(ids, kind="stable")
                ordered = self.evaluate_patch_points(ids[order], u[order], v[order])
                back = np.empty_like(order)
                back[order] = np.arange(len(order))
                return {key: np.take(x.T, back, axis=1).T for key, x in ordered.items()}  # components stay contiguous
            bounds = np.concatenate([[0], cuts, [len(ids)]]).tolist()
            runs = [(a, b, bezier.lattice(u[a:b], v[a:b])) for a, b in zip(bounds[:-1], bounds[1:])]
        out = {key: np.empty((3, len(ids))) for key in _ORDERS}
        for a, b, points in runs:
            bezier.evaluate_lattice(P[ids[a]], points, out={key: x[:, a:b] for key, x in out.items()})
        out = {key: x.T for key, x in out.items()}
        out["normal"] = _normal(out, u, v, self._scales[ids])
        return out


# Grid quantities and their (u, v) derivative orders.
_ORDERS = bezier.ORDERS
_FIRST = ("position", "dp_du", "dp_dv")
_SECOND = ("d2p_du2", "d2p_dudv", "d2p_dv2")


def _grid(P: np.ndarray, resolution: int, names, rows: slice = slice(None)) -> dict[str, np.ndarray]:
    """``bezier.evaluate_grid``'s per-axis basis products: the sum over v's basis with numpy's
    own einsum loops (small), the one over u's as a stack of (R, 4) @ (4, N+1) products per
    component and patch (4x faster than einsum's loops; each below OpenBLAS's threading
    threshold for the mesh builder's row blocks -- BLAS on all cores stalls when they are busy,
    5x slower on a loaded 2-core machine).  The results differ from einsum's only by rounding.
    Output (K, R [v], N+1 [u], 3) views of (3, K, v, u) arrays for the grid rows ``rows``: each
    component contiguous, so the per-component arithmetic below runs on flat arrays (~1.7x
    faster than on (K, v, 3, u) rows)."""
    t = np.linspace(0.0, 1.0, resolution + 1)
    B = {}
    half = {}
    out = {}
    for name in names:
        a, b = _ORDERS[name]
        for k in (a, b):
            if k not in B:
                B[k] = bezier.basis(t, k)  # (N+1, 4)
        if b not in half:
            half[b] = np.einsum("vj,kijx->xkvi", B[b][rows], P)  # (3, K, R [v], 4 [i]), small
        out[name] = np.moveaxis(half[b] @ B[a].T, 0, -1)
    return out


def _grid_normal(d: dict, u, v, scale, second_derivatives) -> np.ndarray:
    """``_normal`` for whole grids: per component on contiguous arrays (np.cross and boolean
    gathers of (M, 3) arrays cost ten times more), with np.cross's and np.linalg.norm's formulas
    and operation order.  ``second_derivatives(k)`` gives p_uu, p_uv, p_vv of the patches k,
    needed only where p_u x p_v vanishes."""
    du, dv = d["dp_du"], d["dp_dv"]
    n, bad = _unit_cross(du, dv, scale)
    if bad.any():
        patches_hit = np.flatnonzero(bad.any(axis=(1, 2)))
        d2 = second_derivatives(patches_hit)
        # Gather from the few grid rows holding bad points only (same points, same order).
        sub = bad[patches_hit]
        rows = sub.any(axis=-1)
        pts = sub[rows]

        def pick(a, whole=True):
            a = a[patches_hit] if whole else a
            return np.broadcast_to(a, sub.shape + a.shape[sub.ndim:])[rows][pts]

        uk = np.broadcast_to(u, bad.shape)[patches_hit]
        vk = np.broadcast_to(v, bad.shape)[patches_hit]
        sk = np.broadcast_to(scale, bad.shape)[patches_hit]
        limit = bezier.unit_normal(pick(du), pick(dv), pick(d2["d2p_dudv"], False), pick(d2["d2p_du2"], False),
                                   pick(d2["d2p_dv2"], False), pick(uk, False), pick(vk, False),
                                   float(pick(sk, False).max()))
        nk = n[patches_hit]
        nk_rows = nk[rows]
        nk_rows[pts] = limit
        nk[rows] = nk_rows
        n[patches_hit] = nk
    return n


def _normal(d: dict, u, v, scale) -> np.ndarray:
    """The unit normal at scattered points, limits at collapsed edges included: ``_grid_normal``'s
    arithmetic, per component, with the limit computed at the few points where p_u x p_v
    vanishes only.  Gathering every other point through boolean masks (the teapot's pole
    patches put such points in most blocks) costs 3-6 ms more of the adaptive twin's
    evaluation: 11.7-18.5 against 8.8-11.9 ms for the comparison camera's a-priori plan at 1 px,
    interleaved."""
    du, dv = d["dp_du"], d["dp_dv"]
    n, bad = _unit_cross(du, dv, scale)
    if bad.any():
        ub = np.broadcast_to(u, bad.shape)[bad]
        vb = np.broadcast_to(v, bad.shape)[bad]
        sb = np.broadcast_to(scale, bad.shape)[bad]  # the per-patch scale, per point
        n[bad] = bezier.unit_normal(du[bad], dv[bad], d["d2p_dudv"][bad], d["d2p_du2"][bad], d["d2p_dv2"][bad],
                                    ub, vb, float(sb.max()))
    return n


def _unit_cross(du, dv, scale) -> tuple[np.ndarray, np.ndarray]:
    """(p_u x p_v / |p_u x p_v|, where it vanishes): the normal of ``_grid_normal`` and
    ``_normal`` but for its limits, per component on the derivatives' layout (components apart,
    so the writes are contiguous).  Where the cross product vanishes (relative to the patch's
    ``scale``, broadcast against the points) the entries are m / 1, for the caller to overwrite."""
    m, length = bezier.cross_and_length(du, dv)
    bad = ~(length > bezier.DEGENERATE_RTOL * scale * scale)
    length[bad] = 1.0  # avoids 0/0
    n = np.moveaxis(np.empty((3,) + length.shape), 0, -1)
    for c in range(3):
        np.divide(m[..., c], length, out=n[..., c])
    return n, bad


def edge_uv(edge: str, t) -> np.ndarray:
    """(u, v) along a patch edge ('u0': u = 0, v = t; 'v1': v = 1, u = t; ...)."""
    t = np.asarray(t, dtype=np.float64)
    fixed = 0.0 if edge.endswith("0") else 1.0
    const = np.full_like(t, fixed)
    return np.stack([const, t] if edge[0] == "u" else [t, const], axis=-1)


