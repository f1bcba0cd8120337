# SPDX-License-Identifier: GPL-3.0-or-later
"""Strength, Distance and Invert of the material's AB Bump node as object settings
(``Object.analytic_bump.bump_strength`` ...), so that the sidebar edits them: pushed into the
node when edited, and after every rebuild of the material (a new bump model swaps the group).

A setting never edited is not pushed: a file whose AB Bump node a user set by hand in the shader
editor keeps that value until the sidebar's is edited.  The displaced twin does not read them
(it moves by Amplitude; Distance and Invert are the bump's, as on Blender's Bump node).
"""

from __future__ import annotations

import bpy

from . import material as bump_material

# (setting, AB Bump socket): the names the sidebar and the node use.
SOCKETS = (("bump_strength", "Strength"), ("bump_distance", "Distance"), ("bump_invert", "Invert"))


def annotations(update) -> dict:
    """The three settings as class annotations; ``update`` is called on change."""
    return {
        "bump_strength": bpy.props.FloatProperty(
            name="Strength", default=1.0, min=0.0, max=1.0, subtype="FACTOR", update=update,
            description="Mix between the surface's own normal (0) and the bumped normal (1), as on "
                        "Blender's Bump node (the material only: the twin is not affected)"),
        "bump_distance": bpy.props.FloatProperty(
            name="Distance", default=1.0, min=-1000.0, max=1000.0, soft_min=0.0, soft_max=4.0, update=update,
            description="Multiplier of the height d in the bump material, as on Blender's Bump node "
                        "(the displaced twin moves by Amplitude alone)"),
        "bump_invert": bpy.props.BoolProperty(
            name="Invert", default=False, update=update,
            description="Bump inwards where the height is positive, as on Blender's Bump node "
                        "(the material only: the twin is not affected)"),
    }


def bump_node(material):
    """The material's AB Bump group node (the analytic bump), or None (a Bump-node material,
    a material not built by the add-on)."""
    if material is None or material.node_tree is None:
        return None
    node = material.node_tree.nodes.get(bump_material.BUMP_NODE_NAME)
    return node if node is not None and node.bl_idname == "ShaderNodeGroup" else None


def push(settings, only_set: bool = True) -> None:
    """Write the settings into the AB Bump node of ``settings.material``; ``only_set``: only
    those the user has set (see the module's note)."""
    node = bump_node(settings.material)
    if node is None:
        return
    for prop, socket in SOCKETS:
        if only_set and not settings.is_property_set(prop):
            continue
        value = float(getattr(settings, prop))
        target = node.inputs.get(socket)
        if target is not None and target.default_value != value:
            target.default_value = value


def on_changed(self, context):
    """RNA update callback: the edited setting (and any other set one) into the node."""
    push(self)


def draw(layout, settings) -> None:
    col = layout.column(align=True)
    col.prop(settings, "bump_strength")
    col.prop(settings, "bump_distance")
    col.prop(settings, "bump_invert")
