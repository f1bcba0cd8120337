# SPDX-License-Identifier: GPL-3.0-or-later
"""``analytic_bump.add_bump_material``: shade the active teapot with an analytic bump.

With a displaced twin active, the operator shades the twin's teapot, as the panel (which shows
the teapot's settings for its twins) and Add Displaced Twin (which rebuilds the twin from its
teapot) do: a twin's shading is its Shading option (bump.twin), and its object settings hold
the analytic twin's own material, which ``sync`` rebuilds from the teapot's settings."""

import bpy

from ..selection import active_mesh, teapot_of
from ..bump import applied_scale
from ..bump import material as bump_material
from ..bump import properties, sync
from ..bump import twin as bump_twin
from ..core import seams

MATERIAL_PREFIX = "AB Bump · "


def users_material(ob):
    """The user's own material in ``ob``'s first slot that the bump goes into, or None: the
    material itself, or where another object wears it too (the bump would reach that object,
    without the teapot's attributes), a copy of it for the teapot, the original left as it was.
    ValueError (``material.adopt``) if it cannot take the bump."""
    slot = ob.material_slots[0].material if ob.material_slots else None
    if slot is None or slot == ob.analytic_bump.material or not bump_material.is_users(slot):
        return None
    if slot.get(bump_material.USER_KEY):  # the bump is in it already (``sync`` copies it per teapot)
        return slot
    bump_material.check_takes_bump(slot)
    if slot.users > 1:
        copy = slot.copy()
        copy.name = f"{slot.name} · Bump"
        slot = copy
    return bump_material.adopt(slot)


def _material_for(ob, method: str, users=None):
    """The object's managed material of ``method``: the user's (``users_material``) if given,
    else its own if it has one, else a new one."""
    s = ob.analytic_bump
    if users is not None:
        s.material = users
        return users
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


def apply(ob, owner, method: str = bump_material.ANALYTIC):
    """Copy the height properties of ``owner`` into ``ob``'s settings, make or reuse the
    material, put it on the mesh and sync.  Returns (material, error message or '')."""
    if bump_twin.is_orphan(ob):
        return None, bump_twin.orphan_message(ob)
    missing = bump_material.missing_attributes(ob.data, getattr(owner, "frame", bump_material.FRAME_MESH),
                                               getattr(owner, "bump_model", bump_material.FIRST_ORDER))
    if missing:
        return None, (f"{ob.name!r} lacks {', '.join(missing)}: add a Bézier Teapot (Add › Mesh) — "
                      "the analytic bump needs its exact tangents, normal and patch UVs")
    try:
        sync.validated(properties.to_height_settings(owner))  # before anything changes
        users = users_material(ob) if method == bump_material.ANALYTIC else None
    except ValueError as exc:
        return None, str(exc)
    with sync.suspended():
        properties.copy_height_properties(owner, ob.analytic_bump)
        properties.copy_shading_properties(owner, ob.analytic_bump)
    mat = _material_for(ob, method, users)
    error = sync.sync(ob)
    if error:
        return None, error
    if not ob.material_slots:
        ob.data.materials.append(mat)
    elif ob.material_slots[0].material != mat and mat not in [slot.material for slot in ob.material_slots]:
        ob.material_slots[0].material = mat  # ours, or the copy of a user's material shared elsewhere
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
        warning = applied_scale.follow(ob) or seams.period_warning(sync.height_settings(ob))
        if warning:
            self.report({"WARNING"}, warning)
        else:
            via = "" if ob == context.active_object else f" (the teapot of twin {context.active_object.name!r})"
            self.report({"INFO"}, f"{mat.name}{via}: {ob.analytic_bump.pattern.title()} pattern")
        return {"FINISHED"}


CLASSES = (AB_OT_add_bump_material,)
MENUS = ()
