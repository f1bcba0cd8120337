# SPDX-License-Identifier: GPL-3.0-or-later
"""A teapot whose scale was applied (Object › Apply › Scale, or any scale of its vertices about
its origin): Blender moves the vertices but not the attributes the bump reads (dp_du, dp_dv, the
control points) nor the size its twins are rebuilt at.  ``follow`` finds the scale from the
vertices against the patches they were built from and brings those along, so the bump, the
Patch frame and every twin rebuilt afterwards see the new size.  An unequal scale (x, y, z not
the same) is not followed (a twin is rebuilt from the patches at one size): ``follow`` says so.

The unit normal and its derivatives dn_du, dn_dv do not change under an equal scale; UVs and
pole axes never do.
"""

from __future__ import annotations

import numpy as np

from ..core import teapot
from ..mesh import build as mesh_build
from ..mesh import checksum

# Relative agreement of the vertices with a scaled copy of the patches, and of the three axes'
# scales, for a scale to count as one.  Measured after Apply Scale (float32 vertices, 5.2.4):
# vertices within 8.0e-8 of the fit, axes within 1.1e-8 of each other (resolutions 4, 16, 64;
# scales 2, 0.37, 3.3); a hand edit moves vertices by far more.
TOLERANCE = 1e-5
# Corners read to find the scale: all of them up to this many, else an even spread.
MAX_CORNERS = 65536

# {(mesh pointer, checksum now): message} of meshes already found not to follow (an unequal
# scale, or vertices moved otherwise): asked again on every sync, answered without a read.
_verdicts: dict = {}


def clear_cache() -> None:
    _verdicts.clear()


def fitted_scale(mesh):
    """(sx, sy, sz) by which the vertices of ``mesh`` (a teapot the add-on built, whose vertices
    moved since) were scaled about its origin since the build, or '' if they moved some other way."""
    size = float(mesh[mesh_build.PARAMETERS_KEY]["size"])
    n_loops = len(mesh.loops)
    if n_loops == 0 or "UVMap" not in mesh.attributes or "patch_index" not in mesh.attributes:
        return ""
    positions = np.empty(3 * len(mesh.vertices), np.float32)
    mesh.vertices.foreach_get("co", positions)
    loop_vertex = np.empty(n_loops, np.int32)
    mesh.loops.foreach_get("vertex_index", loop_vertex)
    uv = np.empty(2 * n_loops, np.float32)
    mesh.attributes["UVMap"].data.foreach_get("vector", uv)
    totals = np.empty(len(mesh.polygons), np.int32)
    mesh.polygons.foreach_get("loop_total", totals)
    face_patch = np.empty(len(mesh.polygons), np.int32)
    mesh.attributes["patch_index"].data.foreach_get("value", face_patch)
    loop_patch = np.repeat(face_patch, totals)
    pick = slice(None, None, max(1, n_loops // MAX_CORNERS))
    uv = uv.reshape(-1, 2)[pick].astype(np.float64)
    now = positions.reshape(-1, 3)[loop_vertex[pick]].astype(np.float64)
    built = size * teapot.evaluate_points(loop_patch[pick], uv[:, 0], uv[:, 1])["position"]
    scale = (now * built).sum(axis=0) / np.maximum((built * built).sum(axis=0), 1e-300)
    reach = max(float(np.abs(built).max()), 1e-30) * float(np.abs(scale).max())
    if float(np.abs(now - built * scale).max()) > TOLERANCE * reach:
        return ""
    return tuple(float(s) for s in scale)


def follow(ob) -> str:
    """Bring a teapot's attributes and size along with an equal scale of its vertices (see the
    module); '' when done or nothing was scaled, else why not, in a sentence."""
    mesh = ob.data if ob is not None and ob.type == "MESH" else None
    if mesh is None or ob.mode == "EDIT" or mesh.get(mesh_build.PARAMETERS_KEY) is None:
        return ""
    stored = mesh.get(checksum.POSITIONS_KEY)
    now = checksum.mesh_checksum(mesh) if isinstance(stored, str) else stored
    if now == stored:  # not moved since the build (or no checksum to tell)
        return ""
    key = (mesh.as_pointer(), now)
    if key in _verdicts:
        return _verdicts[key]
    scale = fitted_scale(mesh)
    k = sum(scale) / 3.0 if scale else 0.0
    if not scale or min(scale) <= 0.0 or max(scale) - min(scale) > TOLERANCE * max(scale):
        # moved some other way (the panel's note says what that means), or scaled unequally
        message = "" if not scale else (
            f"{ob.name!r} was scaled unequally ({', '.join(f'{s:.4g}' for s in scale)}) since it was built: "
            "the bump's tangents and its twins follow an equal scale only (undo it, or add the teapot "
            "again at the size you want)")
        if len(_verdicts) > 64:
            _verdicts.clear()
        _verdicts[key] = message
        return message
    for name in ("dp_du", "dp_dv"):
        attr = mesh.attributes.get(name)
        if attr is not None:
            values = np.empty(3 * len(attr.data), np.float32)
            attr.data.foreach_get("vector", values)
            attr.data.foreach_set("vector", values * np.float32(k))
    params = mesh[mesh_build.PARAMETERS_KEY]
    size = float(params["size"]) * k
    if mesh.attributes.get(mesh_build.CONTROL_POINTS[0]) is not None:
        face_patch = np.empty(len(mesh.polygons), np.int32)
        mesh.attributes["patch_index"].data.foreach_get("value", face_patch)
        mesh_build.write_control_points(mesh, face_patch, size)
    params["size"] = size
    mesh[checksum.POSITIONS_KEY] = now  # the vertices as they are: the teapot built at ``size``
    mesh.update()
    return ""
