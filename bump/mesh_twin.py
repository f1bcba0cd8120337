# SPDX-License-Identifier: GPL-3.0-or-later
"""The displaced twin of a prepared mesh (``bump.prepare``): the teapot's twin is rebuilt from
its patches; a general mesh has none, so its twin is a copy of the mesh, split along its UV seams,
subdivided by Geometry Nodes and moved by the same AB Displace modifier.

* Split at seams: one vertex per (vertex, UV island) of the source, so that the POINT attributes
  AB Displace reads (``patch_uv``, ``patch_normal``, ``pole_axis``) have one value each; split
  vertices sit at the same place, and with a height that joins across the seam (the pattern's
  business, as on the teapot) they move to the same place.
* ``AB Subdivide`` (a Geometry Nodes modifier before AB Displace): Subdivide Mesh at a level L,
  interpolating every attribute linearly over the source's faces, so each face edge gets 2^L
  segments -- the twin's Resolution rounded up to a power of two.  The base surface is the
  source's polygons (a mesh has no smoother surface to offer); the displacement is along the
  interpolated normals, as the bump's.
* The frames (dp_du ... dn_dv) come along as POINT attributes, so an ANALYTIC twin shades with
  the exact model on the MESH frame (no control points: the PATCH frame needs patches).
The twin's mesh records ``TWIN_KEY`` {'resolution': 2^L}.  Adaptive resolution is refused: the
planner bounds the error of Bézier patches, which a mesh does not have.
"""

from __future__ import annotations

import math

import bpy
import numpy as np

from ..core import mesh_frames
from ..mesh import memory
from ..nodes.groups import get_or_create_group
from ..nodes.height_group import set_inputs
from . import prepare

TWIN_KEY = "analytic_bump_mesh_twin"
SUBDIVIDE_MODIFIER = "AB Subdivide"
SUBDIVIDE_GROUP = "AB Subdivide"
MAX_LEVEL = 8  # 256 segments per face edge, mesh_build.MAX_RESOLUTION's half: far past any use
ADAPTIVE_REFUSAL = ("Adaptive resolution plans Bézier patches against their exact surface; a prepared mesh has "
                    "none: use Uniform")
POINT_VECTORS = ("dp_du", "dp_dv", "dn_du", "dn_dv")


def level_for(resolution: int) -> int:
    """The Subdivide Mesh level giving at least ``resolution`` segments per face edge."""
    if resolution < 1:
        raise ValueError(f"resolution must be at least 1, not {resolution}")
    level = max(0, math.ceil(math.log2(resolution) - 1e-12))
    if level > MAX_LEVEL:
        raise ValueError(f"resolution {resolution} is above {2 ** MAX_LEVEL} segments per face edge")
    return level


def subdivided_counts(loop_totals, level: int) -> int:
    """Faces after Subdivide Mesh at ``level``: an n-gon gives n quads at level 1, each quad 4."""
    totals = np.asarray(loop_totals, dtype=np.int64)
    if level == 0:
        return int(len(totals))
    return int(totals.sum() * 4 ** (level - 1))


def stored_resolution(mesh):
    stored = mesh.get(TWIN_KEY) if mesh is not None else None
    return None if stored is None else int(stored["resolution"])


def twin_mesh(source_mesh, resolution: int, name: str):
    """A new mesh: ``source_mesh`` split at its UV seams with its frames as POINT attributes;
    MeshTooLarge before anything is made if its subdivision would not fit in memory."""
    level = level_for(resolution)
    arrays = prepare.mesh_arrays(source_mesh, prepare.UV_MAP)
    faces_out = subdivided_counts(arrays["loop_totals"], level)
    memory.check(faces_out, 2 * faces_out, 4 * faces_out, faces_out, what=f"the twin at {2 ** level} segments "
                 "per face edge", control_points=False)
    group, group_vertex = mesh_frames.corner_groups(arrays["corner_verts"], arrays["corner_uv"])
    groups = len(group_vertex)
    point = {"position": arrays["positions"][group_vertex],
             "patch_uv": mesh_frames.group_means(arrays["corner_uv"], group, groups),
             "patch_normal": mesh_frames.group_means(_corner_vectors(source_mesh, "patch_normal"), group, groups)}
    for attr in POINT_VECTORS:
        point[attr] = mesh_frames.group_means(_corner_vectors(source_mesh, attr), group, groups)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(groups)
    mesh.vertices.foreach_set("co", point["position"].astype(np.float32).reshape(-1))
    mesh.loops.add(len(group))
    mesh.loops.foreach_set("vertex_index", group.astype(np.int32))
    mesh.polygons.add(len(arrays["loop_starts"]))
    mesh.polygons.foreach_set("loop_start", arrays["loop_starts"])
    mesh.update(calc_edges=True)
    uv = mesh.uv_layers.new(name=prepare.UV_MAP, do_init=False)
    uv.data.foreach_set("uv", arrays["corner_uv"].reshape(-1))
    for attr in ("patch_normal",) + POINT_VECTORS:
        mesh.attributes.new(attr, "FLOAT_VECTOR", "POINT").data.foreach_set(
            "vector", point[attr].astype(np.float32).reshape(-1))
    mesh.attributes.new("patch_uv", "FLOAT2", "POINT").data.foreach_set(
        "vector", point["patch_uv"].astype(np.float32).reshape(-1))
    mesh.attributes.new("pole_axis", "FLOAT_VECTOR", "POINT").data.foreach_set(
        "vector", np.tile(np.asarray(prepare.NO_POLE, dtype=np.float32), groups))
    mesh.attributes.new("patch_index", "INT", "FACE").data.foreach_set(
        "value", np.zeros(len(mesh.polygons), dtype=np.int32))
    mesh[TWIN_KEY] = {"resolution": 2 ** level}
    mesh.validate()
    return mesh


def _corner_vectors(mesh, name) -> np.ndarray:
    attr = mesh.attributes[name]
    out = np.empty(len(attr.data) * 3, dtype=np.float32)
    attr.data.foreach_get("vector", out)
    return out.reshape(-1, 3)


def _build_subdivide(tree) -> None:
    tree.is_modifier = True
    tree.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    level = tree.interface.new_socket("Level", in_out="INPUT", socket_type="NodeSocketInt")
    level.default_value, level.min_value, level.max_value = 1, 0, MAX_LEVEL
    tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    gi = tree.nodes.new("NodeGroupInput")
    gi.location = (-300, 0)
    sub = tree.nodes.new("GeometryNodeSubdivideMesh")
    go = tree.nodes.new("NodeGroupOutput")
    go.location = (300, 0)
    tree.links.new(gi.outputs["Geometry"], sub.inputs["Mesh"])
    tree.links.new(gi.outputs["Level"], sub.inputs["Level"])
    tree.links.new(sub.outputs["Mesh"], go.inputs["Geometry"])


def subdivide_group():
    return get_or_create_group(SUBDIVIDE_GROUP, "GeometryNodeTree", "ab-subdivide-1", _build_subdivide)


def ensure_subdivision(twin, resolution: int) -> None:
    """The twin's AB Subdivide modifier at the level for ``resolution``, first in its stack
    (AB Displace must see the subdivided mesh)."""
    level = level_for(resolution)
    mod = twin.modifiers.get(SUBDIVIDE_MODIFIER)
    if mod is None or mod.type != "NODES":
        if mod is not None:
            twin.modifiers.remove(mod)
        mod = twin.modifiers.new(SUBDIVIDE_MODIFIER, "NODES")
    group = subdivide_group()
    if mod.node_group != group:
        mod.node_group = group
    set_inputs(mod, {"Level": level})
    index = list(twin.modifiers).index(mod)
    if index != 0:
        twin.modifiers.move(index, 0)
