"""Derivatives of the unit normal, n_u and n_v, with their limits at collapsed patch edges, and
the principal curvatures they give (float64, no bpy).

Inside a patch (m = p_u x p_v != 0), with m_u = p_uu x p_v + p_u x p_uv and
m_v = p_uv x p_v + p_u x p_vv:

    n_u = (I - n n^T) m_u / |m|,   n_v = (I - n n^T) m_v / |m|     (core.bump.normal_derivatives)

Where an edge v = v0 collapses to a point (p_u = p_uu = 0 along it), m ~ e m1 + e^2 m2 / 2 with
e = v - v0, m1 = p_uv x p_v, m2 = p_uvv x p_v + 2 p_uv x p_vv, and the limits approached from
inside the patch are (s = sign(e); n = s m1 / |m1| is the limit normal of ``core.bezier``):

    n_u = s (I - n n^T) (p_uuv x p_v) / |m1|,   n_v = s (I - n n^T) m2 / (2 |m1|)

A collapsed u = u0 edge is the same with the roles of u and v swapped.  The third derivatives
p_uuv and p_uvv need only the Bernstein basis up to second order in each parameter.
"""

from __future__ import annotations

import numpy as np

from . import bezier, bump


def _project(n, x):
    """(I - n n^T) x."""
    return x - n * bump.dot(n, x)[..., None]


def _mixed_third(P, u, v):
    """p_uuv and p_uvv at scattered points (P per point: (M, 4, 4, 3), or one (4, 4, 3))."""
    sub = "...i,...j,...ijx->...x" if np.ndim(P) == 4 else "...i,...j,ijx->...x"
    bu1, bu2 = bezier.basis(u, 1), bezier.basis(u, 2)
    bv1, bv2 = bezier.basis(v, 1), bezier.basis(v, 2)
    return np.einsum(sub, bu2, bv1, P), np.einsum(sub, bu1, bv2, P)


def _limit_v_collapse(pv, puv, pvv, puuv, puvv, sign):
    """n_u, n_v at points of a collapsed v = v0 edge (p_u = 0 there); ``sign`` = sign(v - v0)."""
    m1 = np.cross(puv, pv)
    length = np.linalg.norm(m1, axis=-1, keepdims=True)
    s = np.asarray(sign, dtype=np.float64)[..., None]
    n = s * m1 / length
    m2 = np.cross(puvv, pv) + 2.0 * np.cross(puv, pvv)
    n_u = s * _project(n, np.cross(puuv, pv)) / length
    n_v = s * _project(n, m2) / (2.0 * length)
    return n_u, n_v


def limit_derivatives(d: dict, P, u, v) -> tuple[np.ndarray, np.ndarray]:
    """n_u, n_v at points that lie on a collapsed edge (``d``: derivatives up to second order
    there, from ``bezier.evaluate``; ``P`` the control nets, per point or one)."""
    u = np.atleast_1d(np.asarray(u, dtype=np.float64))
    v = np.atleast_1d(np.asarray(v, dtype=np.float64))
    puuv, puvv = _mixed_third(P, u, v)
    du = np.linalg.norm(d["dp_du"], axis=-1)
    dv = np.linalg.norm(d["dp_dv"], axis=-1)
    use_v = du <= dv  # p_u vanishes: the edge v = v0 collapsed
    n_u = np.empty(du.shape + (3,))
    n_v = np.empty(du.shape + (3,))
    a, b = use_v, ~use_v
    # v = v0 collapsed: as written above.
    n_u[a], n_v[a] = _limit_v_collapse(d["dp_dv"][a], d["d2p_dudv"][a], d["d2p_dv2"][a], puuv[a], puvv[a],
                                       np.where(v[a] < 0.5, 1.0, -1.0))
    # u = u0 collapsed: swap u and v (p_v = 0); the swapped patch's normal is -n, its "n_u" is
    # -n_v and its "n_v" is -n_u.
    sw_u, sw_v = _limit_v_collapse(d["dp_du"][b], d["d2p_dudv"][b], d["d2p_du2"][b], puvv[b], puuv[b],
                                   np.where(u[b] < 0.5, 1.0, -1.0))
    n_u[b], n_v[b] = -sw_v, -sw_u
    return n_u, n_v


def point_derivatives(P, d: dict, u, v, scale, patch=None) -> tuple[np.ndarray, np.ndarray]:
    """n_u, n_v at scattered points (``d`` from ``bezier.evaluate`` with the normal added, as
    ``teapot.evaluate_points`` gives), limits at collapsed edges included.  ``P``: one control
    net (4, 4, 3), one per point (M, 4, 4, 3), or with ``patch`` (the index of each point's net) a
    table of them (K, 4, 4, 3), of which only the collapsed points' nets are gathered."""
    n_u, n_v, m_len = _grid_interior(d)  # per component: the same formulas as bump.normal_derivatives
    # |p_u x p_v| counts as zero: the test ``core.bezier.unit_normal`` uses (and grid_derivatives)
    scale = np.broadcast_to(scale, m_len.shape)
    bad = ~(m_len > bezier.DEGENERATE_RTOL * scale * scale)
    if np.any(bad):
        u = np.broadcast_to(np.asarray(u, dtype=np.float64), bad.shape)
        v = np.broadcast_to(np.asarray(v, dtype=np.float64), bad.shape)
        if patch is not None:
            Pb = P[np.broadcast_to(patch, bad.shape)[bad]]
        else:
            Pb = P[bad] if np.ndim(P) == 4 else P
        sub = {k: d[k][bad] for k in ("dp_du", "dp_dv", "d2p_du2", "d2p_dudv", "d2p_dv2")}
        n_u[bad], n_v[bad] = limit_derivatives(sub, Pb, u[bad], v[bad])
    return n_u, n_v


def teapot_point_derivatives(patch, u, v, d: dict | None = None, patch_set=None) -> tuple[np.ndarray, np.ndarray]:
    """n_u, n_v of the teapot (or of ``patch_set``) at (patch index, u, v) points (the same at
    any size: n does not change when p is scaled)."""
    from . import teapot

    ps = teapot.patch_set_or_teapot(patch_set)
    patch = np.asarray(patch)
    if d is None:
        d = ps.evaluate_points(patch, u, v)
    P = ps.patches()  # only the collapsed points' nets are gathered
    return point_derivatives(P, d, u, v, ps.patch_scales()[patch], patch=np.broadcast_to(patch, np.shape(u)))


def grid_derivatives(grid: dict, P, resolution: int,
                     rows: slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
    """n_u, n_v on the (K, R, N+1, 3) grids of ``teapot.evaluate_grid(..., second=True,
    rows=rows)`` for the control nets ``P`` (K, 4, 4, 3); limits at collapsed edges included."""
    n_u, n_v, m_len = _grid_interior(grid)
    scale = bezier.patch_scale(P)[:, None, None]
    bad = ~(m_len > bezier.DEGENERATE_RTOL * scale * scale)
    if np.any(bad):
        k, row, col = np.nonzero(bad)
        t = np.linspace(0.0, 1.0, resolution + 1)
        sub = {key: grid[key][k, row, col] for key in ("dp_du", "dp_dv", "d2p_du2", "d2p_dudv", "d2p_dv2")}
        n_u[k, row, col], n_v[k, row, col] = limit_derivatives(sub, P[k], t[col], t[rows][row])
    return n_u, n_v


def _cross_sum(x, y, z, w):
    """x x y + z x w from component arrays (lists of three), with in-place updates (fewer
    temporaries: these run on the mesh builder's whole grids)."""
    out = []
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        c = x[j] * y[k]
        c -= x[k] * y[j]
        c += z[j] * w[k]
        c -= z[k] * w[j]
        out.append(c)
    return out


def _grid_interior(grid: dict):
    """``bump.normal_derivatives`` on whole grids, per component on contiguous arrays
    (np.cross on (..., 3) views costs several times more); also |m|.  Collapsed points come
    out as 0 (overwritten by the caller)."""
    comp = {key: [grid[key][..., c] for c in range(3)]
            for key in ("dp_du", "dp_dv", "d2p_du2", "d2p_dudv", "d2p_dv2", "normal")}
    a, b, n = comp["dp_du"], comp["dp_dv"], comp["normal"]
    # |m| = n . m where n is m's direction (it is, away from collapsed edges)
    m_len = a[1] * b[2]
    m_len -= a[2] * b[1]
    m_len *= n[0]
    for i, j, k in ((1, 2, 0), (2, 0, 1)):
        m_len += n[i] * (a[j] * b[k] - a[k] * b[j])
    np.abs(m_len, out=m_len)
    inv = np.divide(1.0, m_len, out=np.zeros_like(m_len), where=m_len > 0)
    shape_ = grid["dp_du"].shape
    out = []
    for mu in (_cross_sum(comp["d2p_du2"], b, a, comp["d2p_dudv"]),
               _cross_sum(comp["d2p_dudv"], b, a, comp["d2p_dv2"])):
        along = n[0] * mu[0]
        along += n[1] * mu[1]
        along += n[2] * mu[2]
        # Same memory order as the grid's derivatives (components apart): contiguous writes below.
        dn = np.moveaxis(np.empty((3,) + shape_[:-1]), 0, -1)
        for c in range(3):
            mu[c] -= n[c] * along
            np.multiply(mu[c], inv, out=dn[..., c])
        out.append(dn)
    return out[0], out[1], m_len


def principal_curvatures(dp_du, dp_dv, n_u, n_v) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues k1 <= k2 of the derivative of the Gauss map (n_u = k p_u along a principal
    direction; a sphere of radius r with outward n has k = 1/r).  p + h n folds where
    1 + h k <= 0 for one of them.  NaN where the tangents are degenerate."""
    E, F, G = bump.dot(dp_du, dp_du), bump.dot(dp_du, dp_dv), bump.dot(dp_dv, dp_dv)
    # [n_u n_v] = [p_u p_v] A with A = (J^T J)^-1 J^T [n_u n_v]
    b11, b12 = bump.dot(dp_du, n_u), bump.dot(dp_du, n_v)
    b21, b22 = bump.dot(dp_dv, n_u), bump.dot(dp_dv, n_v)
    det = E * G - F * F
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        a11 = (G * b11 - F * b21) * inv
        a12 = (G * b12 - F * b22) * inv
        a21 = (E * b21 - F * b11) * inv
        a22 = (E * b22 - F * b12) * inv
        half_trace = 0.5 * (a11 + a22)
        disc = np.sqrt(np.maximum(half_trace * half_trace - (a11 * a22 - a12 * a21), 0.0))
    return half_trace - disc, half_trace + disc
