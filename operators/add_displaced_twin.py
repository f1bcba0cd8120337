# SPDX-License-Identifier: GPL-3.0-or-later
"""``analytic_bump.add_displaced_twin``: the true displacement p + h n beside the bump."""

import bpy

from ..selection import active_mesh
from ..bump import twin as bump_twin
from ..mesh import build as mesh_build


class AB_OT_add_displaced_twin(bpy.types.Operator):
    """Add a copy of the active teapot, displaced by its height pattern with Geometry Nodes
    (AB Displace), at its own resolution; it follows the teapot's height settings"""

    bl_idname = "analytic_bump.add_displaced_twin"
    bl_label = "Add Displaced Twin"
    bl_options = {"REGISTER", "UNDO"}

    resolution: bpy.props.IntProperty(
        name="Resolution", default=64, min=1, max=mesh_build.MAX_RESOLUTION,
        description="Segments per patch edge of the displaced mesh (triangles grow with its square)")
    spacing: bpy.props.FloatProperty(
        name="Spacing", default=1.3, min=0.0, soft_max=5.0,
        description="Place a new twin this many widths of the teapot to its right (0: in place)")

    @classmethod
    def poll(cls, context):
        return active_mesh(context) is not None

    def execute(self, context):
        source = active_mesh(context)
        if source is None:
            self.report({"ERROR"}, "Select a mesh (a Bézier Teapot) first")
            return {"CANCELLED"}
        if source.analytic_bump.source is not None:
            source = source.analytic_bump.source  # asked on a twin: rebuild that twin
        try:
            twin = bump_twin.make_twin(source, self.resolution, spacing=self.spacing)
        except (ValueError, MemoryError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        vertices = len(twin.data.vertices)
        self.report({"INFO"}, f"{twin.name}: {vertices:,} vertices displaced by {source.analytic_bump.pattern.title()}")
        return {"FINISHED"}


CLASSES = (AB_OT_add_displaced_twin,)
MENUS = ()
