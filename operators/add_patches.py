"""Patch sets as mesh objects: Add › Mesh › Bézier Patches (Newell's teapot, teacup, teaspoon),
File › Import › Bézier Patches (.bpt), and Rebuild, which changes an existing patch object's
resolution (and size, and the teapot's parts) in place, keeping its settings, materials and twin."""

from __future__ import annotations

import os

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ImportHelper
from bpy_extras.object_utils import AddObjectHelper, object_data_add

from .. import icons
from ..bump import sync
from ..bump import twin as bump_twin
from ..bump import twin_build
from ..core import bpt, tea_set, teapot
from ..mesh import build
from ..selection import active_mesh, teapot_of
from . import cursor_progress

_MODEL_ITEMS = tuple((m, tea_set.LABELS[m], f"Newell's {tea_set.LABELS[m].lower()} ({len(tea_set.raw_patches(m))} "
                      "bicubic patches)") for m in tea_set.MODELS)
_PART_ITEMS = tuple((p, p.title(), f"The teapot's {p.lower()} patches") for p in teapot.PARTS)


def _resolution_property():
    return IntProperty(name="Resolution", description="Segments along each patch edge (each patch has (N+1)² vertices)",
                       default=16, min=1, max=build.MAX_RESOLUTION, soft_max=128)


def _size_property():
    return FloatProperty(name="Size", description="Uniform scale of the data's coordinates; 1 keeps the data's units",
                         default=1.0, min=0.0, soft_min=0.01, soft_max=100.0, subtype="DISTANCE")


def build_mesh(operator, failed: str, resolution, parts, size, name: str, patch_set):
    """``build.teapot_mesh`` with the cursor's progress; None (and an error reported, starting
    with ``failed``) where the arguments or the memory refuse it.  Nothing is left behind."""
    try:
        with cursor_progress.shown(bpy.context) as progress:
            return build.teapot_mesh(resolution, parts, size, name=name, progress=progress, patch_set=patch_set)
    except MemoryError as exc:  # build.MeshTooLarge, or a real allocation failure
        operator.report({"ERROR"}, f"{failed}: {exc or 'out of memory'}")
    except (ValueError, FloatingPointError) as exc:
        operator.report({"ERROR"}, f"{failed}: {exc}")
    return None


class MESH_OT_primitive_bezier_patches_add(bpy.types.Operator, AddObjectHelper):
    """Add one of Newell's Bézier patch models: each patch its own grid, with exact normals and derivatives"""

    bl_idname = "mesh.primitive_bezier_patches_add"
    bl_label = "Bézier Patches"
    bl_options = {"REGISTER", "UNDO"}

    model: EnumProperty(name="Model", description="Which of Newell's 1975 tea set", items=_MODEL_ITEMS,
                        default="TEAPOT")
    resolution: _resolution_property()
    size: _size_property()

    def execute(self, context):
        label = tea_set.LABELS[self.model]
        mesh = build_mesh(self, f"Bézier {label} not added", self.resolution, None, self.size, label,
                          tea_set.patch_set(self.model))
        if mesh is None:
            return {"CANCELLED"}
        object_data_add(context, mesh, operator=self)
        return {"FINISHED"}


class IMPORT_MESH_OT_bezier_patches(bpy.types.Operator, ImportHelper):
    """Import bicubic Bézier patches from a .bpt text file as one mesh object with exact frames"""

    bl_idname = "import_mesh.bezier_patches"
    bl_label = "Import Bézier Patches"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = bpt.EXTENSION
    filter_glob: StringProperty(default="*" + bpt.EXTENSION, options={"HIDDEN"})
    resolution: _resolution_property()
    size: _size_property()
    orient: BoolProperty(name="Orient from the Data", default=True,
                         description="Swap u and v of patches whose normal points into the solid (decided by "
                                     "ray parity); off: keep each patch's normal as the file's row order gives it")

    def execute(self, context):
        path = self.filepath
        name = os.path.splitext(os.path.basename(path))[0] or "Bézier Patches"
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        except (OSError, UnicodeDecodeError) as exc:
            self.report({"ERROR"}, f"Cannot read {path!r}: {exc}")
            return {"CANCELLED"}
        try:
            nets = bpt.parse(text)
            patch_set = tea_set.imported(nets, orient=self.orient)
        except ValueError as exc:
            self.report({"ERROR"}, f"{os.path.basename(path)}: {exc}")
            return {"CANCELLED"}
        mesh = build_mesh(self, f"{os.path.basename(path)} not imported", self.resolution, None, self.size, name, patch_set)
        if mesh is None:
            return {"CANCELLED"}
        object_data_add(context, mesh)
        self.report({"INFO"}, f"Imported {len(patch_set)} patches from {os.path.basename(path)}")
        return {"FINISHED"}


def _patch_object(context):
    """The active patch object (a twin's source for a twin), or None."""
    ob = teapot_of(active_mesh(context))
    if ob is None or ob.type != "MESH" or ob.data.get(build.PARAMETERS_KEY) is None:
        return None
    return ob


class AB_OT_rebuild_patches(bpy.types.Operator):
    """Rebuild the active patch object's mesh at another resolution (or size, or the teapot's parts), keeping its bump settings, materials and twin"""

    bl_idname = "analytic_bump.rebuild_patches"
    bl_label = "Rebuild Patches"
    bl_options = {"REGISTER", "UNDO"}

    resolution: _resolution_property()
    size: _size_property()
    parts: EnumProperty(name="Parts", description="The teapot's parts to keep (other models have one part)",
                        items=_PART_ITEMS, options={"ENUM_FLAG"}, default=set(teapot.PARTS))

    @classmethod
    def poll(cls, context):
        if _patch_object(context) is None:
            cls.poll_message_set("Select a Bézier patch object made by Analytic Bump")
            return False
        return True

    def invoke(self, context, event):
        self._fill_unset(_patch_object(context))
        return self.execute(context)

    def _fill_unset(self, ob):
        """Arguments not given keep the object's own values (an operator called with none keeps
        the object as built)."""
        stored = ob.data[build.PARAMETERS_KEY]
        if not self.properties.is_property_set("resolution"):
            self.resolution = int(stored["resolution"])
        if not self.properties.is_property_set("size"):
            self.size = float(stored["size"])
        if not self.properties.is_property_set("parts"):
            kept = set(stored["parts"]) & set(teapot.PARTS)
            self.parts = kept or set(teapot.PARTS)

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "resolution")
        layout.prop(self, "size")
        ob = _patch_object(context)
        if ob is not None and build.patch_set_of(ob.data).model == "TEAPOT":
            layout.prop(self, "parts")

    def execute(self, context):
        ob = _patch_object(context)
        if ob is None:
            self.report({"ERROR"}, "Select a Bézier patch object made by Analytic Bump")
            return {"CANCELLED"}
        self._fill_unset(ob)
        old = ob.data
        try:
            patch_set = build.patch_set_of(old)
        except ValueError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        parts = set(self.parts) if patch_set.model == "TEAPOT" else None
        mesh = build_mesh(self, f"{ob.name} not rebuilt", self.resolution, parts, self.size, old.name, patch_set)
        if mesh is None:
            return {"CANCELLED"}
        stored = old[build.PARAMETERS_KEY]
        geometry_changed = float(stored["size"]) != self.size or sorted(stored["parts"]) != sorted(mesh[build.PARAMETERS_KEY]["parts"])
        for mat in old.materials:  # slot by slot, as they were
            mesh.materials.append(mat)
        twin_build.replace_mesh(ob, mesh)
        # A twin is built from its source's patches at the source's size and parts: rebuilt
        # with its own settings where those changed.
        for twin in sync.twins_of(ob) if geometry_changed else ():
            try:
                bump_twin.make_twin(ob, **bump_twin.build_settings(twin))
            except (ValueError, MemoryError) as exc:
                self.report({"WARNING"}, f"{twin.name} not rebuilt: {exc}")
        error = sync.sync(ob)
        if error:
            self.report({"WARNING"}, error)
        return {"FINISHED"}


def menu_add(menu, context):
    """Entries in Add › Mesh: one per model of the tea set (the teapot also has its own)."""
    for model in tea_set.MODELS[1:]:
        op = menu.layout.operator(MESH_OT_primitive_bezier_patches_add.bl_idname,
                                  text=f"Bézier {tea_set.LABELS[model]}", icon=icons.TEAPOT)
        op.model = model


def menu_import(menu, context):
    menu.layout.operator(IMPORT_MESH_OT_bezier_patches.bl_idname, text="Bézier Patches (.bpt)")


CLASSES = (MESH_OT_primitive_bezier_patches_add, IMPORT_MESH_OT_bezier_patches, AB_OT_rebuild_patches)
MENUS = ((bpy.types.VIEW3D_MT_mesh_add, menu_add), (bpy.types.TOPBAR_MT_file_import, menu_import))
