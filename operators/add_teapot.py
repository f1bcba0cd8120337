"""Add › Mesh › Bézier Teapot: the teapot's patches as one mesh object (see ``mesh.build``)."""

import bpy
from bpy.props import EnumProperty, FloatProperty, IntProperty
from bpy_extras.object_utils import AddObjectHelper, object_data_add

from .. import icons
from ..core import options, teapot
from ..mesh import build
from . import cursor_progress

_PART_ITEMS = tuple((p, p.title(), f"Add the teapot's {p.lower()} patches") for p in teapot.PARTS)


class MESH_OT_primitive_bezier_teapot_add(bpy.types.Operator, AddObjectHelper):
    """Add the Utah teapot: each Bézier patch its own grid, with exact normals and derivatives"""

    bl_idname = "mesh.primitive_bezier_teapot_add"
    bl_label = "Bézier Teapot"
    bl_options = {"REGISTER", "UNDO"}

    resolution: IntProperty(
        name="Resolution",
        description="Segments along each patch edge (the mesh has 32 (N+1)² vertices)",
        default=16,
        min=1,
        max=build.MAX_RESOLUTION,
        soft_max=128,  # dragging past this is rarely wanted; typing allows up to max
    )
    parts: EnumProperty(
        name="Parts",
        description="Teapot parts to add",
        items=_PART_ITEMS,
        options={"ENUM_FLAG"},
        default=set(teapot.PARTS),
    )
    size: FloatProperty(
        name="Size",
        description="Overall scale; 1 keeps the data's units. Any positive size (0 or less is refused "
                    "with a message, not clamped)",
        default=1.0,
        soft_min=0.01,
        soft_max=100.0,
        subtype="DISTANCE",
    )

    def execute(self, context):
        try:
            options.check_size(self.size)
        except ValueError as exc:
            self.report({"ERROR"}, f"Bézier Teapot not added: {exc}")
            return {"CANCELLED"}
        try:
            with cursor_progress.shown(context) as progress:  # a second at 256 segments, more above
                mesh = build.teapot_mesh(self.resolution, self.parts, self.size, name="Teapot", progress=progress)
        except MemoryError as exc:  # build.MeshTooLarge, or a real allocation failure
            self.report({"ERROR"}, f"Bézier Teapot not added: {exc or 'out of memory'}")
            return {"CANCELLED"}
        except ValueError as exc:
            self.report({"ERROR"}, f"Bézier Teapot not added: {exc}")
            return {"CANCELLED"}
        object_data_add(context, mesh, operator=self)
        return {"FINISHED"}


def menu_func(menu, context):
    """Entry in Add › Mesh."""
    menu.layout.operator(MESH_OT_primitive_bezier_teapot_add.bl_idname, text="Bézier Teapot", icon=icons.TEAPOT)


CLASSES = (MESH_OT_primitive_bezier_teapot_add,)
MENUS = ((bpy.types.VIEW3D_MT_mesh_add, menu_func),)
