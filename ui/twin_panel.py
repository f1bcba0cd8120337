# SPDX-License-Identifier: GPL-3.0-or-later
"""The sidebar's "Adaptive Twin" sub-panel: the plan's per-patch summary and Re-plan."""

import bpy

from ..bump import twin_plan


class AB_PT_adaptive_twin(bpy.types.Panel):
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Analytic Bump"
    bl_label = "Adaptive Twin"
    bl_idname = "AB_PT_adaptive_twin"
    bl_parent_id = "AB_PT_main"

    @classmethod
    def poll(cls, context):
        return twin_plan.summary(context.active_object) is not None

    def draw(self, context):
        layout = self.layout
        for line in summary_lines(twin_plan.summary(context.active_object)):
            layout.label(text=line)
        layout.operator("analytic_bump.replan_twin", icon="FILE_REFRESH")


def summary_lines(s: dict) -> list[str]:
    """The panel's lines for a ``twin_plan.summary`` (layout-independent, tested headless)."""
    return [f"Planned for {s['pixel_size']:g} px at the render size",
            f"Segments per patch edge: min {s['min']}, median {s['median']:g}, max {s['max']}",
            f"Triangles: {s['triangles']:,}",
            f"Cells in view: {s['visible_cells']} of {s['cells']}"
            + (f", {s['saturated_cells']} at the rate cap" if s["saturated_cells"] else "")]


CLASSES = (AB_PT_adaptive_twin,)
