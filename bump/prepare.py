# SPDX-License-Identifier: GPL-3.0-or-later
"""Prepare any UV-mapped mesh for the analytic bump: the attributes a Bézier teapot has from its
patches, estimated from the mesh itself (``core.mesh_frames``).

Written on the mesh (the names the material and the twin read, ``bump.material``):

* ``dp_du``, ``dp_dv``, ``dn_du``, ``dn_dv`` -- FLOAT_VECTOR on the CORNER domain: one value per
  (vertex, UV island), so a vertex on a UV seam has one frame per side (a POINT attribute could
  hold only one, and u, v jump across the seam); in the tangent plane of ``patch_normal``
  (``core.mesh_frames.tangential``).  The shader's Attribute node interpolates corner
  attributes over each triangle as it does the teapot's point ones.
* ``patch_normal`` -- the mesh's own corner normals (smooth, sharp edges and custom normals as the
  user set them), CORNER too: the normal the bump tilts.
* ``pole_axis`` (0, 0, 1) on every point: no collapsed patch edge, no pole fade.
* ``patch_index`` 0 on every face.
* ``UVMap`` -- the material reads the patch parameters from the UV map of that name.  If the
  active UV map has another name it is copied to ``UVMap`` (the user's map is kept, under its
  own name, and stays active); the copy is refreshed on every Prepare.

A mesh custom property ``PREPARED_KEY`` records the UV map the frames were taken from.
Refused, with the mesh unchanged: no faces, no UV map, a Bézier teapot (its attributes are the
patches' exact ones), a UV map called UVMap that is not the active one (it would be overwritten).
"""

from __future__ import annotations

import numpy as np

from ..core import mesh_frames
from ..mesh import build as mesh_build

PREPARED_KEY = "analytic_bump_prepared"
UV_MAP = mesh_build.UV_MAP
CORNER_ATTRIBUTES = ("dp_du", "dp_dv", "dn_du", "dn_dv", "patch_normal")
NO_POLE = (0.0, 0.0, 1.0)  # core.height: (au, av, b) = (0, 0, 1) means no collapsed edge


def is_prepared(mesh) -> bool:
    return mesh is not None and mesh.get(PREPARED_KEY) is not None


def is_patch_mesh(mesh) -> bool:
    """A mesh the add-on built from Bézier patches (its frames are exact: never re-estimated)."""
    return mesh.get(mesh_build.PARAMETERS_KEY) is not None


def refusal(mesh) -> str:
    """Why ``mesh`` cannot be prepared ('' if it can)."""
    if is_patch_mesh(mesh):
        return f"{mesh.name!r} is a Bézier patch mesh: its frames are the patches' exact ones already"
    if len(mesh.polygons) == 0:
        return f"{mesh.name!r} has no faces to shade"
    active = mesh.uv_layers.active
    if active is None:
        return f"{mesh.name!r} has no UV map: unwrap it first (UV › Unwrap); the bump's pattern is laid out in UV"
    own = mesh.uv_layers.get(UV_MAP)
    copied_from = (mesh.get(PREPARED_KEY) or {}).get("uv_source", UV_MAP)
    if own is not None and own != active and copied_from == UV_MAP:
        return (f"{mesh.name!r} has a UV map called {UV_MAP!r} that is not the active one ({active.name!r}): "
                f"make {UV_MAP!r} active, or rename it, so that Prepare does not overwrite it")
    return ""


def _corner_uvs(layer, corners) -> np.ndarray:
    uv = np.empty(corners * 2, dtype=np.float32)
    layer.data.foreach_get("uv", uv)
    return uv.reshape(-1, 2)


def mesh_arrays(mesh, uv_name: str) -> dict:
    """The arrays ``core.mesh_frames`` reads, from ``mesh`` and its UV map ``uv_name``."""
    v, c, f = len(mesh.vertices), len(mesh.loops), len(mesh.polygons)
    positions = np.empty(v * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", positions)
    corner_verts = np.empty(c, dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", corner_verts)
    starts = np.empty(f, dtype=np.int32)
    totals = np.empty(f, dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", starts)
    mesh.polygons.foreach_get("loop_total", totals)
    normals = np.empty(c * 3, dtype=np.float32)
    mesh.corner_normals.foreach_get("vector", normals)
    return {"positions": positions.reshape(-1, 3), "corner_verts": corner_verts, "loop_starts": starts,
            "loop_totals": totals, "corner_uv": _corner_uvs(mesh.uv_layers[uv_name], c),
            "corner_normals": normals.reshape(-1, 3)}


def _attribute(mesh, name, data_type, domain):
    """The attribute ``name`` of this type and domain, replacing one of another kind."""
    attr = mesh.attributes.get(name)
    if attr is not None and (attr.data_type != data_type or attr.domain != domain):
        mesh.attributes.remove(attr)
        attr = None
    return attr if attr is not None else mesh.attributes.new(name, data_type, domain)


def prepare(mesh) -> dict:
    """Write the attributes (module docstring); ValueError (mesh unchanged) where ``refusal``.
    Returns {'uv_source', 'copied_uv', 'empty_groups', 'mirrored_corners', 'degenerate_triangles',
    'islands_split'}."""
    reason = refusal(mesh)
    if reason:
        raise ValueError(reason)
    source = mesh.uv_layers.active.name
    if source == UV_MAP and mesh.get(PREPARED_KEY, {}).get("uv_source", UV_MAP) != UV_MAP:
        # UVMap is our copy of a map that has since been removed or renamed: nothing to copy from
        raise ValueError(f"{mesh.name!r}: the UV map {mesh[PREPARED_KEY]['uv_source']!r} that {UV_MAP!r} was "
                         f"copied from is gone; make the map you want active and Prepare again")
    arrays = mesh_arrays(mesh, source)
    frames = mesh_frames.mesh_frames(**arrays)  # before anything is written
    size = float(np.ptp(arrays["positions"], axis=0).max()) if len(arrays["positions"]) else 1.0
    dp_du, dp_dv = mesh_frames.without_uv_motion(frames.dp_du, frames.dp_dv, arrays["corner_normals"],
                                                 frames.corner_empty, size)
    n = arrays["corner_normals"]
    values = {"dp_du": mesh_frames.tangential(dp_du, n), "dp_dv": mesh_frames.tangential(dp_dv, n),
              "dn_du": mesh_frames.tangential(frames.dn_du, n), "dn_dv": mesh_frames.tangential(frames.dn_dv, n),
              "patch_normal": n}
    flipped = mesh_frames.mirrored(values["dp_du"], values["dp_dv"], n)
    copied = source != UV_MAP
    if copied:
        layer = mesh.uv_layers.get(UV_MAP) or mesh.uv_layers.new(name=UV_MAP, do_init=False)
        layer.data.foreach_set("uv", arrays["corner_uv"].reshape(-1))
        mesh.uv_layers.active = mesh.uv_layers[source]  # the user's map stays the one they edit
    for name in CORNER_ATTRIBUTES:
        _attribute(mesh, name, "FLOAT_VECTOR", "CORNER").data.foreach_set(
            "vector", np.asarray(values[name], dtype=np.float32).reshape(-1))
    _attribute(mesh, "pole_axis", "FLOAT_VECTOR", "POINT").data.foreach_set(
        "vector", np.tile(np.asarray(NO_POLE, dtype=np.float32), len(mesh.vertices)))
    _attribute(mesh, "patch_index", "INT", "FACE").data.foreach_set("value", np.zeros(len(mesh.polygons), dtype=np.int32))
    mesh[PREPARED_KEY] = {"uv_source": source}
    mesh.update()
    return {"uv_source": source, "copied_uv": copied, "empty_groups": frames.empty_groups,
            "mirrored_corners": int(np.count_nonzero(flipped)),
            "degenerate_triangles": frames.degenerate_triangles,
            "islands_split": int(len(frames.group_vertex) - len(np.unique(frames.group_vertex)))}


def summary(mesh, report: dict) -> str:
    """One line for the operator's report."""
    parts = [f"{mesh.name}: frames from UV map {report['uv_source']!r}"]
    if report["copied_uv"]:
        parts.append(f"copied to {UV_MAP!r} (the material reads that name; yours is kept)")
    if report["islands_split"]:
        parts.append(f"{report['islands_split']:,} seam vertices split by UV island")
    line = ", ".join(parts)
    if report["empty_groups"]:
        line += (f"; {report['empty_groups']:,} vertices lie only on faces whose UVs collapse (no bump there: "
                 "the pattern does not move over them)")
    if report["mirrored_corners"]:
        line += (f"; {report['mirrored_corners']:,} corners have mirrored UVs (their relief comes out inverted: "
                 "flip those UV islands)")
    return line
