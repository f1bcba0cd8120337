# SPDX-License-Identifier: GPL-3.0-or-later
"""The Analytic Bump panel in the 3D View's sidebar (N panel, tab "Analytic Bump")."""

import bpy

from ..bump import properties
from ..selection import active_mesh
from . import seam_cache


class _SidebarPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Analytic Bump"


class _MeshSubPanel(_SidebarPanel):
    bl_parent_id = "AB_PT_main"

    @classmethod
    def poll(cls, context):
        return active_mesh(context) is not None


class AB_PT_main(_SidebarPanel, bpy.types.Panel):
    bl_label = "Analytic Bump"
    bl_idname = "AB_PT_main"

    def draw(self, context):
        layout = self.layout
        layout.operator("mesh.primitive_bezier_teapot_add", icon="MESH_DATA")
        ob = active_mesh(context)
        if ob is None:
            layout.label(text="Select a teapot to shade it", icon="INFO")
            return
        source = ob.analytic_bump.source or ob
        if source != ob:
            layout.label(text=f"Twin of {source.name}: its settings", icon="LINKED")
        s = source.analytic_bump
        if s.error:
            box = layout.box()
            box.alert = True
            box.label(text=s.error, icon="ERROR")
        col = layout.column()
        col.operator("analytic_bump.add_bump_material", icon="MATERIAL")
        col.operator("analytic_bump.add_displaced_twin", icon="MOD_DISPLACE")
        col.operator("analytic_bump.compare", icon="IMAGE_REFERENCE")


class AB_PT_height(_MeshSubPanel, bpy.types.Panel):
    bl_label = "Height Pattern"
    bl_idname = "AB_PT_height"

    def draw(self, context):
        ob = context.active_object
        source = ob.analytic_bump.source or ob
        layout = self.layout
        layout.use_property_split = True
        properties.draw_height_properties(layout, source.analytic_bump)


class AB_PT_seams(_MeshSubPanel, bpy.types.Panel):
    """The seed's experiment made visible: does the pattern join across patch edges?"""

    bl_label = "Seams"
    bl_idname = "AB_PT_seams"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        ob = context.active_object
        source = ob.analytic_bump.source or ob
        report = seam_cache.report_for(source)
        if report is None:
            self.layout.label(text="No valid settings", icon="ERROR")
            return
        for line in report.lines():
            self.layout.label(text=line.strip())


CLASSES = (AB_PT_main, AB_PT_height, AB_PT_seams)
