# SPDX-License-Identifier: GPL-3.0-or-later
"""The Analytic Bump panel in the 3D View's sidebar (N panel, tab "Analytic Bump")."""

import bpy

from .. import icons
from ..bump import bump_inputs
from ..bump import mapping as bump_mapping
from ..bump import material as bump_material
from ..bump import prepare, properties, sync
from ..bump import twin as bump_twin
from ..mesh import build as mesh_build
from ..mesh import checksum
from ..selection import active_mesh, teapot_of
from . import jobs, presets, report_cache


# What frame='PATCH' costs over 'MESH' in render time (same scene, same run, interleaved; median
# of the per-pass ratios): ``python bench/shading_bench.py --frame-cost --repeat 15 --size 200
# 150`` printed 1.26-1.28x on Waves and 1.17-1.19x on Rough (first order; 1.31-1.36x / 1.19-1.21x exact), Blender
# 5.2.4, Cycles CPU, 1 thread, teapot at 16 segments.
PATCH_FRAME_COST = "Patch: about +25% render time (Waves), +20% (Rough)"


def frame_note(ob, frame: str) -> str:
    """The panel's note on the frame, for a mesh whose vertices were moved since it was built
    (an equal Apply Scale is followed, ``bump.applied_scale``): with 'PATCH' that the bump
    shades the patches, with 'MESH' that its tangents are the patches' ('' otherwise).  Cheap:
    the checksum comparison is cached (``mesh.checksum``)."""
    if ob is None or ob.type != "MESH" or not checksum.is_edited(ob.data):
        return ""
    if frame == "PATCH":
        return "Mesh edited: Patch shades the patches, not the edited mesh"
    return "Mesh edited: the bump's tangents are the patches', not the edited mesh's"


class _SidebarPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Analytic Bump"


def unusable_line(ob) -> str:
    """One line saying what to do when the add-on cannot shade ``ob`` (a mesh, or a twin's
    teapot, without the patch attributes the bump reads: a cube, a mesh of the user's); '' when
    it can.  The panel then shows this instead of settings that could only end in an error."""
    source = teapot_of(ob)
    if source is None or source.type != "MESH" or not bump_material.missing_attributes(source.data):
        return ""
    return f"{source.name} is not a Bézier teapot: add one (Add › Mesh › Bézier Teapot)"


def _shows_settings(context) -> bool:
    """Whether the sub-panels have settings to show: a mesh the add-on can shade, and not a
    twin whose teapot is gone."""
    ob = active_mesh(context)
    return ob is not None and not bump_twin.is_orphan(ob) and not unusable_line(ob)


class _MeshSubPanel(_SidebarPanel):
    bl_parent_id = "AB_PT_main"

    @classmethod
    def poll(cls, context):
        return _shows_settings(context)


class AB_PT_main(_SidebarPanel, bpy.types.Panel):
    bl_label = "Analytic Bump"
    bl_idname = "AB_PT_main"

    def draw(self, context):
        layout = self.layout
        layout.operator("mesh.primitive_bezier_teapot_add", icon=icons.TEAPOT)
        job = jobs.current()
        if job is not None:
            box = layout.box()
            box.label(text=f"{job.title}: {job.stage} (Esc cancels)", icon="TIME")
        ob = active_mesh(context)
        if ob is None:
            layout.label(text="Select a teapot to shade it", icon="INFO")
            return
        if bump_twin.is_orphan(ob):
            box = layout.box()
            box.label(text="Displaced twin of a deleted teapot:", icon="UNLINKED")
            box.label(text="kept as it was, with no settings to follow")
            return
        unusable = unusable_line(ob)
        if unusable:
            layout.label(text=unusable, icon="INFO")
            return
        source = teapot_of(ob)
        if source != ob:
            layout.label(text=f"Twin of {source.name}: its settings", icon="LINKED")
        s = source.analytic_bump
        if s.error:
            box = layout.box()
            box.alert = True
            box.label(text=s.error, icon="ERROR")
        stray = sync.stray_displace(source)
        if stray:
            layout.box().label(text=stray, icon="INFO")
        layout.row(align=True).prop(s, "bump_model", expand=True)
        bump_inputs.draw(layout, s)
        report = report_cache.fold_report_for(source)
        if report is not None and report.warning():
            box = layout.box()
            box.alert = True
            box.label(text=f"Folds {100 * report.folded:.2g}%, grazing {100 * report.grazing:.2g}% of the surface",
                      icon="ERROR")
            box.label(text="No normal is right there: lower the amplitude")
        col = layout.column(align=True)
        col.row(align=True).prop(s, "frame", expand=True)
        col.label(text=PATCH_FRAME_COST)
        note = frame_note(source, s.frame)
        if note:
            layout.box().label(text=note, icon="INFO")
        _draw_prepare(layout, source)
        col = layout.column()
        built = source.data.get(mesh_build.PARAMETERS_KEY) if source.type == "MESH" else None
        if built is not None:
            col.operator("analytic_bump.rebuild_patches", icon="FILE_REFRESH",
                         text=f"Rebuild ({int(built['resolution'])} segments)")
        col.operator("analytic_bump.add_bump_material", icon=icons.BUMP_MATERIAL)
        col.operator("analytic_bump.add_displaced_twin", icon=icons.TWIN)
        col.operator("analytic_bump.compare", icon=icons.COMPARE)
        row = col.row()
        row.enabled = s.material is not None  # what it bakes is the bump material
        row.operator("analytic_bump.bake", icon="RENDER_STILL")
        summary = comparison_lines(context)
        if summary:
            box = layout.box()
            for line in summary:
                box.label(text=line)


PREPARE_NOTE = "Not prepared: frames from its UV map"
PREPARE_AGAIN = "Prepare Again (after mesh or UV edits)"


def prepare_offer(mesh):
    """What the panel offers for Prepare Mesh: None on a Bézier patch mesh (its frames are the
    patches'), ``PREPARE_AGAIN`` on a prepared mesh, ``PREPARE_NOTE`` (with the button) on a
    mesh that lacks the bump's attributes."""
    if prepare.is_patch_mesh(mesh):
        return None
    return PREPARE_AGAIN if prepare.is_prepared(mesh) else PREPARE_NOTE


def _draw_prepare(layout, ob) -> None:
    offer = prepare_offer(ob.data)
    if offer == PREPARE_AGAIN:
        layout.operator("analytic_bump.prepare_mesh", text=PREPARE_AGAIN, icon="FILE_REFRESH")
    elif offer == PREPARE_NOTE:
        box = layout.box()
        box.label(text=PREPARE_NOTE, icon="INFO")
        box.operator("analytic_bump.prepare_mesh", icon="MOD_UVPROJECT")


def comparison_lines(context) -> list[str]:
    """The last comparison's metrics, one line per method (empty before any comparison)."""
    text = getattr(context.window_manager, "analytic_bump_compare", "")
    return [line for line in text.splitlines() if line.strip()]


class AB_PT_height(_MeshSubPanel, bpy.types.Panel):
    bl_label = "Height Pattern"
    bl_idname = "AB_PT_height"

    def draw_header_preset(self, context):
        presets.draw_header_preset(self.layout)

    def draw(self, context):
        ob = context.active_object
        source = teapot_of(ob)
        layout = self.layout
        layout.use_property_split = True
        properties.draw_pattern_properties(layout, source.analytic_bump)
        bump_mapping.draw(layout, source.analytic_bump)
        # here, not in the closed Mapping sub-panel: it changes what this panel shows
        layout.prop(source.analytic_bump, "use_raw_matrix")


class AB_PT_mapping(_SidebarPanel, bpy.types.Panel):
    """t, B and the pole fade: what most users leave alone."""

    bl_label = "Mapping"
    bl_idname = "AB_PT_mapping"
    bl_parent_id = "AB_PT_height"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context):
        return _shows_settings(context)

    def draw(self, context):
        ob = context.active_object
        s = teapot_of(ob).analytic_bump
        layout = self.layout
        layout.use_property_split = True
        properties.draw_period_properties(layout, s)
        layout.label(text="t is wrapped into one period when edited", icon="INFO")


class AB_PT_seams(_MeshSubPanel, bpy.types.Panel):
    """Does the pattern join across the patch edges? (Where it does not, the displaced twin cracks.)"""

    bl_label = "Seams"
    bl_idname = "AB_PT_seams"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        ob = context.active_object
        source = teapot_of(ob)
        report = report_cache.seam_report_for(source)
        if report is None:
            self.layout.label(text="No valid settings", icon="ERROR")
            return
        for line in report.lines():
            self.layout.label(text=line.strip())


CLASSES = (AB_PT_main, AB_PT_height, AB_PT_mapping, AB_PT_seams)
