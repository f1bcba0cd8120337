# SPDX-License-Identifier: GPL-3.0-or-later
"""What building a displaced twin and re-planning one share: the teapot's parameters a twin is
built from, how it is shaded, and the one sequence of steps that gives a twin its new mesh
(``install``): its materials carried over, the mesh in place, the record written, the teapot's
settings synced into it.  ``twin.make_twin`` and ``twin_plan.replan`` both end with it."""

from __future__ import annotations

import bpy

from ..mesh import build as mesh_build
from . import sync, twin_record


def needs_control_points(shading: str) -> bool:
    """Whether a twin shaded ``shading`` reads the control-point face attributes."""
    return shading == "ANALYTIC"


def shading_of(twin) -> str:
    """'ANALYTIC' if the twin is shaded with the exact normal, else 'MESH'."""
    return "ANALYTIC" if twin.analytic_bump.material is not None else "MESH"


def teapot_parameters(mesh) -> dict:
    """{'parts': [...], 'size': float, 'patch_set': PatchSet} of a patch mesh made by the add-on
    (a teapot, teacup, teaspoon or imported patches); ValueError if the mesh is not one (the
    twin is rebuilt from the patches, not copied)."""
    stored = mesh.get(mesh_build.PARAMETERS_KEY)  # written by mesh_build.teapot_mesh
    if stored is not None:
        return {"parts": list(stored["parts"]), "size": float(stored["size"]),
                "patch_set": mesh_build.patch_set_of(mesh)}
    raise ValueError(f"{mesh.name!r} is not a Bézier teapot made by Analytic Bump (Add › Mesh › Bézier Teapot)")


def replace_mesh(ob, mesh) -> None:
    """Give ``ob`` the new ``mesh``; the old one goes if nothing else uses it, and the new one
    takes its name (made while the old one held it, it was given a ".001": rebuilt twins and
    re-plans would otherwise count up in the Outliner)."""
    old = ob.data
    if old == mesh:
        return
    ob.data = mesh
    if old.users == 0:
        name = old.name
        bpy.data.meshes.remove(old)
        mesh.name = name


def carry_materials(mesh, materials) -> None:
    """``materials`` into ``mesh``'s slots, in their order."""
    for mat in materials:
        mesh.materials.append(mat)


def sync_source(twin) -> None:
    """The teapot's settings into the twin (and its other twins); ValueError with sync's message."""
    error = sync.sync(twin.analytic_bump.source)
    if error:
        raise ValueError(error)


def install(twin, mesh, materials, record: twin_record.TwinRecord) -> None:
    """The steps every new twin mesh goes through: ``materials`` into it, the mesh on ``twin``
    (the old one removed), ``record`` written, the teapot's settings synced (ValueError with
    sync's message, the mesh and record in place)."""
    carry_materials(mesh, materials)
    replace_mesh(twin, mesh)
    twin_record.write(twin, record)
    sync_source(twin)
