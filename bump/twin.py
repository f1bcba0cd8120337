# SPDX-License-Identifier: GPL-3.0-or-later
"""The displaced twin: a copy of the teapot at its own resolution, moved by p + h n with the
AB Displace Geometry Nodes modifier, following the source object's height settings."""

from __future__ import annotations

import bpy

from ..mesh import build as mesh_build
from . import material as bump_material
from . import sync

TWIN_SUFFIX = " · Displaced"


def teapot_parameters(mesh) -> dict:
    """{'parts': [...], 'size': float} of a teapot mesh made by the add-on; ValueError if the
    mesh is not one (the twin is rebuilt from the patches, not copied)."""
    stored = mesh.get(mesh_build.PARAMETERS_KEY)  # written by mesh_build.teapot_mesh
    if stored is not None:
        return {"parts": list(stored["parts"]), "size": float(stored["size"])}
    raise ValueError(f"{mesh.name!r} is not a Bézier teapot made by Analytic Bump (Add › Mesh › Bézier Teapot)")


def find_twin(source):
    twins = sync.twins_of(source)
    return twins[0] if twins else None


def make_twin(source, resolution: int, spacing: float = 1.3):
    """Create (or update) ``source``'s displaced twin at ``resolution``; returns the object.

    A new twin is placed beside the source (``spacing`` times its width along world X) in the
    source's collections; an existing twin keeps its place and gets a new mesh.
    """
    params = teapot_parameters(source.data)
    mesh = mesh_build.teapot_mesh(resolution, params["parts"], params["size"],
                                  name=source.data.name + TWIN_SUFFIX)
    twin = find_twin(source)
    if twin is None:
        twin = bpy.data.objects.new(source.name + TWIN_SUFFIX, mesh)
        for coll in source.users_collection or (bpy.context.scene.collection,):
            coll.objects.link(twin)
        placed = source.matrix_world.copy()
        placed.translation.x += spacing * max(source.dimensions.x, 1e-9)
        twin.matrix_world = placed
        twin.analytic_bump.source = source
    else:
        old = twin.data
        twin.data = mesh
        if old.users == 0:
            bpy.data.meshes.remove(old)
    mesh.materials.append(plain_material())
    mod = twin.modifiers.get(sync.MODIFIER_NAME)
    if mod is None:
        mod = twin.modifiers.new(sync.MODIFIER_NAME, "NODES")
    error = sync.sync(source)
    if error:
        raise ValueError(error)
    return twin


def plain_material():
    """The twin shows true geometry, so it is shaded without any bump: plain porcelain, the
    same base colour and roughness as the bump material (one shared, reused material)."""
    name = "AB Porcelain"
    mat = bpy.data.materials.get(name)
    if mat is None:
        mat = bump_material.new_material(name, method="PLAIN")
        bsdf = next(n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled")
        bsdf.inputs["Base Color"].default_value = bump_material.BASE_COLOR
        bsdf.inputs["Roughness"].default_value = bump_material.ROUGHNESS
    return mat
