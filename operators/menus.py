# SPDX-License-Identifier: GPL-3.0-or-later
"""Where users look: Object menu and object context menu (so F3 finds the operators too), and
the generated groups under their own category in the Shader and Geometry Node editors' Add
menus."""

import bpy

from .. import icons
from ..nodes.groups import HASH_KEY

_TREE_NODE = {"ShaderNodeTree": "ShaderNodeGroup", "GeometryNodeTree": "GeometryNodeGroup"}


class AB_MT_object(bpy.types.Menu):
    bl_label = "Analytic Bump"
    bl_idname = "AB_MT_object"

    def draw(self, context):
        layout = self.layout
        layout.operator("mesh.primitive_bezier_teapot_add", icon=icons.TEAPOT)
        layout.separator()
        layout.operator("analytic_bump.add_bump_material", icon=icons.BUMP_MATERIAL)
        layout.operator("analytic_bump.add_displaced_twin", icon=icons.TWIN)
        layout.operator("analytic_bump.compare", icon=icons.COMPARE)


def generated_groups(tree_type: str) -> list:
    """The add-on's generated node groups of ``tree_type``, by name."""
    return sorted((g for g in bpy.data.node_groups if g.bl_idname == tree_type and g.get(HASH_KEY)),
                  key=lambda g: g.name)


class AB_MT_node_add(bpy.types.Menu):
    bl_label = "Analytic Bump"
    bl_idname = "AB_MT_node_add"

    @classmethod
    def poll(cls, context):
        return getattr(context.space_data, "tree_type", None) in _TREE_NODE

    def draw(self, context):
        tree_type = context.space_data.tree_type
        groups = generated_groups(tree_type)
        if not groups:
            self.layout.label(text="Add a bump material or a twin first", icon="INFO")
        for group in groups:
            op = self.layout.operator("node.add_node", text=group.name, icon="NODETREE")
            op.type = _TREE_NODE[tree_type]
            op.use_transform = True
            item = op.settings.add()
            item.name = "node_tree"
            item.value = f"bpy.data.node_groups[{group.name!r}]"


def object_menu(menu, context):
    menu.layout.separator()
    menu.layout.menu(AB_MT_object.bl_idname, icon=icons.TEAPOT)


def node_add_menu(menu, context):
    if getattr(context.space_data, "tree_type", None) in _TREE_NODE:
        menu.layout.menu(AB_MT_node_add.bl_idname, icon=icons.TEAPOT)


CLASSES = (AB_MT_object, AB_MT_node_add)
MENUS = (
    (bpy.types.VIEW3D_MT_object, object_menu),
    (bpy.types.VIEW3D_MT_object_context_menu, object_menu),
    (bpy.types.NODE_MT_add, node_add_menu),
)
