"""Per-pixel error of a shading normal against the exact normal of p^ = p + h n (float64).

The comparison renders, for every pixel, which teapot (method) and patch it sees, at which
(u, v), whether from the back, and the shading normal the renderer used.  Here the exact
normal of the displaced surface is evaluated at that (patch, u, v) -- the term h Dn that bump
mapping drops included -- moved to world space as a normal, and compared.
"""

from __future__ import annotations

import numpy as np

from . import bump, height, mesh_frames, shape, teapot

# The id channel of the comparison's data view: 1 + patch + 32 backfacing + 64 method.
ID_PATCH = 32
ID_METHOD = 64


def encode_id(patch: int, method_index: int, backfacing: bool = False) -> float:
    return 1.0 + patch + ID_PATCH * int(backfacing) + ID_METHOD * method_index


def decode_id(code: np.ndarray):
    """(valid mask, patch, backfacing, method index) from the id channel (0 = background)."""
    c = np.rint(np.asarray(code, dtype=np.float64)).astype(np.int64) - 1
    valid = c >= 0
    c = np.where(valid, c, 0)
    return valid, c % ID_PATCH, (c // ID_PATCH) % 2 == 1, c // ID_METHOD


def exact_normals(settings: height.HeightSettings, patch, u, v, size: float = 1.0, patch_set=None) -> np.ndarray:
    """Exact unit normals of p + h n in object space at (patch, u, v) for a teapot of ``size``
    (the mesh scale: positions and h are in the same object units); ``patch_set``: the patches
    (a ``patch_set.PatchSet``, at most ID_PATCH of them; the teapot's by default)."""
    ps = teapot.patch_set_or_teapot(patch_set)
    d = ps.evaluate_patch_points(patch, u, v)  # pixels of any order: sorted by patch inside
    n_u, n_v = shape.teapot_point_derivatives(patch, u, v, d, patch_set=ps)  # with their limits at the poles
    if size != 1.0:  # (n, n_u, n_v do not change with the size)
        for key in ("position", "dp_du", "dp_dv", "d2p_du2", "d2p_dudv", "d2p_dv2"):
            d[key] = d[key] * size
    pole = ps.pole_axes()[patch]
    h, hu, hv = height.evaluate(settings, np.stack([u, v], axis=-1), pole)
    return bump.displaced_normal(d, h, hu, hv, n_u, n_v)


def angle_errors(settings, matrix_world, shading_normal, patch, u, v, backfacing, size: float = 1.0, patch_set=None):
    """Angles (degrees) between world-space shading normals and the exact normals there."""
    exact = bump.transform_normal(np.asarray(matrix_world), exact_normals(settings, patch, u, v, size, patch_set))
    exact = np.where(np.asarray(backfacing)[..., None], -exact, exact)
    n = np.asarray(shading_normal, dtype=np.float64)
    n = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-30)
    return bump.angle_deg(n, exact)


def mesh_angle_errors(settings, matrix_world, shading_normal, frame: dict, u, v, backfacing):
    """``angle_errors`` on a prepared mesh (bump.prepare), which has no patches to evaluate: the
    exact normal of p + h n from the mesh's own interpolated frame at each pixel (``frame``:
    object-space 'dp_du', 'dp_dv', 'normal', 'dn_du', 'dn_dv', (..., 3) each, as rendered) --
    the surface the analytic bump and the twin both start from."""
    uv = np.stack([np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)], axis=-1)
    h, hu, hv = height.evaluate(settings, uv)
    n = np.asarray(frame["normal"], dtype=np.float64)
    n = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-30)
    # the frame as the bump uses it: in n's tangent plane (interpolation leaves it a little off)
    f = {k: mesh_frames.tangential(frame[k], n) for k in ("dp_du", "dp_dv", "dn_du", "dn_dv")}
    local = bump.displaced_normal({"normal": n, "dp_du": f["dp_du"], "dp_dv": f["dp_dv"]}, h, hu, hv,
                                  f["dn_du"], f["dn_dv"])
    # oriented like n where the UV map is mirrored (p_u x p_v against n)
    local = np.where(mesh_frames.mirrored(f["dp_du"], f["dp_dv"], n)[..., None], -local, local)
    exact = bump.transform_normal(np.asarray(matrix_world), local)
    exact = np.where(np.asarray(backfacing)[..., None], -exact, exact)
    s = np.asarray(shading_normal, dtype=np.float64)
    s = s / np.maximum(np.linalg.norm(s, axis=-1, keepdims=True), 1e-30)
    return bump.angle_deg(s, exact)


def summary(angles: np.ndarray) -> dict:
    """median, p95, max of the finite angles (NaN-free by construction: NaNs are counted
    separately by the caller)."""
    a = np.asarray(angles, dtype=np.float64)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"median": None, "p95": None, "max": None}
    return {"median": float(np.median(a)), "p95": float(np.percentile(a, 95)), "max": float(a.max())}
