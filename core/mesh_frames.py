# SPDX-License-Identifier: GPL-3.0-or-later
"""Tangent frames of any UV-mapped polygon mesh: the UV map's Jacobian and the normals' one.

Pure numpy (no bpy).  For a triangle with corners p0, p1, p2, UVs t0, t1, t2 and corner normals
n0, n1, n2 (E = [p1-p0 | p2-p0], T = [t1-t0 | t2-t0], N = [n1-n0 | n2-n0]) the affine map that
interpolates them over the triangle has

    [dp/du | dp/dv] = E T^-1,      [dn/du | dn/dv] = N T^-1,

constant over the triangle.  A polygon is cut into the fan (0, k, k+1); its Jacobian is the
area-weighted mean of its triangles'.  A frame per corner is then the area-weighted mean over
the faces around the corner's vertex *on the same side of any UV seam*: corners are grouped by
(vertex, UV coordinate), so a vertex on a seam gets one frame per UV island, each from its own
island's faces only (across a seam u and v jump, and their Jacobians belong to other charts).

One kind of seam is pooled over (``frame_groups``): where the UVs on the two sides of an edge
differ by the same translation at both its ends -- the wrap-around of a periodic map (a UV
sphere's u = 0 | 1, a cylinder's, a torus's) -- the two sides are one chart shifted, their
Jacobians are comparable, and a one-sided mean would be first-order wrong (the tangent turned
by half a face: 20 % on a 16-segment sphere, measured).  Mirrored or rotated seams, and poles
(where neighbouring corners' UVs differ by different amounts), stay apart.

Triangles whose UVs are degenerate (|det T| at most ``DEGENERATE_UV`` times the largest |T|
entry squared) and faces of zero area take no part; a group left with no face at all gets a
zero frame and is counted in ``MeshFrames.empty_groups`` (``without_uv_motion`` gives such
corners the frame of a UV map that does not move there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# |det T| <= DEGENERATE_UV max|T_ij|^2: the triangle's UVs are (nearly) collinear and T^-1 is
# numerically meaningless.  float32 UVs have a relative precision of 6e-8; 1e-7 sits just above it.
DEGENERATE_UV = 1e-7


@dataclass(frozen=True)
class MeshFrames:
    """Per-corner frames (float64, (C, 3) each) and the grouping they were averaged over."""

    dp_du: np.ndarray
    dp_dv: np.ndarray
    dn_du: np.ndarray
    dn_dv: np.ndarray
    corner_group: np.ndarray  # (C,) frame group of each corner (``frame_groups``)
    group_vertex: np.ndarray  # (G,) the vertex of each group
    empty_groups: int  # groups with no usable face (their frame is zero)
    corner_empty: np.ndarray  # (C,) bool: the corner's group has no usable face
    degenerate_triangles: int  # fan triangles skipped for degenerate UVs or zero area


def corner_groups(corner_verts, corner_uv):
    """(corner_group (C,), group_vertex (G,)): corners grouped by their vertex and exact UV (the
    float32 bits Blender stores: corners of one island share a UV bit for bit)."""
    corner_verts = np.asarray(corner_verts, dtype=np.int64).reshape(-1)
    uv_bits = np.ascontiguousarray(np.asarray(corner_uv, dtype=np.float32).reshape(-1, 2)).view(np.uint32)
    keys = np.column_stack((corner_verts, uv_bits[:, 0].astype(np.int64), uv_bits[:, 1].astype(np.int64)))
    unique, corner_group = np.unique(keys, axis=0, return_inverse=True)
    return corner_group.reshape(-1), unique[:, 0]


# Two translations agree when they differ by at most this times the UVs' extent (float32 UVs).
SAME_SHIFT = 1e-5


def frame_groups(corner_verts, corner_uv, loop_starts, loop_totals):
    """(corner_group (C,), group_vertex (G,)): ``corner_groups`` merged across translation seams
    (the module docstring), through the edges that exactly two faces share."""
    corner_verts = np.asarray(corner_verts, dtype=np.int64).reshape(-1)
    uv = np.asarray(corner_uv, dtype=np.float64).reshape(-1, 2)
    group, group_vertex = corner_groups(corner_verts, corner_uv)
    starts = np.asarray(loop_starts, dtype=np.int64).reshape(-1)
    totals = np.asarray(loop_totals, dtype=np.int64).reshape(-1)
    if len(starts) == 0:
        return group, group_vertex
    corner = _corner_order(starts, totals)  # corners face after face
    first = np.repeat(np.cumsum(totals) - totals, totals)
    position = np.arange(len(corner)) - first  # index within the face
    nxt = corner[first + (position + 1) % np.repeat(totals, totals)]
    a, b = corner_verts[corner], corner_verts[nxt]
    key = np.minimum(a, b) * (int(corner_verts.max()) + 1) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    k = key[order]
    # edges of exactly two face sides: k[i] == k[i + 1], not k[i - 1], not k[i + 2]
    same = np.flatnonzero(k[:-1] == k[1:])
    if len(same) == 0:
        return group, group_vertex
    lone = np.ones(len(same), dtype=bool)
    lone &= (same == 0) | (k[np.maximum(same - 1, 0)] != k[same])
    lone &= (same + 2 >= len(k)) | (k[np.minimum(same + 2, len(k) - 1)] != k[same])
    i, j = order[same[lone]], order[same[lone] + 1]
    c1, c1n, c2, c2n = corner[i], nxt[i], corner[j], nxt[j]
    flipped = corner_verts[c1] != corner_verts[c2]  # the usual case: the faces run the edge both ways
    m0 = np.where(flipped, c2n, c2)  # the side-2 corner at c1's vertex
    m1 = np.where(flipped, c2, c2n)  # ... at c1n's
    d0, d1 = uv[c1] - uv[m0], uv[c1n] - uv[m1]
    extent = max(float(np.ptp(uv, axis=0).max()), 1e-30)
    shifted = (np.abs(d0 - d1).max(axis=1) <= SAME_SHIFT * extent) & (np.abs(d0).max(axis=1) > SAME_SHIFT * extent)
    pairs = np.concatenate((np.column_stack((group[c1[shifted]], group[m0[shifted]])),
                            np.column_stack((group[c1n[shifted]], group[m1[shifted]]))))
    if len(pairs) == 0:
        return group, group_vertex
    label = np.arange(len(group_vertex))
    while True:  # connected components by repeated minimum over the pairs (seams: a few rounds)
        low = np.minimum(label[pairs[:, 0]], label[pairs[:, 1]])
        before = label.copy()
        np.minimum.at(label, pairs[:, 0], low)
        np.minimum.at(label, pairs[:, 1], low)
        label = label[label]
        if np.array_equal(label, before):
            break
    roots, merged = np.unique(label, return_inverse=True)
    return merged.reshape(-1)[group], group_vertex[roots]


def fan_triangles(loop_starts, loop_totals):
    """(T, 3) corner indices of each polygon's fan (0, k, k+1), and (T,) the polygon of each."""
    starts = np.asarray(loop_starts, dtype=np.int64).reshape(-1)
    totals = np.asarray(loop_totals, dtype=np.int64).reshape(-1)
    if np.any(totals < 3):
        raise ValueError("every face needs at least 3 corners")
    per_face = totals - 2
    face = np.repeat(np.arange(len(starts)), per_face)
    # k = 1 .. total-2 within each face
    first = np.cumsum(per_face) - per_face
    k = np.arange(per_face.sum()) - np.repeat(first, per_face) + 1
    base = starts[face]
    return np.column_stack((base, base + k, base + k + 1)), face


def face_jacobians(positions, corner_verts, loop_starts, loop_totals, corner_uv, corner_normals):
    """Per face (float64): (J (F, 3, 2) of p, K (F, 3, 2) of n, area (F,), skipped triangles).
    J[:, :, 0] = dp/du, J[:, :, 1] = dp/dv; each the area-weighted mean over the face's fan."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    corner_verts = np.asarray(corner_verts, dtype=np.int64).reshape(-1)
    uv = np.asarray(corner_uv, dtype=np.float64).reshape(-1, 2)
    normals = np.asarray(corner_normals, dtype=np.float64).reshape(-1, 3)
    tri, face = fan_triangles(loop_starts, loop_totals)
    faces = len(np.asarray(loop_starts).reshape(-1))
    p = positions[corner_verts[tri]]  # (T, 3 corners, 3)
    E = np.stack((p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=-1)  # (T, 3, 2)
    t = uv[tri]
    T = np.stack((t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=-1)  # (T, 2, 2): columns t1-t0, t2-t0
    n = normals[tri]
    N = np.stack((n[:, 1] - n[:, 0], n[:, 2] - n[:, 0]), axis=-1)
    det = T[:, 0, 0] * T[:, 1, 1] - T[:, 0, 1] * T[:, 1, 0]
    scale = np.abs(T).reshape(len(T), -1).max(axis=1) if len(T) else np.zeros(0)
    area = 0.5 * np.linalg.norm(np.cross(E[:, :, 0], E[:, :, 1]), axis=1)
    ok = (np.abs(det) > DEGENERATE_UV * scale * scale) & (area > 0.0)
    safe = np.where(ok, det, 1.0)
    # T^-1 = [[T11, -T01], [-T10, T00]] / det
    inv = np.empty_like(T)
    inv[:, 0, 0] = T[:, 1, 1] / safe
    inv[:, 0, 1] = -T[:, 0, 1] / safe
    inv[:, 1, 0] = -T[:, 1, 0] / safe
    inv[:, 1, 1] = T[:, 0, 0] / safe
    w = np.where(ok, area, 0.0)
    J_tri = np.einsum("tij,tjk->tik", E, inv) * w[:, None, None]
    K_tri = np.einsum("tij,tjk->tik", N, inv) * w[:, None, None]
    J = np.zeros((faces, 3, 2))
    K = np.zeros((faces, 3, 2))
    face_area = np.zeros(faces)
    np.add.at(J, face, J_tri)
    np.add.at(K, face, K_tri)
    np.add.at(face_area, face, w)
    has = face_area > 0.0
    J[has] /= face_area[has, None, None]
    K[has] /= face_area[has, None, None]
    return J, K, face_area, int(np.count_nonzero(~ok))


def mesh_frames(positions, corner_verts, loop_starts, loop_totals, corner_uv, corner_normals) -> MeshFrames:
    """Per-corner dp/du, dp/dv, dn/du, dn/dv of a polygon mesh (see the module docstring).
    ``positions`` (V, 3); ``corner_verts`` (C,); ``loop_starts``, ``loop_totals`` (F,) the faces'
    corner runs; ``corner_uv`` (C, 2); ``corner_normals`` (C, 3) unit normals."""
    corner_verts = np.asarray(corner_verts, dtype=np.int64).reshape(-1)
    starts = np.asarray(loop_starts, dtype=np.int64).reshape(-1)
    totals = np.asarray(loop_totals, dtype=np.int64).reshape(-1)
    corners = len(corner_verts)
    if np.asarray(corner_uv).reshape(-1, 2).shape[0] != corners or np.asarray(corner_normals).reshape(-1, 3).shape[0] != corners:
        raise ValueError("corner_uv and corner_normals need one row per corner")
    J, K, area, skipped = face_jacobians(positions, corner_verts, starts, totals, corner_uv, corner_normals)
    group, group_vertex = frame_groups(corner_verts, corner_uv, starts, totals)
    corner_face = np.empty(corners, dtype=np.int64)
    corner_face[_corner_order(starts, totals)] = np.repeat(np.arange(len(starts)), totals)
    w = area[corner_face]
    groups = len(group_vertex)
    sums = np.zeros((groups, 4, 3))
    weight = np.zeros(groups)
    values = np.stack((J[:, :, 0], J[:, :, 1], K[:, :, 0], K[:, :, 1]), axis=1)[corner_face] * w[:, None, None]
    np.add.at(sums, group, values)
    np.add.at(weight, group, w)
    has = weight > 0.0
    sums[has] /= weight[has, None, None]
    per_corner = sums[group]
    return MeshFrames(per_corner[:, 0], per_corner[:, 1], per_corner[:, 2], per_corner[:, 3], group, group_vertex,
                      int(np.count_nonzero(~has)), ~has[group], skipped)


def tangential(vectors, normals) -> np.ndarray:
    """``vectors`` with their component along the unit ``normals`` removed (float64).  The mean
    Jacobian around a vertex spans a plane a little off the mesh's smooth normal there; the
    bump tilts that normal, so its frame must lie in the normal's tangent plane (p_u x p_v then
    points along n, as on a patch, and n_u, n_v are tangent, as a unit normal's derivatives are)."""
    v = np.asarray(vectors, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    n = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-30)
    return v - np.einsum("...i,...i->...", v, n)[..., None] * n


def mirrored(dp_du, dp_dv, normals) -> np.ndarray:
    """Where the UV map is mirrored against the normal (n . (p_u x p_v) < 0): there the first-order
    bump formula, written for a patch's orientation, tilts the normal the wrong way."""
    return np.einsum("...i,...i->...", np.cross(dp_du, dp_dv), np.asarray(normals, dtype=np.float64)) < 0


# Length of the tangents ``without_uv_motion`` gives, relative to the mesh's size: the bump's
# tilt is about |g| / |dp/du|, so 1e6 leaves the normal within 1e-6 |g| radians of n.
STILL_TANGENT = 1e6


def without_uv_motion(dp_du, dp_dv, normals, mask, size: float = 1.0):
    """dp_du, dp_dv with the ``mask``ed rows replaced by long tangents (``STILL_TANGENT`` times
    ``size``) perpendicular to ``normals`` and to each other: where the UV map collapses a face
    to a point, u and v do not change along the surface, dp/du is unbounded and the pattern
    cannot tilt the normal.  A zero frame would make the bump normal zero (a black shading)."""
    dp_du = np.array(dp_du, dtype=np.float64)
    dp_dv = np.array(dp_dv, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return dp_du, dp_dv
    n = np.asarray(normals, dtype=np.float64)[mask]
    axis = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    t = np.cross(n, axis)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(n, t)
    length = STILL_TANGENT * max(float(size), 1e-30)
    dp_du[mask] = length * t
    dp_dv[mask] = length * b
    return dp_du, dp_dv


def _corner_order(starts, totals):
    """The corner indices face after face: faces' runs may lie anywhere in the corner array."""
    if len(starts) == 0:
        return np.zeros(0, dtype=np.int64)
    first = np.cumsum(totals) - totals
    return np.repeat(starts - first, totals) + np.arange(totals.sum())


def group_means(values, corner_group, groups: int):
    """The per-group mean of per-corner ``values`` (C, k): e.g. one normal per (vertex, UV)."""
    values = np.asarray(values, dtype=np.float64)
    sums = np.zeros((groups,) + values.shape[1:])
    np.add.at(sums, corner_group, values)
    counts = np.bincount(corner_group, minlength=groups).astype(np.float64)
    return sums / np.maximum(counts, 1.0).reshape((-1,) + (1,) * (values.ndim - 1))


def uv_sphere_frame(u, v, radius: float = 1.0) -> dict:
    """The exact frame of Blender's UV sphere in its own UV map's parametrisation (float64):
    phi = 2 pi (u - 1/2), theta = pi (1 - v), p = r (sin theta cos phi, sin theta sin phi,
    cos theta); returns {'position', 'dp_du', 'dp_dv', 'normal'} ((..., 3) each).  The outward
    normal is p / r, and dp_du x dp_dv points along it (the map is not mirrored)."""
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    phi = 2.0 * np.pi * (u - 0.5)
    theta = np.pi * (1.0 - v)
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi)
    n = np.stack((st * cp, st * sp, ct), axis=-1)
    dp_dphi = radius * np.stack((-st * sp, st * cp, np.zeros_like(st)), axis=-1)
    dp_dtheta = radius * np.stack((ct * cp, ct * sp, -st), axis=-1)
    return {"position": radius * n, "dp_du": 2.0 * np.pi * dp_dphi, "dp_dv": -np.pi * dp_dtheta, "normal": n}
