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
        return twin_plan.adaptive_twin_of(context.active_object) is not None

    def draw(self, context):
        layout = self.layout
        twin = twin_plan.adaptive_twin_of(context.active_object)  # the active twin, or the teapot's
        if twin != context.active_object:
            layout.label(text=f"Of {twin.name}", icon="LINKED")
        changes = twin_plan.out_of_date(twin, context.scene, update=False)  # evaluated before the redraw
        for line in summary_lines(twin_plan.summary(twin), changes):
            row = layout.row()
            row.alert = line in changes or line == OUT_OF_DATE
            row.label(text=line)
        row = layout.row()
        row.alert = bool(changes)
        row.operator("analytic_bump.replan_twin", icon="FILE_REFRESH")


OUT_OF_DATE = "Out of date since it was planned:"


def summary_lines(s: dict, changes=()) -> list[str]:
    """The panel's lines for a ``twin_plan.summary`` and what changed since the plan was made
    (``twin_plan.out_of_date``); layout-independent, tested headless."""
    frames = s.get("frames")
    over = ""
    if frames:
        lo, hi = min(frames), max(frames)
        over = f", frames {lo}–{hi}" if len(set(frames)) == hi - lo + 1 else f", {len(set(frames))} frames"
    lines = [f"Planned for {s['pixel_size']:g} px at the render size{over}",
             f"Segments per patch edge: min {s['min']}, median {s['median']:g}, max {s['max']}",
             f"Triangles: {s['triangles']:,}",
             f"Cells in view: {s['visible_cells']} of {s['cells']}"
             + (f", {s['saturated_cells']} at the rate cap" if s["saturated_cells"] else "")]
    if s.get("p99_px") is not None:
        lines.append(f"Measured on screen: p99 {s['p99_px']:.2f} px, max {s['max_px']:.2f} px ({s['samples']:,} samples)")
    if changes:
        lines += [OUT_OF_DATE, *changes]
    return lines


CLASSES = (AB_PT_adaptive_twin,)
