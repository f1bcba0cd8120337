"""Frames of any UV-mapped mesh (core.mesh_frames) against float64 references written here:
a per-corner loop over the faces with numpy's solver, and the UV sphere's closed form."""

import math

import numpy as np
import pytest

from analytic_bump.core import mesh_frames


def uv_sphere(segments, rings, radius=1.0):
    """Blender's UV sphere layout, built here: a vertex per (ring, segment) plus the two poles,
    quads between rings and triangle fans at the poles, UVs per corner (the seam column u = 1
    on the same vertices as u = 0; each pole corner at its face's middle u)."""
    positions, index = [], {}
    for j in range(1, rings):
        theta = math.pi * j / rings
        for i in range(segments):
            phi = 2 * math.pi * (i / segments - 0.5)
            index[(i, j)] = len(positions)
            positions.append((math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)))
    top, bottom = len(positions), len(positions) + 1
    positions += [(0, 0, 1), (0, 0, -1)]
    faces, uvs = [], []

    def vert(i, j):
        return index[(i % segments, j)]

    def uv(i, j):
        return (i / segments, 1 - j / rings)

    for i in range(segments):
        faces.append([top, vert(i, 1), vert(i + 1, 1)])
        uvs.append([((i + 0.5) / segments, 1.0), uv(i, 1), uv(i + 1, 1)])
        for j in range(1, rings - 1):
            faces.append([vert(i, j), vert(i, j + 1), vert(i + 1, j + 1), vert(i + 1, j)])
            uvs.append([uv(i, j), uv(i, j + 1), uv(i + 1, j + 1), uv(i + 1, j)])
        faces.append([bottom, vert(i + 1, rings - 1), vert(i, rings - 1)])
        uvs.append([((i + 0.5) / segments, 0.0), uv(i + 1, rings - 1), uv(i, rings - 1)])
    return flat_mesh(np.array(positions) * radius, faces, uvs)


def flat_mesh(positions, faces, uvs):
    totals = np.array([len(f) for f in faces])
    starts = np.cumsum(totals) - totals
    return {"positions": np.asarray(positions, dtype=np.float64), "corner_verts": np.concatenate(faces),
            "loop_starts": starts, "loop_totals": totals,
            "corner_uv": np.array([c for f in uvs for c in f], dtype=np.float32)}


def vertex_normals(mesh):
    """Unit normals per corner: the area-weighted face normals summed per vertex."""
    acc = np.zeros_like(mesh["positions"])
    for s, n in zip(mesh["loop_starts"], mesh["loop_totals"]):
        idx = mesh["corner_verts"][s:s + n]
        p = mesh["positions"][idx]
        for k in range(1, n - 1):
            acc[idx] += np.cross(p[k] - p[0], p[k + 1] - p[0])
    acc /= np.linalg.norm(acc, axis=1, keepdims=True)
    return acc[mesh["corner_verts"]]


def reference_frames(mesh, normals):
    """Per corner, a plain loop: each face's fan triangles solved one by one (numpy.linalg.solve
    on T^T X^T = E^T), the face's Jacobian their area-weighted mean, each corner's the mean of the
    faces around its vertex with the same UV, weighted by the faces' areas -- and with the faces
    across a wrap-around seam (a union-find over the edges' two sides)."""
    pos, cv, uv = mesh["positions"], mesh["corner_verts"], mesh["corner_uv"].astype(np.float64)
    per_face = []
    for s, n in zip(mesh["loop_starts"], mesh["loop_totals"]):
        total, area = np.zeros((3, 4)), 0.0
        for k in range(1, n - 1):
            c = [s, s + k, s + k + 1]
            E = np.column_stack((pos[cv[c[1]]] - pos[cv[c[0]]], pos[cv[c[2]]] - pos[cv[c[0]]]))
            N = np.column_stack((normals[c[1]] - normals[c[0]], normals[c[2]] - normals[c[0]]))
            T = np.column_stack((uv[c[1]] - uv[c[0]], uv[c[2]] - uv[c[0]]))
            a = 0.5 * np.linalg.norm(np.cross(E[:, 0], E[:, 1]))
            if abs(np.linalg.det(T)) < 1e-12 or a == 0:
                continue
            X = np.linalg.solve(T.T, np.vstack((E, N)).T).T  # (6, 2): [E; N] T^-1
            total += a * np.column_stack((X[:3], X[3:]))
            area += a
        per_face.append((total / area if area else total, area))
    parent = {}

    def key(c):
        return (int(cv[c]), float(uv[c, 0]), float(uv[c, 1]))

    def root(k):
        while parent.get(k, k) != k:
            k = parent[k]
        return k

    # wrap-around seams: an edge whose two sides' UVs differ by one translation at both ends
    sides = {}
    for s, n in zip(mesh["loop_starts"], mesh["loop_totals"]):
        for q in range(n):
            c, d = s + q, s + (q + 1) % n
            sides.setdefault(frozenset((int(cv[c]), int(cv[d]))), []).append({int(cv[c]): c, int(cv[d]): d})
    for edge, found in sides.items():
        if len(found) != 2:
            continue
        va, vb = sorted(edge)
        shift_a = uv[found[0][va]] - uv[found[1][va]]
        shift_b = uv[found[0][vb]] - uv[found[1][vb]]
        if np.abs(shift_a - shift_b).max() < 1e-6 and np.abs(shift_a).max() > 1e-6:
            for v in (va, vb):
                ra, rb = root(key(found[0][v])), root(key(found[1][v]))
                if ra != rb:
                    parent[ra] = rb
    groups = {}
    for f, (s, n) in enumerate(zip(mesh["loop_starts"], mesh["loop_totals"])):
        for c in range(s, s + n):
            X, a = per_face[f]
            acc = groups.setdefault(root(key(c)), [np.zeros((3, 4)), 0.0])
            acc[0] += a * X
            acc[1] += a
    out = np.zeros((len(cv), 3, 4))
    for c in range(len(cv)):
        X, a = groups[root(key(c))]
        out[c] = X / a
    return out


def frames_of(mesh, normals):
    return mesh_frames.mesh_frames(mesh["positions"], mesh["corner_verts"], mesh["loop_starts"],
                                   mesh["loop_totals"], mesh["corner_uv"], normals)


def stacked(fr):
    return np.stack((fr.dp_du, fr.dp_dv, fr.dn_du, fr.dn_dv), axis=-1)


def test_the_sphere_matches_the_reference_loop():
    mesh = uv_sphere(12, 6)
    normals = vertex_normals(mesh)
    fr = frames_of(mesh, normals)
    ref = reference_frames(mesh, normals)
    # measured 2.3e-15 (float64 rounding of the same sums in another order)
    assert np.abs(stacked(fr) - ref).max() < 1e-12
    assert fr.empty_groups == 0 and fr.degenerate_triangles == 0


def test_a_seam_vertex_gets_a_frame_per_island():
    """Two unit squares sharing an edge, each its own UV island at its own scale: the shared
    vertices get each island's own Jacobian, not their mean (a vertex-only grouping gives it)."""
    positions = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2, 1, 0)]
    faces = [[0, 1, 2, 3], [1, 4, 5, 2]]
    uvs = [[(0, 0), (0.5, 0), (0.5, 0.5), (0, 0.5)],  # scale 2: dp/du = (2, 0, 0)
           [(0.6, 0), (0.85, 0), (0.85, 0.25), (0.6, 0.25)]]  # scale 4
    mesh = flat_mesh(positions, faces, uvs)
    normals = np.tile((0.0, 0.0, 1.0), (8, 1))
    fr = frames_of(mesh, normals)
    assert np.allclose(fr.dp_du[:4], (2, 0, 0)) and np.allclose(fr.dp_dv[:4], (0, 2, 0))
    assert np.allclose(fr.dp_du[4:], (4, 0, 0)) and np.allclose(fr.dp_dv[4:], (0, 4, 0))
    assert len(fr.group_vertex) == 8  # vertices 1 and 2 twice
    assert np.allclose(stacked(fr), reference_frames(mesh, normals))


def test_faces_are_weighted_by_area():
    """A vertex between a large and a small face of different UV scales gets the area-weighted
    mean: (4 * 1 + 1 * 3) / 5 along u, worked out by hand."""
    positions = [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0), (-1, 0, 0), (-1, 1, 0), (0, 1, 0)]
    faces = [[0, 1, 2, 3], [4, 0, 6, 5]]
    # face 0: 2 x 2 over 2 x 2 in UV (dp/du = 1); face 1: 1 x 1 over 1/3 x 1 (dp/du = 3)
    uvs = [[(0, 0), (2, 0), (2, 2), (0, 2)], [(-1 / 3, 0), (0, 0), (0, 1), (-1 / 3, 1)]]
    mesh = flat_mesh(positions, faces, uvs)
    normals = np.tile((0.0, 0.0, 1.0), (8, 1))
    fr = frames_of(mesh, normals)
    corner_of_vertex0 = 0
    assert fr.dp_du[corner_of_vertex0] == pytest.approx((7 / 5, 0, 0))
    assert fr.dp_dv[corner_of_vertex0] == pytest.approx((0, 1, 0))


def test_degenerate_uvs_are_skipped_and_counted():
    positions = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (5, 5, 5)]
    faces = [[0, 1, 2], [1, 3, 2]]
    uvs = [[(0, 0), (1, 0), (1, 1)], [(0.2, 0.2), (0.2, 0.2), (0.2, 0.2)]]  # the second: one point
    mesh = flat_mesh(positions, faces, uvs)
    fr = frames_of(mesh, np.tile((0.0, 0.0, 1.0), (6, 1)))
    assert fr.degenerate_triangles == 1
    assert fr.empty_groups == 3  # the collapsed face's three corners: no other face shares their UV
    assert np.all(np.isfinite(stacked(fr)))
    assert np.allclose(fr.dp_du[:3], (1, 0, 0)) and np.allclose(fr.dp_dv[:3], (0, 1, 0))
    assert fr.corner_empty.tolist() == [False] * 3 + [True] * 3


def test_a_collapsed_uv_face_leaves_the_normal_unbumped():
    """Where no face gives a frame, the long tangents keep the bump normal within 1e-4 degrees
    of n for a gradient (1, 1): measured 8.1e-5 (sqrt 2 / STILL_TANGENT radians); a zero frame
    would give a zero normal."""
    from analytic_bump.core import bump

    normals = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [1.0, 0.0, 0.0]])
    zero = np.zeros((3, 3))
    du, dv = mesh_frames.without_uv_motion(zero, zero, normals, [True, True, False])
    assert np.allclose(du[2], 0) and np.allclose(dv[2], 0)
    for k in range(2):
        assert abs(du[k] @ normals[k]) < 1e-9 and abs(dv[k] @ normals[k]) < 1e-9 and abs(du[k] @ dv[k]) < 1e-3
        assert np.dot(np.cross(du[k], dv[k]), normals[k]) > 0
    tilted = bump.first_order_normal(du[:2], dv[:2], normals[:2], np.ones(2), np.ones(2))
    assert bump.angle_deg(tilted, normals[:2]).max() < 1e-4


def test_the_sphere_frame_converges_to_the_closed_form():
    """Away from the poles the averaged frame approaches the true sphere's with the mesh:
    measured median relative error of dp/du, dp/dv and dn/du 1.5e-2 at 32 x 16 and 3.6-3.7e-3 at
    64 x 32 (second order: 0.24 per halving of the spacing)."""
    errors = []
    for segments in (32, 64):
        mesh = uv_sphere(segments, segments // 2)
        fr = frames_of(mesh, vertex_normals(mesh))
        uv = mesh["corner_uv"].astype(np.float64)
        away = np.abs(uv[:, 1] - 0.5) < 0.4  # the poles' dp/du is 0
        exact = mesh_frames.uv_sphere_frame(uv[away, 0], uv[away, 1])

        def rel(got, want):
            return np.median(np.linalg.norm(got[away] - want, axis=1) / np.linalg.norm(want, axis=1))

        # dn/du of the unit sphere equals dp/du
        errors.append((rel(fr.dp_du, exact["dp_du"]), rel(fr.dp_dv, exact["dp_dv"]), rel(fr.dn_du, exact["dp_du"])))
    for e32, e64 in zip(*errors):
        assert e64 < 0.3 * e32
        assert e64 < 5e-3


def test_the_sphere_closed_form_is_its_own_derivative():
    u, v, h = 0.3, 0.6, 1e-6
    f = mesh_frames.uv_sphere_frame
    fd_u = (f(u + h, v)["position"] - f(u - h, v)["position"]) / (2 * h)
    fd_v = (f(u, v + h)["position"] - f(u, v - h)["position"]) / (2 * h)
    fr = f(u, v)
    assert np.allclose(fd_u, fr["dp_du"], atol=1e-6) and np.allclose(fd_v, fr["dp_dv"], atol=1e-6)
    assert np.dot(np.cross(fr["dp_du"], fr["dp_dv"]), fr["normal"]) > 0


def test_faces_with_fewer_than_three_corners_are_refused():
    with pytest.raises(ValueError):
        mesh_frames.mesh_frames(np.zeros((2, 3)), [0, 1], [0], [2], np.zeros((2, 2)), np.zeros((2, 3)))


def test_a_wrap_around_seam_is_pooled_so_its_frames_stay_second_order():
    """The sphere's u = 0 | 1 seam: the two sides differ by the translation (1, 0), so the seam
    vertices' frames pool both sides (equal on both, as the closed form is).  Worst relative
    error of dp/du in the band at 16 x 8, measured: 0.061 pooled (the worst ring's own error,
    interior vertices included); split into one-sided means 0.20 (the tangent turned by a
    quarter of a segment's angle)."""
    mesh = uv_sphere(16, 8)
    fr = frames_of(mesh, vertex_normals(mesh))
    uv = mesh["corner_uv"].astype(np.float64)
    away = np.abs(uv[:, 1] - 0.5) < 0.3
    exact = mesh_frames.uv_sphere_frame(uv[away, 0], uv[away, 1])
    rel = np.linalg.norm(fr.dp_du[away] - exact["dp_du"], axis=1) / np.linalg.norm(exact["dp_du"], axis=1)
    assert rel.max() < 0.08
    seam = np.flatnonzero(uv[:, 0] == 1.0)
    other = [np.flatnonzero((mesh["corner_verts"] == mesh["corner_verts"][c]) & (uv[:, 0] == 0.0))[0] for c in seam]
    assert np.array_equal(fr.corner_group[seam], fr.corner_group[other])
    split, _ = mesh_frames.corner_groups(mesh["corner_verts"], mesh["corner_uv"])
    assert not np.array_equal(split[seam], split[other])  # the exact-UV grouping keeps them apart


def test_tangential_frames_lie_in_the_normals_plane_and_mirrors_are_found():
    rng = np.random.default_rng(5)
    v = rng.normal(size=(20, 3))
    n = rng.normal(size=(20, 3)) * 3.0  # not unit: tangential normalises
    t = mesh_frames.tangential(v, n)
    unit = n / np.linalg.norm(n, axis=1, keepdims=True)
    assert np.abs(np.einsum("ij,ij->i", t, unit)).max() < 1e-12
    assert np.allclose(t + np.einsum("ij,ij->i", v, unit)[:, None] * unit, v)
    du, dv = np.array([[1.0, 0, 0], [1.0, 0, 0]]), np.array([[0, 1.0, 0], [0, -1.0, 0]])
    assert mesh_frames.mirrored(du, dv, [[0, 0, 1.0], [0, 0, 1.0]]).tolist() == [False, True]
