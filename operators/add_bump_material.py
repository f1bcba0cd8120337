# SPDX-License-Identifier: GPL-3.0-or-later
"""``analytic_bump.add_bump_material``: shade the active teapot with an analytic bump.

With a displaced twin active, the operator shades the twin's teapot, as the panel (which shows
the teapot's settings for its twins) and Add Displaced Twin (which rebuilds the twin from its
teapot) do: a twin's shading is its Shading option (bump.twin), and its object settings hold
the analytic twin's own material, which ``sync`` rebuilds from the teapot's settings."""

import bpy

from ..selection import active_mesh, teapot_of
from ..bump import material as bump_material
from ..bump import prepare, properties, sync
from ..bump import twin as bump_twin
from ..core import seams

MATERIAL_PREFIX = "AB Bump · "


def _material_for(ob, method: str):
    """The object's managed material of ``method``: its own if it has one, else a new one."""
    s = ob.analytic_bump
    current = s.material if method == bump_material.ANALYTIC else s.bump_node_material
    if current is not None:
        return current
    suffix = "" if method == bump_material.ANALYTIC else " (Bump node)"
    mat = bump_material.new_material(MATERIAL_PREFIX + ob.name + suffix, method)
    if method == bump_material.ANALYTIC:
        s.material = mat
    else:
        s.bump_node_material = mat
    return mat


def missing_message(ob, missing, frame) -> str:
    """Why the analytic bump refuses ``ob`` (it lacks the attributes ``missing``) and what to do."""
    if prepare.is_prepared(ob.data) and frame == bump_material.FRAME_PATCH:
        # the patch frame evaluates Bézier patches from per-face control points: a mesh has none
        return (f"{ob.name!r} is a prepared mesh, without Bézier patches: the Patch frame needs their control "
                "points; use the Mesh frame")
    if not prepare.is_patch_mesh(ob.data):
        return (f"{ob.name!r} lacks {', '.join(missing)}: Prepare Mesh first (analytic_bump.prepare_mesh: "
                "its frames from the UV map), or add a Bézier Teapot (Add › Mesh)")
    return (f"{ob.name!r} lacks {', '.join(missing)}: add a Bézier Teapot (Add › Mesh) — "
            "the analytic bump needs its exact tangents, normal and patch UVs")


def apply(ob, owner, method: str = bump_material.ANALYTIC):
    """Copy the height properties of ``owner`` into ``ob``'s settings, make or reuse the
    material, put it on the mesh and sync.  Returns (material, error message or '')."""
    if bump_twin.is_orphan(ob):
        return None, bump_twin.orphan_message(ob)
    missing = bump_material.missing_attributes(ob.data, getattr(owner, "frame", bump_material.FRAME_MESH),
                                               getattr(owner, "bump_model", bump_material.FIRST_ORDER))
    if missing:
        return None, missing_message(ob, missing, getattr(owner, "frame", bump_material.FRAME_MESH))
    try:
        sync.validated(properties.to_height_settings(owner))  # before anything changes
    except ValueError as exc:
        return None, str(exc)
    with sync.suspended():
        properties.copy_height_properties(owner, ob.analytic_bump)
        properties.copy_shading_properties(owner, ob.analytic_bump)
    mat = _material_for(ob, method)
    error = sync.sync(ob)
    if error:
        return None, error
    mats = ob.data.materials
    if mat.name not in mats:
        if len(mats) == 0:
            mats.append(mat)
        else:
            replaced = mats[0]
            if replaced is not None and replaced.get(bump_material.METHOD_KEY) is None:
                replaced.use_fake_user = True  # a material of the user's (a prepared mesh's): kept on saving
            mats[0] = mat
    return mat, ""


class AB_OT_add_bump_material(bpy.types.Operator):
    """Shade the active teapot (or a displaced twin's teapot) with a material whose normal comes
    from the analytic gradient of a height pattern (reuses the teapot's material if it has one)"""

    bl_idname = "analytic_bump.add_bump_material"
    bl_label = "Add Bump Material"
    bl_options = {"REGISTER", "UNDO"}
    __annotations__ = {**properties.annotations(), **properties.shading_annotations()}

    @classmethod
    def poll(cls, context):
        return active_mesh(context) is not None

    def invoke(self, context, event):
        # Start from the teapot's current settings, so the redo panel edits them.
        ob = teapot_of(active_mesh(context))
        properties.copy_height_properties(ob.analytic_bump, self)
        properties.copy_shading_properties(ob.analytic_bump, self)
        return self.execute(context)

    def draw(self, context):
        row = self.layout.row(align=True)
        row.prop(self, "bump_model", expand=True)
        self.layout.row(align=True).prop(self, "frame", expand=True)
        properties.draw_height_properties(self.layout, self)

    def execute(self, context):
        ob = teapot_of(active_mesh(context))
        if ob is None:
            self.report({"ERROR"}, "Select a mesh (a Bézier Teapot) first")
            return {"CANCELLED"}
        mat, error = apply(ob, self)
        if error:
            self.report({"ERROR"}, error)
            return {"CANCELLED"}
        warning = seams.period_warning(sync.height_settings(ob))
        if warning:
            self.report({"WARNING"}, warning)
        else:
            via = "" if ob == context.active_object else f" (the teapot of twin {context.active_object.name!r})"
            self.report({"INFO"}, f"{mat.name}{via}: {ob.analytic_bump.pattern.title()} pattern")
        return {"FINISHED"}


CLASSES = (AB_OT_add_bump_material,)
MENUS = ()
