# SPDX-License-Identifier: GPL-3.0-or-later
"""``analytic_bump.bake``: the teapot's analytic normal (tangent space) and height to images."""

import bpy

from ..bump import bake as bump_bake
from ..selection import active_mesh, teapot_of


class AB_OT_bake(bpy.types.Operator):
    """Bake the active teapot's bump to images for other renderers and game engines: the normal
    map (tangent space of the bake atlas UV map, which is kept on the mesh) and the height"""

    bl_idname = "analytic_bump.bake"
    bl_label = "Bake Maps"
    bl_options = {"REGISTER"}

    size: bpy.props.IntProperty(
        name="Width", default=1024, min=64, max=16384, soft_max=8192,
        description="Width of the images in pixels (height: half of it; one square tile per patch)")
    directory: bpy.props.StringProperty(
        name="Output Folder", default="//textures", subtype="DIR_PATH",
        description="Where the images go (// is the .blend file's folder): <object>_normal.png "
                    "(16-bit), <object>_height.exr (float, in object units)")
    maps: bpy.props.EnumProperty(
        name="Maps", options={"ENUM_FLAG"}, default={"NORMAL", "HEIGHT"},
        items=(("NORMAL", "Normal", "The bump material's normal in tangent space (OpenGL: +Y up)"),
               ("HEIGHT", "Height", "The height d, in object units")),
        description="Which maps to bake")
    samples: bpy.props.IntProperty(
        name="Samples", default=1, min=1, max=256,
        description="Cycles samples per texel (1: exactly at the texel's centre; more: averaged over it)")

    @classmethod
    def poll(cls, context):
        return active_mesh(context) is not None

    def execute(self, context):
        ob = teapot_of(active_mesh(context))  # from a twin: its teapot's bump
        error = bump_bake.check(ob)
        if error:
            self.report({"ERROR"}, error)
            return {"CANCELLED"}
        if self.directory.startswith("//") and not bpy.data.filepath:
            self.report({"ERROR"}, f"Save the .blend file first, or choose an Output Folder ({self.directory} "
                                   "is relative to the file)")
            return {"CANCELLED"}
        directory = bpy.path.abspath(self.directory)
        try:
            paths = bump_bake.bake(ob, self.size, directory, self.maps, samples=self.samples, scene=context.scene)
        except (ValueError, RuntimeError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Baked {', '.join(paths.values())}")
        return {"FINISHED"}


CLASSES = (AB_OT_bake,)
MENUS = ()
