"""Bicubic Bezier patches in float64: points, first and second derivatives, and unit normals
with their limit where an edge of the patch collapses to a point.

Convention: a patch is a (4, 4, 3) array of control points P[i, j]; its parametrisation is

    p(u, v) = sum_i sum_j B_i(u) B_j(v) P[i, j],   (u, v) in [0, 1]^2,

with the cubic Bernstein polynomials B_i.  Swapping u and v is ``P.transpose(1, 0, 2)``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# Cubic Bernstein basis in the power basis: [B0..B3](t) = [1, t, t^2, t^3] @ BERNSTEIN.
BERNSTEIN = np.array(
    [
        [1.0, 0.0, 0.0, 0.0],
        [-3.0, 3.0, 0.0, 0.0],
        [3.0, -6.0, 3.0, 0.0],
        [-1.0, 3.0, -3.0, 1.0],
    ]
)

# Relative size under which |p_u x p_v| counts as zero (a collapsed edge): the data's coincident
# control points give |m| ~ 1e-16 |P|^2 from rounding, a true interior point gives ~|P|^2 h.
DEGENERATE_RTOL = 1e-10


# [1, t, t^2, t^3] @ _POWER_BASES = the Bernstein basis and its first two derivatives, side by
# side (4, 3 x 4): d/dt maps t^k to k t^(k-1).
_DERIVATIVE = np.diag([1.0, 2.0, 3.0], k=1)
_POWER_BASES = np.hstack([BERNSTEIN, _DERIVATIVE @ BERNSTEIN, _DERIVATIVE @ _DERIVATIVE @ BERNSTEIN])


def basis(t, order: int = 0) -> np.ndarray:
    """Bernstein basis (order 0) or its order-th derivative at t: shape t.shape + (4,)."""
    if order not in (0, 1, 2):
        raise ValueError("order must be 0, 1 or 2")
    t = np.asarray(t, dtype=np.float64)
    return t[..., None] ** np.arange(4.0) @ _POWER_BASES[:, 4 * order:4 * order + 4]


def bases(t: np.ndarray) -> np.ndarray:
    """``basis`` of orders 0, 1, 2 at t (n,) at once: (n, 3 [order], 4), in two numpy calls.
    Per call numpy costs ~1.5 us on this machine whatever the size: on a patch's ~100 distinct
    parameters the six closed forms this replaced (20 calls each) took 10 times longer."""
    return (t[:, None] ** np.arange(4.0) @ _POWER_BASES).reshape(len(t), 3, 4)


# Power basis -> Bernstein basis and back: basis(t) = [1, t, t^2, t^3] @ BERNSTEIN.
_TO_POWER = np.linalg.inv(BERNSTEIN)
_BINOMIAL = np.array([[1, 1, 1, 1], [0, 1, 2, 3], [0, 0, 1, 3], [0, 0, 0, 1]], dtype=np.float64)


def sub_interval(a, s) -> np.ndarray:
    """(..., 4, 4) matrices S with ``basis(a + s t) = basis(t) @ S``: a cubic's piece over
    [a, a + s], as a cubic of its own t in [0, 1], has the control points S @ (the cubic's).
    (a + s t)^m expands into powers of t (binomially), then back into Bernstein form."""
    a = np.asarray(a, dtype=np.float64)[..., None, None]
    s = np.asarray(s, dtype=np.float64)[..., None, None]
    k, m = np.arange(4)[:, None], np.arange(4)[None, :]  # power of t, power of (a + s t)
    powers = _BINOMIAL * a ** np.maximum(m - k, 0) * s ** k  # row k: the t^k coefficients
    return _TO_POWER @ powers @ BERNSTEIN


def sub_patch(P: np.ndarray, origin, scale) -> np.ndarray:
    """Control points (C, 4, 4, 3) of the pieces of patches P (C, 4, 4, 3) over the rectangles
    origin (C, 2) + scale (C,) [0, 1]^2: piece c at (t, w) is patch c at origin + scale (t, w)."""
    origin = np.asarray(origin, dtype=np.float64).reshape(-1, 2)
    scale = np.broadcast_to(np.asarray(scale, dtype=np.float64), origin[:, 0].shape)
    Su, Sv = sub_interval(origin[:, 0], scale), sub_interval(origin[:, 1], scale)
    P = np.asarray(P, dtype=np.float64).transpose(0, 3, 1, 2)  # (C, 3, 4 [i], 4 [j])
    return (Su[:, None] @ P @ Sv[:, None].transpose(0, 1, 3, 2)).transpose(0, 2, 3, 1)


def evaluate(P: np.ndarray, u, v) -> dict[str, np.ndarray]:
    """p and its partial derivatives up to second order at scattered points.

    P: (4, 4, 3) one patch, or (K, 4, 4, 3) with u, v broadcastable to (K, ...)... For the
    scattered case pass P of shape (4, 4, 3) or per-point control points of shape (M, 4, 4, 3)
    with u, v of shape (M,).  Returns arrays of shape u.shape + (3,) keyed
    position, dp_du, dp_dv, d2p_du2, d2p_dudv, d2p_dv2.
    """
    P = np.asarray(P, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    bu = [basis(u, k) for k in range(3)]
    bv = [basis(v, k) for k in range(3)]
    sub = "...i,...j,...ijx->...x" if P.ndim == 4 else "...i,...j,ijx->...x"

    def combo(a, b):
        return np.einsum(sub, bu[a], bv[b], P)

    return {
        "position": combo(0, 0),
        "dp_du": combo(1, 0),
        "dp_dv": combo(0, 1),
        "d2p_du2": combo(2, 0),
        "d2p_dudv": combo(1, 1),
        "d2p_dv2": combo(0, 2),
    }


def evaluate_grid(patches: np.ndarray, resolution: int, second: bool = False) -> dict[str, np.ndarray]:
    """p, p_u, p_v (and with ``second`` p_uu, p_uv, p_vv) on the (N+1) x (N+1) grid of every patch.

    patches: (K, 4, 4, 3).  Output arrays have shape (K, N+1 [v], N+1 [u], 3): row index v,
    column index u, so a flattened grid runs u fastest.  Uses per-axis basis matrices and two
    small matrix products per derivative pair (far cheaper than a 4-index einsum).
    """
    P = np.asarray(patches, dtype=np.float64)
    t = np.linspace(0.0, 1.0, resolution + 1)
    B = [basis(t, k) for k in range(3)]  # (N+1, 4) each
    # C[k, i, j, x] -> for each v-basis b: T[k, i, vrow, x] = sum_j Bv[vrow, j] P[k, i, j, x]
    pairs = {"position": (0, 0), "dp_du": (1, 0), "dp_dv": (0, 1)}
    if second:
        pairs.update({"d2p_du2": (2, 0), "d2p_dudv": (1, 1), "d2p_dv2": (0, 2)})
    half = {}
    out = {}
    for name, (a, b) in pairs.items():
        if b not in half:
            # (K, 4[i], N+1[v], 3)
            half[b] = np.einsum("vj,kijx->kivx", B[b], P, optimize=True)
        out[name] = np.einsum("ui,kivx->kvux", B[a], half[b], optimize=True)
    return out


def unit_normal(dp_du: np.ndarray, dp_dv: np.ndarray, d2p_dudv: np.ndarray, d2p_du2: np.ndarray,
                d2p_dv2: np.ndarray, u, v, scale: float) -> np.ndarray:
    """n = p_u x p_v / |p_u x p_v|, with the limit value where the cross product vanishes.

    Where an edge collapses to a point, p_u (along v = v0) or p_v (along u = u0) is zero.  Then
    m(u, v) = p_u x p_v ~ (v - v0) dm/dv with dm/dv = p_uv x p_v + p_u x p_vv = p_uv x p_v, so the
    limit normal, approached from inside the patch, is sign(v - v0) * normalize(p_uv x p_v)
    (and likewise sign(u - u0) * normalize(p_u x p_uv) for a collapsed u = u0 edge).
    ``scale`` is a length of the patch (its control-net diameter) for the zero test.
    """
    u = np.broadcast_to(np.asarray(u, dtype=np.float64), dp_du.shape[:-1])
    v = np.broadcast_to(np.asarray(v, dtype=np.float64), dp_du.shape[:-1])
    m = np.cross(dp_du, dp_dv)
    length = np.linalg.norm(m, axis=-1)
    tiny = DEGENERATE_RTOL * scale * scale
    bad = length <= tiny
    if np.any(bad):
        du = np.linalg.norm(dp_du, axis=-1)
        dv = np.linalg.norm(dp_dv, axis=-1)
        # p_u vanishes: derivative of m across the collapsed edge is in v.
        mv = np.cross(d2p_dudv, dp_dv) + np.cross(dp_du, d2p_dv2)
        mu = np.cross(d2p_du2, dp_dv) + np.cross(dp_du, d2p_dudv)
        use_v = du <= dv
        lim = np.where(use_v[..., None], mv * np.where(v < 0.5, 1.0, -1.0)[..., None],
                       mu * np.where(u < 0.5, 1.0, -1.0)[..., None])
        m = np.where(bad[..., None], lim, m)
        length = np.linalg.norm(m, axis=-1)
        if np.any(length[bad] <= tiny):
            raise FloatingPointError("normal undefined to second order at a collapsed patch edge")
    return m / length[..., None]


def cross_and_length(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """a x b and its length for (..., 3) arrays, per component (np.cross and np.linalg.norm
    on (M, 3) arrays cost several times more), with their formulas and operation order.  The
    product's components lie apart in memory (m[..., c] contiguous), like the grids' derivatives."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    shape = np.broadcast_shapes(a.shape, b.shape)
    m = np.moveaxis(np.empty((3,) + shape[:-1]), 0, -1)
    np.multiply(a1, b2, out=m[..., 0])
    m[..., 0] -= a2 * b1
    np.multiply(a2, b0, out=m[..., 1])
    m[..., 1] -= a0 * b2
    np.multiply(a0, b1, out=m[..., 2])
    m[..., 2] -= a1 * b0
    length = m[..., 0] * m[..., 0]
    length += m[..., 1] * m[..., 1]
    length += m[..., 2] * m[..., 2]
    np.sqrt(length, out=length)
    return m, length


def patch_scale(P: np.ndarray) -> np.ndarray:
    """Diameter of each control net's bounding box (a length for relative tolerances)."""
    P = np.asarray(P, dtype=np.float64)
    flat = P.reshape(P.shape[:-3] + (16, 3))
    return np.linalg.norm(flat.max(axis=-2) - flat.min(axis=-2), axis=-1)


def collapsed_edges(P: np.ndarray, rtol: float = 1e-12) -> list[str]:
    """Edges of one patch whose four control points coincide: any of 'u0', 'u1', 'v0', 'v1'.

    'v0' is the edge v = 0 (u varies along it): control points P[:, 0].  'u0' is u = 0: P[0, :].
    """
    P = np.asarray(P, dtype=np.float64)
    tol = rtol * max(float(patch_scale(P)), 1.0)
    edges = {"u0": P[0, :], "u1": P[3, :], "v0": P[:, 0], "v1": P[:, 3]}
    return [name for name, pts in edges.items() if np.ptp(pts, axis=0).max() <= tol]


class Lattice(NamedTuple):
    """Points of one patch as indices into its distinct parameters: point m is at
    (u[iu[m]], v[iv[m]]).  The adaptive twin's vertices share few distinct u and v (a cell's
    grid repeats its u along every row), so the basis is evaluated once per distinct value."""

    u: np.ndarray  # (U,) distinct u
    v: np.ndarray  # (W,) distinct v
    iu: np.ndarray  # (M,) integer
    iv: np.ndarray  # (M,) integer

    def compacted(self) -> "Lattice":
        """The same points, with only the parameters they use (linear time: no sort)."""
        u, iu = _used(self.u, self.iu)
        v, iv = _used(self.v, self.iv)
        return Lattice(u, v, iu, iv)


def _used(values: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The entries of ``values`` that ``index`` names, and ``index`` renumbered into them."""
    used = np.zeros(len(values), dtype=bool)
    used[index] = True
    if used.all():
        return values, index
    renumber = np.cumsum(used) - 1
    return values[used], renumber[index]


def lattice(u, v) -> Lattice:
    """The ``Lattice`` of points (u, v) (M,) of one patch: their distinct values, sorted."""
    us, iu = np.unique(np.asarray(u, dtype=np.float64).reshape(-1), return_inverse=True)
    vs, iv = np.unique(np.asarray(v, dtype=np.float64).reshape(-1), return_inverse=True)
    return Lattice(us, vs, iu.reshape(-1), iv.reshape(-1))


# ``evaluate_lattice`` evaluates every pair of a patch's distinct u and v (one small matrix
# product per quantity, then picks the points) while there are at most this many pairs per
# point, else sums each point on its own.  Measured per run of the adaptive twin's vertices (all
# 18 numbers of a point, this project's 2-core machine): on 2-4 pairs per point the lattice takes
# 115-170 ns a point, the sum 300-400; at 12 pairs they meet (337 against 405 ns); at 25 the
# lattice takes 3x the sum's time (the close-up's boundary loops: 25-180 pairs per point).
LATTICE_PER_POINT = 12

# (u order, v order) of each quantity ``evaluate_patch`` and ``evaluate_lattice`` return.
ORDERS = {"position": (0, 0), "dp_du": (1, 0), "dp_dv": (0, 1),
          "d2p_du2": (2, 0), "d2p_dudv": (1, 1), "d2p_dv2": (0, 2)}


def evaluate_patch(P: np.ndarray, u, v) -> dict[str, np.ndarray]:
    """``evaluate`` for one patch P (4, 4, 3) at scattered points u, v (M,): the same keys (the
    fast path for meshes whose vertices are not a grid), as ``evaluate_lattice`` of their
    ``lattice``."""
    return evaluate_lattice(P, lattice(u, v))


def evaluate_lattice(P: np.ndarray, points: Lattice, out: dict | None = None) -> dict[str, np.ndarray]:
    """Position and first and second derivatives (``ORDERS``' keys) of one patch P (4, 4, 3) at
    the points of a ``Lattice``, as (M, 3) arrays with each component contiguous (as
    ``teapot.evaluate_grid``'s), for the per-component arithmetic that follows.  ``out``: the
    (3, M) arrays to write into (then returned transposed), e.g. columns of larger ones.

    The sum over i is taken once per distinct u.  The sum over j is a matrix product on every
    pair of distinct (u, v), picked at the points, or, where the pairs outnumber the points
    (``LATTICE_PER_POINT``), a sum per point."""
    P = np.asarray(P, dtype=np.float64)
    us, vs, iu, iv = points
    n, U = len(iu), len(us)
    if out is None:
        out = {key: np.empty((3, n)) for key in ORDERS}
    bases_uv = bases(np.concatenate((us, vs)))  # (U + W, 3 [order], 4): a few calls, not 30
    # Per u order a: (3 [x], 4 [j], distinct u) = sum_i B_i^(a)(u) P[i, j, x], one product for all a.
    rows = P.transpose(2, 1, 0).reshape(12, 4)  # (x, j) x i
    sums = (rows @ bases_uv[:U].transpose(2, 1, 0).reshape(4, 3 * U)).reshape(3, 4, 3, U)
    if U * len(vs) <= LATTICE_PER_POINT * max(n, 1):
        pick = np.asarray(iv, dtype=np.intp) * U + iu  # intp: take's own index type, converted once, not 18 times
        for key, (a, b) in ORDERS.items():
            pairs = np.matmul(bases_uv[U:, b], sums[:, :, a]).reshape(3, -1)  # (3, distinct v x distinct u)
            for x in range(3):  # indices in range by construction: "clip" skips numpy's buffering
                np.take(pairs[x], pick, out=out[key][x], mode="clip")
        return {key: x.T for key, x in out.items()}
    # Per point: its u's sums and its v's basis gathered as whole rows of contiguous tables (2x
    # faster than gathering each entry from the strided sums: 65 against 135 ms for the close-up's
    # 124 k boundary-loop vertices), then laid out entry by entry for the products.
    by_u = np.ascontiguousarray(sums.transpose(3, 2, 0, 1)).reshape(U, 36)  # (a, x, j) per distinct u
    h = np.ascontiguousarray(by_u[iu].T).reshape(3, 3, 4, n)  # (a, x, j, point)
    w = np.ascontiguousarray(np.ascontiguousarray(bases_uv[U:]).reshape(-1, 12)[iv].T).reshape(3, 4, n)  # (b, j, point)
    for key, (a, b) in ORDERS.items():
        o = out[key]
        np.multiply(h[a, :, 0], w[b, 0], out=o)
        for j in (1, 2, 3):
            o += h[a, :, j] * w[b, j]
    return {key: x.T for key, x in out.items()}
