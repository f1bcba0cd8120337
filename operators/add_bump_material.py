# SPDX-License-Identifier: GPL-3.0-or-later
"""``analytic_bump.add_bump_material``: shade the active teapot with an analytic bump.

With a displaced twin active, the operator shades the twin's teapot, as the panel (which shows
the teapot's settings for its twins) and Add Displaced Twin (which rebuilds the twin from its
teapot) do: a twin's shading is its Shading option (bump.twin), and its object settings hold
the analytic twin's own material, which ``sync`` rebuilds from the teapot's settings."""

import bpy

from ..selection import active_mesh, teapot_of
from ..bump import applied_scale
from ..bump import mapping as bump_mapping
from ..bump import material as bump_material
from ..bump import prepare, properties, sync
from ..bump.properties import plain_value
from ..bump import twin as bump_twin
from ..core import options, seams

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


def apply(ob, owner, method: str = bump_material.ANALYTIC, mapping_values=None):
    """Copy the height properties of ``owner`` into ``ob``'s settings, make or reuse the
    material, put it on the mesh and sync.  ``mapping_values``: (scale, rotation, shear) to
    set after the matrix (``owner.matrix`` is then their composition).  Returns (material,
    error message or '')."""
    if bump_twin.is_orphan(ob):
        return None, bump_twin.orphan_message(ob)
    missing = bump_material.missing_attributes(ob.data, getattr(owner, "frame", bump_material.FRAME_MESH),
                                               getattr(owner, "bump_model", bump_material.FIRST_ORDER))
    if missing:
        return None, missing_message(ob, missing, getattr(owner, "frame", bump_material.FRAME_MESH))
    try:
        sync.validated(properties.to_height_settings(owner))  # before anything changes
        users = users_material(ob) if method == bump_material.ANALYTIC else None
    except ValueError as exc:
        return None, str(exc)
    with sync.suspended():
        properties.copy_height_properties(owner, ob.analytic_bump)
        properties.copy_shading_properties(owner, ob.analytic_bump)
        if mapping_values is not None:
            bump_mapping.set_mapping(ob.analytic_bump, *mapping_values)
    mat = _material_for(ob, method, users)
    error = sync.sync(ob)
    if error:
        return None, error
    if not ob.material_slots:
        ob.data.materials.append(mat)
    elif ob.material_slots[0].material != mat and mat not in [slot.material for slot in ob.material_slots]:
        ob.material_slots[0].material = mat  # ours, or the copy of a user's material shared elsewhere
    return mat, ""


class _Given:
    """The operator's settings where the caller set them, the object's elsewhere: an operator
    run with no arguments (a script's re-apply) keeps what the object has."""

    def __init__(self, values):
        self.__dict__.update(values)


def _given_settings(op, s):
    """(settings to apply, (scale, rotation, shear) or None) from operator ``op`` over the
    object's settings ``s``: each property the caller set overrides the object's.  L is the
    caller's ``matrix``, or Scale/Rotation/Shear composed (unset ones the object's), or the
    object's own L, exactly as it is.  ValueError when both forms of L are given."""
    is_set = op.properties.is_property_set
    for name in options.OPTIONS:  # no hard limits on the arguments: refused here, not clamped
        if hasattr(op, name) and is_set(name):
            options.check(name, plain_value(getattr(op, name)))
    values = {name: plain_value(getattr(op if is_set(name) else s, name))
              for name in (*properties.HEIGHT_PROPERTY_NAMES, *properties.SHADING_PROPERTY_NAMES)}
    # (the redo panel sets all three: unchanged, they leave the object's L as it is, not recomposed)
    mapping_given = [n for n in bump_mapping.MAPPING_NAMES
                     if is_set(n) and plain_value(getattr(op, n)) != plain_value(getattr(s, n))]
    if mapping_given and is_set("matrix"):
        raise ValueError(f"give the matrix or {', '.join(n.title() for n in mapping_given)}, not both: "
                         "they are two forms of the same L")
    if not mapping_given:
        return _Given(values), None
    scale, rotation, shear = (plain_value(getattr(op if is_set(n) else s, n)) for n in bump_mapping.MAPPING_NAMES)
    values["matrix"] = options.check_mapping(scale, rotation, shear)
    return _Given(values), (scale, rotation, shear)


class AB_OT_add_bump_material(bpy.types.Operator):
    """Shade the active teapot (or a displaced twin's teapot) with a material whose normal comes
    from the analytic gradient of a height pattern (reuses the teapot's material if it has one)"""

    bl_idname = "analytic_bump.add_bump_material"
    bl_label = "Add Bump Material"
    bl_options = {"REGISTER", "UNDO"}
    __annotations__ = {**properties.annotations(), **properties.shading_annotations(),
                       **bump_mapping.operator_annotations()}

    @classmethod
    def poll(cls, context):
        return active_mesh(context) is not None

    def invoke(self, context, event):
        # Start from the teapot's current settings, so the redo panel edits them: L as Scale/
        # Rotation/Shear, or as the raw matrix where the teapot edits it so (Advanced, or an L
        # they cannot hold).
        ob = teapot_of(active_mesh(context))
        if ob is not None:
            s = ob.analytic_bump
            for name in (*properties.HEIGHT_PROPERTY_NAMES, *properties.SHADING_PROPERTY_NAMES):
                if name != "matrix" and not self.properties.is_property_set(name):
                    setattr(self, name, plain_value(getattr(s, name)))
            if not any(self.properties.is_property_set(n) for n in ("matrix", *bump_mapping.MAPPING_NAMES)):
                for name in (("matrix",) if s.use_raw_matrix else bump_mapping.MAPPING_NAMES):
                    setattr(self, name, plain_value(getattr(s, name)))
        return self.execute(context)

    def draw(self, context):
        row = self.layout.row(align=True)
        row.prop(self, "bump_model", expand=True)
        self.layout.row(align=True).prop(self, "frame", expand=True)
        properties.draw_pattern_properties(self.layout, self)
        if self.properties.is_property_set("matrix"):
            properties.draw_matrix(self.layout, self)
        else:
            col = self.layout.column(align=True)
            for name in bump_mapping.MAPPING_NAMES:
                col.prop(self, name)
        properties.draw_period_properties(self.layout, self)

    def execute(self, context):
        ob = teapot_of(active_mesh(context))
        if ob is None:
            self.report({"ERROR"}, "Select a mesh (a Bézier Teapot) first")
            return {"CANCELLED"}
        try:
            given, mapping_values = _given_settings(self, ob.analytic_bump)
        except ValueError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        mat, error = apply(ob, given, mapping_values=mapping_values)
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
