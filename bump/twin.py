# SPDX-License-Identifier: GPL-3.0-or-later
"""The displaced twin: a copy of the teapot at its own resolution, moved by p + h n with the
AB Displace Geometry Nodes modifier, following the source object's height settings."""

from __future__ import annotations

import bpy

from ..core import progress as core_progress
from ..mesh import adaptive as mesh_adaptive
from ..mesh import build as mesh_build
from . import material as bump_material
from . import applied_scale, mesh_twin, prepare, sync, twin_build, twin_plan, twin_record

TWIN_SUFFIX = " · Displaced"
# How the twin is shaded: 'MESH' with the displaced mesh's own normals, 'ANALYTIC' with the exact
# normal of p + h n computed per shading point (bump model EXACT) from the twin's own attributes,
# which the AB Displace modifier keeps (evaluated at the undisplaced parameters; only P moves):
# the UV map and the control points, through the PATCH frame (bump.sync), so that the normal
# depends on neither the twin's resolution nor its interpolation (tests/blender/test_exact_bump.py).
# A 'MESH' twin's mesh goes without the control-point face attributes (192 B a face, over
# a third of a uniform twin's memory; only the PATCH frame reads them): ``needs_control_points``.
SHADINGS = ("MESH", "ANALYTIC")
ANALYTIC_PREFIX = "AB Twin · "
# What a twin is and what it was built with live a floor down (``twin_record``, ``twin_build``);
# these names are the twin's public face for the operators, the panel and scripts.
TWIN_KEY = twin_record.TWIN_KEY
is_twin = twin_record.is_twin
is_orphan = twin_record.is_orphan
orphan_message = twin_record.orphan_message
needs_control_points = twin_build.needs_control_points
shading_of = twin_build.shading_of
teapot_parameters = twin_build.teapot_parameters


def tag_untagged_twins() -> int:
    """Tag (``TWIN_KEY``) the twins of a file saved before twins were tagged: every object that
    follows a teapot, and one whose teapot was deleted then (an AB Displace modifier on a mesh
    that ``make_twin`` named); returns how many."""
    count = 0
    for ob in bpy.data.objects:
        if twin_record.is_tagged(ob) or ob.library is not None or ob.type != "MESH":
            continue
        orphan = (ob.modifiers.get(sync.MODIFIER_NAME) is not None and TWIN_SUFFIX in ob.data.name
                  and ob.data.get(mesh_build.PARAMETERS_KEY) is not None)
        if ob.analytic_bump.source is not None or orphan:
            twin_record.tag(ob)
            count += 1
    return count


def find_twin(source):
    twins = sync.twins_of(source)
    return twins[0] if twins else None


def make_twin(source, resolution: int = 64, spacing: float = 1.3, shading: str = "MESH", new: bool = False,
              resolution_mode: str = "UNIFORM", pixel_size: float = 1.0, scene=None, frames=None, progress=None,
              twin=None):
    """Create (or update) ``source``'s displaced twin at ``resolution``; returns the object.

    A new twin is placed beside the source (``spacing`` times its width along world X) in the
    source's collections; an existing twin (``twin``, else the first of ``source``'s) keeps its
    place and gets a new mesh (``new``: always add another twin, as the comparison does for its
    two).  ``shading``: see ``SHADINGS``.
    ``resolution_mode`` 'ADAPTIVE' plans the mesh for the camera of ``scene`` (default: the
    context's) at its render size, within ``pixel_size`` pixels of p + h n (``twin_plan``; with
    ``frames``, the union of one plan per frame), instead of using ``resolution``.  A twin shaded
    'MESH' that is rebuilt keeps a material the user put on it (``user_materials``).
    ``progress(fraction)`` as the work goes (0 to 1): a twin at 256 segments takes seconds.
    """
    if shading not in SHADINGS:
        raise ValueError(f"shading must be one of {SHADINGS}, not {shading!r}")
    if resolution_mode not in twin_plan.RESOLUTION_MODES:
        raise ValueError(f"resolution_mode must be one of {twin_plan.RESOLUTION_MODES}, not {resolution_mode!r}")
    if is_orphan(source):
        raise ValueError(orphan_message(source))
    prepared = prepare.is_prepared(source.data)  # a mesh of the user's (bump.mesh_twin), not patches
    if prepared and resolution_mode == "ADAPTIVE":
        raise ValueError(mesh_twin.ADAPTIVE_REFUSAL)
    if not prepared:
        scaled = applied_scale.follow(source)  # Apply Scale on the teapot: the twin at its new size
        if scaled:
            raise ValueError(scaled)
    params = None if prepared else teapot_parameters(source.data)
    if twin is not None and twin.analytic_bump.source != source:
        raise ValueError(f"{twin.name!r} is not a displaced twin of {source.name!r}")
    if twin is None and not new:
        twin = find_twin(source)
    if twin is None:
        placed = source.matrix_world.copy()
        placed.translation.x += spacing * max(source.dimensions.x, 1e-9)
    else:
        placed = twin.matrix_world.copy()
    control_points = needs_control_points(shading)
    # Planning over frames costs a frame change each (seconds over a range); the build and the
    # sync that follows then share the rest.
    planning, building = core_progress.stages(progress, (0.5 if frames else 0.0, 0.95))
    if prepared:
        mesh = mesh_twin.twin_mesh(source.data, resolution, name=source.data.name + TWIN_SUFFIX)
    elif resolution_mode == "ADAPTIVE":  # planned where the twin is (or will be)
        plan = twin_plan.plan_for(source, placed if twin is None else (lambda: twin.matrix_world),
                                  scene or bpy.context.scene, pixel_size, frames,
                                  progress=planning)
        mesh = mesh_adaptive.adaptive_mesh(plan, params["parts"], params["size"], name=source.data.name + TWIN_SUFFIX,
                                           control_points=control_points, progress=building)
    else:
        mesh = mesh_build.teapot_mesh(resolution, params["parts"], params["size"], name=source.data.name + TWIN_SUFFIX,
                                      control_points=control_points, progress=building,
                                      patch_set=params["patch_set"])
    # A rebuilt twin shaded MESH keeps the user's own materials (read before its mesh goes).
    kept = user_materials(twin.data) if twin is not None and shading == "MESH" else []
    if twin is None:
        twin = _new_twin(source, mesh, placed)
    if shading == "MESH":
        twin.analytic_bump.material = None  # sync then leaves the twin's own material alone
    materials = kept or [plain_material() if shading == "MESH" else analytic_material(twin)]
    if prepared:
        mesh_twin.ensure_subdivision(twin, resolution)
    if twin.modifiers.get(sync.MODIFIER_NAME) is None:
        twin.modifiers.new(sync.MODIFIER_NAME, "NODES")
    twin_build.install(twin, mesh, materials,
                       twin_plan.record_for(twin, pixel_size if resolution_mode == "ADAPTIVE" else None, scene, frames))
    if progress is not None:
        progress(1.0)
    return twin


def _new_twin(source, mesh, placed):
    """A new twin object of ``mesh`` at ``placed``, in ``source``'s collections, following it."""
    twin = bpy.data.objects.new(source.name + TWIN_SUFFIX, mesh)
    for coll in source.users_collection or (bpy.context.scene.collection,):
        coll.objects.link(twin)
    twin.matrix_world = placed
    twin.analytic_bump.source = source
    twin_record.tag(twin)
    return twin


def replan(twin, scene, frames=None):
    """Re-plan an adaptive twin for the scene camera now (``twin_plan.replan``)."""
    return twin_plan.replan(twin, scene, frames)


def user_materials(mesh) -> list:
    """The twin mesh's materials, slot by slot, if the user put one of their own there (one the
    add-on did not make), else []."""
    mats = list(mesh.materials)
    if any(m is not None and m.get(bump_material.METHOD_KEY) is None for m in mats):
        return mats
    return []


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


def analytic_material(twin):
    """The analytic twin's material: the exact bump model on the twin's own attributes (made
    once per twin and reused; ``sync`` keeps it in step with the source's settings)."""
    mat = twin.analytic_bump.material
    if mat is None:
        name = ANALYTIC_PREFIX + twin.name
        mat = bpy.data.materials.get(name)
        if mat is None or mat.get(bump_material.METHOD_KEY) != bump_material.ANALYTIC:
            mat = bump_material.new_material(name, bump_material.ANALYTIC)
        mat[bump_material.MODEL_KEY] = bump_material.EXACT
        twin.analytic_bump.material = mat
    return mat


def build_settings(twin) -> dict:
    """Add Displaced Twin's settings as ``twin`` was built with them: shading and
    resolution_mode, with resolution (uniform) or pixel_size (adaptive)."""
    out = {"shading": shading_of(twin)}
    plan = twin_plan.summary(twin)
    if plan is not None:
        out.update(resolution_mode="ADAPTIVE", pixel_size=plan["pixel_size"])
        return out
    out["resolution_mode"] = "UNIFORM"
    stored = twin.data.get(mesh_build.PARAMETERS_KEY) if twin.type == "MESH" else None
    if stored is not None:
        out["resolution"] = int(stored["resolution"])
    elif twin.type == "MESH" and mesh_twin.stored_resolution(twin.data) is not None:
        out["resolution"] = mesh_twin.stored_resolution(twin.data)
    return out

