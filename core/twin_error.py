"""How far a displaced twin's triangles are from the exact p^ = p + h n, on screen (numpy).

The measurement behind the adaptive twin's targets and tests, independent of the planner's
bound: points are taken inside every triangle (barycentric samples), the mesh's point there is
the linear interpolation of its vertices' p^ (quads split as Blender splits them, folded ones
flipped), the exact point is p^ at the interpolated (u, v),
and both are projected with the camera.  Only samples inside the frame, in front of the camera
and facing it (the exact displaced normal, not occlusion-tested: hidden front faces count too)
are kept.
"""

from __future__ import annotations

import numpy as np

from . import bump, height, teapot

# Barycentric samples per triangle: the centroid, the edge midpoints (where linear
# interpolation errs most along an edge) and three points between.
BARYCENTRIC = np.array([[1 / 3, 1 / 3, 1 / 3], [0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.5, 0.0, 0.5],
                        [2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])


def triangles(topo, positions=None) -> np.ndarray:
    """(T, 3) vertex indices of the topology's faces, quads split along their 0-2 diagonal as
    Blender splits them, and with ``positions`` (V, 3) also as Blender's tessellation flips them:
    along 1-3 where the two halves of the 0-2 split face opposite ways (a folded quad)."""
    sizes = np.diff(np.append(topo.loop_starts, len(topo.corner_verts)))
    cv = topo.corner_verts
    tri = topo.loop_starts[sizes == 3]
    quad = topo.loop_starts[sizes == 4]
    q = [cv[quad + i] for i in range(4)]
    if positions is not None and len(quad):
        p = [positions[x] for x in q]
        d02 = p[2] - p[0]
        folded = np.einsum("ti,ti->t", np.cross(p[1] - p[0], d02), np.cross(p[3] - p[0], d02)) > 0
        q = [np.where(folded, q[(i + 1) % 4], q[i]) for i in range(4)]
    out = [np.stack([cv[tri], cv[tri + 1], cv[tri + 2]], axis=1),
           np.stack([q[0], q[1], q[2]], axis=1),
           np.stack([q[0], q[2], q[3]], axis=1)]
    return np.concatenate(out)


def _surface(settings, patch, uv, size, patch_set=None):
    ps = teapot.patch_set_or_teapot(patch_set)
    d = ps.evaluate_patch_points(patch, uv[:, 0], uv[:, 1])  # 10x evaluate_points' speed here
    pole = ps.pole_axes()[patch]
    h, hu, hv = height.evaluate(settings, uv, pole)
    for key in ("position", "dp_du", "dp_dv", "d2p_du2", "d2p_dudv", "d2p_dv2"):
        d[key] = d[key] * size
    return bump.displaced_position(d, h), d, h, hu, hv


def displaced_vertices(settings, topo, patch_ids, size: float = 1.0) -> np.ndarray:
    """p^ = p + h n at every vertex of the twin ``topo`` (patch positions mapping to
    ``patch_ids``): what Blender's tessellation looks at to cut folded quads."""
    return _surface(settings, np.asarray(patch_ids)[topo.vertex_patch], topo.vertex_uv, size)[0]


def screen_errors(settings, camera, topo, patch_ids, object_matrix=None, size: float = 1.0,
                  max_triangles: int | None = None, seed: int = 0, where: bool = False):
    """Screen distances (pixels) at the visible samples of the twin ``topo`` (an
    ``adaptive_topology.AdaptiveTopology``) whose patch positions map to ``patch_ids``;
    ``max_triangles`` takes a random subset of the triangles (None: all).  With ``where``,
    also the (patch id, u, v) of every kept sample: (errors, patch, uv)."""
    M = np.eye(4) if object_matrix is None else np.asarray(object_matrix, dtype=np.float64)
    patch_ids = np.asarray(patch_ids)
    vpatch = patch_ids[topo.vertex_patch]
    vert_p = displaced_vertices(settings, topo, patch_ids, size)
    tri = triangles(topo, vert_p)
    if max_triangles is not None and len(tri) > max_triangles:
        tri = tri[np.random.default_rng(seed).choice(len(tri), max_triangles, replace=False)]
    out, at_patch, at_uv = [], [], []
    for w in BARYCENTRIC:
        uv = np.einsum("k,tkx->tx", w, topo.vertex_uv[tri])
        mesh_p = np.einsum("k,tkx->tx", w, vert_p[tri])
        patch = vpatch[tri[:, 0]]
        exact, d, h, hu, hv = _surface(settings, patch, uv, size)
        normal = bump.transform_normal(M, bump.displaced_normal(d, h, hu, hv))
        world_e = exact @ M[:3, :3].T + M[:3, 3]
        world_m = mesh_p @ M[:3, :3].T + M[:3, 3]
        xe, ye, de = camera.project(world_e)
        xm, ym, _ = camera.project(world_m)
        if camera.kind == "ORTHO":
            to_cam = -camera.view_direction()
        else:
            to_cam = camera.position() - world_e
        facing = np.einsum("ti,ti->t", normal, np.broadcast_to(to_cam, normal.shape)) > 0
        keep = facing & (de > camera.clip_start) & (xe >= 0) & (xe <= camera.width) & (ye >= 0) & (ye <= camera.height)
        out.append(np.hypot(xe - xm, ye - ym)[keep])
        at_patch.append(patch[keep])
        at_uv.append(uv[keep])
    if where:
        return np.concatenate(out), np.concatenate(at_patch), np.concatenate(at_uv)
    return np.concatenate(out)


def cell_maxima(errors, patch, uv, patch_ids, split: int) -> np.ndarray:
    """Per cell of ``core.planner.cells(patch_ids, split)`` the largest of the ``errors`` whose
    samples (teapot ``patch`` id, ``uv``, as ``screen_errors(..., where=True)`` gives) lie in it;
    0 where a cell has none."""
    where = {int(k): i for i, k in enumerate(patch_ids)}
    patch = np.asarray(patch, dtype=np.int64)
    lookup = np.full(max(max(where, default=0), int(patch.max(initial=0))) + 1, -1, dtype=np.int64)
    for k, i in where.items():
        lookup[k] = i
    position = lookup[np.asarray(patch, dtype=np.int64)]
    if np.any(position < 0):
        raise ValueError("a sample lies on a patch outside patch_ids")
    uv = np.asarray(uv, dtype=np.float64)
    i = np.minimum((uv[:, 0] * split).astype(np.int64), split - 1)
    j = np.minimum((uv[:, 1] * split).astype(np.int64), split - 1)
    out = np.zeros(len(where) * split * split)
    np.maximum.at(out, (position * split + j) * split + i, np.asarray(errors, dtype=np.float64))
    return out


# The verification's barycentric points: the centroid and the edge midpoints (where linear
# interpolation of a quadratic errs most).
VERIFY_BARYCENTRIC = BARYCENTRIC[:4]


def lattice_errors(settings, camera, plan, object_matrix=None, size: float = 1.0, triangles_: int = 2048,
                   seed: int = 0, cells=None):
    """The adaptive twin's verification, without building it: about ``triangles_`` triangles, as many
    from each cell of ``cells`` (a mask over ``plan``'s cells; default its visible ones), each
    a seeded random one of the cell's n_u x n_v lattice quads cut along the cell's diagonal
    (``core.adaptive_topology``'s interior triangles exactly; on the cell's outer ring they
    stand in for its transition strip, whose sides are at least as finely divided), measured
    at ``VERIFY_BARYCENTRIC`` against the exact p + h n.  The cost is the samples', whatever
    the twin's size.  Returns (errors, patch id, uv) of the visible samples."""
    M = np.eye(4) if object_matrix is None else np.asarray(object_matrix, dtype=np.float64)
    S = int(plan.split)
    mask = plan.visible if cells is None else np.asarray(cells, dtype=bool)
    chosen = np.flatnonzero(mask)
    empty = np.zeros(0)
    if not len(chosen):
        return empty, np.zeros(0, dtype=np.int64), np.zeros((0, 2))
    per_cell = max(1, int(triangles_) // len(chosen))
    cell = np.repeat(chosen, per_cell)
    rng = np.random.default_rng(seed)
    rates = plan.rates[cell].astype(np.float64)
    a = np.floor(rng.random(len(cell)) * rates[:, 0])
    b = np.floor(rng.random(len(cell)) * rates[:, 1])
    upper = rng.random(len(cell)) < 0.5
    diag = np.ones(len(cell)) if plan.diagonals is None else np.asarray(plan.diagonals)[cell]
    # The quad's corners from corner 0 (the diagonal's start, adaptive_topology), cut 0-2.
    c00, c10, c11, c01 = (np.stack([a + du, b + dv], axis=1) for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)))
    plus = (diag > 0)[:, None]
    q0, q1, q2, q3 = np.where(plus, c00, c10), np.where(plus, c10, c11), np.where(plus, c11, c01), np.where(plus, c01, c00)
    second = upper[:, None]
    corners = np.stack([q0, np.where(second, q2, q1), np.where(second, q3, q2)], axis=1)  # (T, 3, 2) lattice
    local = corners / rates[:, None, :]
    j, i = np.divmod(cell % (S * S), S)
    vuv = (np.stack([i, j], axis=1)[:, None, :] + np.clip(local, 0.0, 1.0)) / S  # (T, 3, 2) patch uv
    patch = np.asarray(plan.patches)[cell // (S * S)]
    k = len(VERIFY_BARYCENTRIC)
    uv = np.einsum("wk,tkx->wtx", VERIFY_BARYCENTRIC, vuv).reshape(-1, 2)
    all_patch = np.concatenate([np.repeat(patch, 3), np.tile(patch, k)])
    all_uv = np.concatenate([vuv.reshape(-1, 2), uv])
    order = np.argsort(all_patch, kind="stable")  # runs of one patch: evaluate_patch_points' fast path
    surface, d, h, hu, hv = _surface(settings, all_patch[order], all_uv[order], size, plan.patch_set)
    back = np.empty_like(order)
    back[order] = np.arange(len(order))
    nv = 3 * len(cell)
    vert_p, exact = surface[back[:nv]].reshape(-1, 3, 3), surface[back[nv:]]
    at = back[nv:]
    d = {key: arr[at] for key, arr in d.items()}
    normal = bump.transform_normal(M, bump.displaced_normal(d, h[at], hu[at], hv[at]))
    mesh_p = np.einsum("wk,tkx->wtx", VERIFY_BARYCENTRIC, vert_p).reshape(-1, 3)
    world_e = exact @ M[:3, :3].T + M[:3, 3]
    world_m = mesh_p @ M[:3, :3].T + M[:3, 3]
    xe, ye, de = camera.project(world_e)
    xm, ym, _ = camera.project(world_m)
    to_cam = -camera.view_direction() if camera.kind == "ORTHO" else camera.position() - world_e
    facing = np.einsum("ti,ti->t", normal, np.broadcast_to(to_cam, normal.shape)) > 0
    keep = facing & (de > camera.clip_start) & (xe >= 0) & (xe <= camera.width) & (ye >= 0) & (ye <= camera.height)
    patch_all = np.tile(patch, k)
    return np.hypot(xe - xm, ye - ym)[keep], patch_all[keep], uv[keep]
