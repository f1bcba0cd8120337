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

Triangles whose UVs are degenerate (|det T| at most ``DEGENERATE_UV`` times the largest |T|
entry squared) and faces of zero area take no part; a group left with no face at all gets a
zero frame and is counted in ``MeshFrames.empty_groups``.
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
    corner_group: np.ndarray  # (C,) group of each corner: one per (vertex, UV coordinate)
    group_vertex: np.ndarray  # (G,) the vertex of each group
    empty_groups: int  # groups with no usable face (their frame is zero)
    degenerate_triangles: int  # fan triangles skipped for degenerate UVs or zero area


def corner_groups(corner_verts, corner_uv):
    """(corner_group (C,), group_vertex (G,)): corners grouped by their vertex and exact UV (the
    float32 bits Blender stores: corners of one island share a UV bit for bit)."""
    corner_verts = np.asarray(corner_verts, dtype=np.int64).reshape(-1)
    uv_bits = np.ascontiguousarray(np.asarray(corner_uv, dtype=np.float32).reshape(-1, 2)).view(np.uint32)
    keys = np.column_stack((corner_verts, uv_bits[:, 0].astype(np.int64), uv_bits[:, 1].astype(np.int64)))
    unique, corner_group = np.unique(keys, axis=0, return_inverse=True)
    return corner_group.reshape(-1), unique[:, 0]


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
    group, group_vertex = corner_groups(corner_verts, corner_uv)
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
                      int(np.count_nonzero(~has)), skipped)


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
