"""Which way each patch of a set faces, decided from its control points alone.

A patch's normal is p_u x p_v in the data's (row, column) order; the product wants it pointing
out of the solid the patches bound (the teacup's inner wall towards the cavity).  Two pieces of
evidence, both from the data:

* ray parity: from points of a patch, rays leaving on the normal's side cross the set's surface
  an odd number of times if that side is inside the solid (the surface triangulated finely,
  each ray starting on a triangulation vertex, within 53 degrees of the normal);
* consistency across shared edges: two patches meeting along an edge face the same way when
  they run along it in opposite directions (their boundary loops, counter-clockwise in (u, v)).

Patches joined by shared edges are decided together (the majority of all their rays), so a
patch whose own rays are unsure (one seen through an opening) follows its neighbours; where the
shared edges contradict each other (not orientable) each patch keeps its own vote.
"""

from __future__ import annotations

import numpy as np

from . import bezier

# Triangulation of each patch for the ray tests, and where on each patch rays start (grid
# vertices of that triangulation, so a ray's own patch is hit only at t = 0).
SEGMENTS = 8
START_UV = ((4, 4), (2, 2), (6, 6), (2, 6), (6, 2))
RAYS = 9
# Loop direction of each edge's parameter t (``patch_set.edge_uv``) in a counter-clockwise
# boundary loop of the (u, v) square: v0 forwards, u1 forwards, v1 backwards, u0 backwards.
_LOOP_SIGN = {"v0": 1, "u1": 1, "v1": -1, "u0": -1}


def _triangles(P: np.ndarray) -> np.ndarray:
    """(T, 3 [corner], 3) triangles of every patch's SEGMENTS x SEGMENTS grid."""
    g = bezier.evaluate_grid(P, SEGMENTS)["position"]  # (K, v, u, 3)
    a, b, c, d = g[:, :-1, :-1], g[:, :-1, 1:], g[:, 1:, 1:], g[:, 1:, :-1]
    tris = np.concatenate([np.stack([a, b, c], axis=-2), np.stack([a, c, d], axis=-2)], axis=1)
    return tris.reshape(-1, 3, 3)


def _crossings(origins: np.ndarray, dirs: np.ndarray, tris: np.ndarray, t_min: float) -> np.ndarray:
    """Per ray (origins, dirs (R, 3)), how many triangles it crosses at t > t_min
    (Moller-Trumbore), in blocks of rays."""
    v0 = tris[:, 0]
    e1, e2 = tris[:, 1] - v0, tris[:, 2] - v0
    out = np.zeros(len(origins), dtype=np.int64)
    for s in range(0, len(origins), 64):
        o, d = origins[s:s + 64, None, :], dirs[s:s + 64, None, :]
        h = np.cross(d, e2[None])
        a = np.einsum("rtx,tx->rt", h, e1)
        ok = np.abs(a) > 1e-300
        f = 1.0 / np.where(ok, a, 1.0)
        q = o - v0[None]
        bu = f * np.einsum("rtx,rtx->rt", q, h)
        qe = np.cross(q, e1[None])
        bv = f * np.einsum("rtx,rtx->rt", d, qe)
        t = f * np.einsum("tx,rtx->rt", e2, qe)
        hit = ok & (bu >= 0.0) & (bv >= 0.0) & (bu + bv <= 1.0) & (t > t_min)
        out[s:s + 64] = hit.sum(axis=1)
    return out


def inward_votes(P: np.ndarray, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """Per patch (data order), (rays saying its normal points into the solid, rays cast)."""
    P = np.asarray(P, dtype=np.float64)
    K = len(P)
    tris = _triangles(P)
    pts = P.reshape(-1, 3)
    size = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    uv = np.array(START_UV, dtype=np.float64) / SEGMENTS
    rng = np.random.default_rng(seed)
    origins, dirs, owner = [], [], []
    for k in range(K):
        d = bezier.evaluate(P[k], uv[:, 0], uv[:, 1])
        m = np.cross(d["dp_du"], d["dp_dv"])
        length = np.linalg.norm(m, axis=1)
        good = length > bezier.DEGENERATE_RTOL * bezier.patch_scale(P[k]) ** 2
        for p, n in zip(d["position"][good], m[good] / length[good, None]):
            r = rng.normal(size=(RAYS, 3))
            r /= np.linalg.norm(r, axis=1, keepdims=True)
            ray = n + 0.8 * r  # within asin(0.8) = 53 degrees of n
            origins.append(np.broadcast_to(p, (RAYS, 3)))
            dirs.append(ray / np.linalg.norm(ray, axis=1, keepdims=True))
            owner.append(np.full(RAYS, k))
    origins, dirs, owner = np.concatenate(origins), np.concatenate(dirs), np.concatenate(owner)
    odd = _crossings(origins, dirs, tris, 1e-7 * size) % 2 == 1
    return np.bincount(owner, weights=odd, minlength=K), np.bincount(owner, minlength=K).astype(float)


def raw_shared_edges(P: np.ndarray) -> list:
    """Shared edges of the nets as given, (k1, e1, k2, e2, reversed) (collapsed edges left out)."""
    from .patch_set import PatchSet

    return list(PatchSet("RAW", P).shared_edges())


def swaps(P: np.ndarray) -> tuple[bool, ...]:
    """Per patch: True where u and v must be swapped for p_u x p_v to point out of the solid."""
    P = np.asarray(P, dtype=np.float64)
    K = len(P)
    inward, cast = inward_votes(P)
    # Relative orientation: same[k] says patch k faces like its component's first patch.
    neighbours = [[] for _ in range(K)]
    for ka, ea, kb, eb, rev in raw_shared_edges(P):
        agree = _LOOP_SIGN[ea] * _LOOP_SIGN[eb] * (-1 if rev else 1) == -1
        neighbours[ka].append((kb, agree))
        neighbours[kb].append((ka, agree))
    flip = np.zeros(K, dtype=bool)
    for k in range(K):
        # each patch's own majority first; overwritten below for orientable components
        flip[k] = inward[k] * 2 > cast[k]
    seen = np.zeros(K, dtype=bool)
    for root in range(K):
        if seen[root]:
            continue
        same = {root: True}
        stack, consistent = [root], True
        while stack:
            k = stack.pop()
            for j, agree in neighbours[k]:
                rel = same[k] == agree
                if j not in same:
                    same[j] = rel
                    stack.append(j)
                elif same[j] != rel:
                    consistent = False
        for k in same:
            seen[k] = True
        if not consistent:
            continue
        # Rays saying the root's side is inside: a patch facing the other way counts its
        # outward rays.
        root_inward = sum(inward[k] if s else cast[k] - inward[k] for k, s in same.items())
        total = sum(cast[k] for k in same)
        root_flip = root_inward * 2 > total
        for k, s in same.items():
            flip[k] = root_flip if s else not root_flip
    return tuple(bool(f) for f in flip)
