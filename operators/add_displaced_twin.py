# SPDX-License-Identifier: GPL-3.0-or-later
"""``analytic_bump.add_displaced_twin``: the true displacement p + h n beside the bump."""

import bpy

from ..selection import active_mesh, teapot_of
from ..bump import twin as bump_twin
from ..bump import twin_plan
from ..mesh import build as mesh_build
from . import cursor_progress


def _twin_to_rebuild(context, source):
    """The twin the operator rebuilds: the active object if it is one of ``source``'s twins (with
    several, the one asked on), else ``source``'s first; None for none (an orphan twin has none)."""
    if source is None:
        return None
    active = active_mesh(context)
    if active is not None and active != source and active.analytic_bump.source == source:
        return active
    return bump_twin.find_twin(source)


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
    shading: bpy.props.EnumProperty(
        name="Shading", default="MESH",
        items=(("MESH", "Mesh", "The displaced mesh's own normals (depend on its resolution)"),
               ("ANALYTIC", "Analytic", "The exact normal of p + d·n at every shading point, from the twin's own "
                                        "attributes: independent of the resolution")),
        description="How the displaced twin is shaded")

    resolution_mode: bpy.props.EnumProperty(
        name="Resolution Mode", default="UNIFORM",
        items=(("UNIFORM", "Uniform", "Every patch at Resolution segments per edge"),
               ("ADAPTIVE", "Adaptive", "Per patch (and per part of a patch) as fine as the scene camera needs, "
                                        "within Pixel Size of the exact p + d·n at the render size; crack-free")),
        description="How the twin's resolution is chosen")
    pixel_size: bpy.props.FloatProperty(
        name="Pixel Size", default=1.0, min=0.05, soft_max=8.0, precision=2,
        description="Adaptive: the most the twin's triangles may stray from p + d·n on screen, in pixels "
                    "(off-screen and back-facing parts: 4 times that)")

    @classmethod
    def poll(cls, context):
        return active_mesh(context) is not None

    def invoke(self, context, event):
        self._keep_twin_settings(context)  # the redo panel then edits the twin's own settings
        return self.execute(context)

    def _keep_twin_settings(self, context):
        """Each setting the caller did not give is the twin's own, where there is a twin: run
        again (a click, or a script's re-apply with no arguments) it rebuilds the twin as it
        is, not uniform at 64 segments with mesh shading."""
        source = teapot_of(active_mesh(context))
        twin = _twin_to_rebuild(context, source)  # None for an orphan twin
        if twin is None:
            return
        is_set = self.properties.is_property_set
        if not is_set("resolution_mode") and is_set("resolution") != is_set("pixel_size"):
            # a resolution alone asks for a uniform twin, a pixel size alone for an adaptive one
            self.resolution_mode = "UNIFORM" if is_set("resolution") else "ADAPTIVE"
        for prop, value in bump_twin.build_settings(twin).items():
            if not is_set(prop):
                setattr(self, prop, value)

    def execute(self, context):
        source = teapot_of(active_mesh(context))  # asked on a twin: rebuild that twin
        if source is None:
            self.report({"ERROR"}, "Select a mesh (a Bézier Teapot) first")
            return {"CANCELLED"}
        self._keep_twin_settings(context)
        try:
            with cursor_progress.shown(context) as progress:  # a twin at 256 segments takes seconds
                twin = bump_twin.make_twin(source, self.resolution, spacing=self.spacing, shading=self.shading,
                                           resolution_mode=self.resolution_mode, pixel_size=self.pixel_size,
                                           scene=context.scene, progress=progress,
                                           twin=_twin_to_rebuild(context, source))
        except (ValueError, MemoryError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        if self.resolution_mode == "ADAPTIVE":
            plan = twin_plan.summary(twin)
            self.report({"INFO"}, f"{twin.name}: {plan['triangles']:,} triangles planned for {self.pixel_size:g} px, "
                                  f"{plan['min']}–{plan['max']} segments per patch edge")
            return {"FINISHED"}
        vertices = len(twin.data.vertices)
        self.report({"INFO"}, f"{twin.name}: {vertices:,} vertices displaced by {source.analytic_bump.pattern.title()}")
        return {"FINISHED"}


class AB_OT_replan_twin(bpy.types.Operator):
    """Re-plan the active adaptive displaced twin (or the active teapot's) for the scene camera
    as it is now (after the camera or the twin moved, the render size or the height settings
    changed), over the frames it was planned for if it was planned for several"""

    bl_idname = "analytic_bump.replan_twin"
    bl_label = "Re-plan"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return twin_plan.adaptive_twin_of(context.active_object) is not None

    def execute(self, context):
        twin = twin_plan.adaptive_twin_of(context.active_object)
        if twin is None:
            self.report({"ERROR"}, "Select an adaptive displaced twin (or its teapot) first")
            return {"CANCELLED"}
        frames = twin_plan.recorded_frames(twin)
        before = twin.data
        try:
            with cursor_progress.shown(context) as progress:  # over many frames: seconds (a frame change each)
                plan = twin_plan.replan(twin, context.scene, frames=frames, progress=progress)
        except (ValueError, MemoryError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        s = plan.summary()
        if twin.data == before:
            self.report({"INFO"}, f"{twin.name}: re-planned, the same {s['triangles']:,} triangles (its mesh is kept)")
            return {"FINISHED"}
        self.report({"INFO"}, f"{twin.name}: re-planned, {s['triangles']:,} triangles, "
                              f"{s['min']}–{s['max']} segments per patch edge")
        return {"FINISHED"}


CLASSES = (AB_OT_add_displaced_twin, AB_OT_replan_twin)
MENUS = ()
