# SPDX-License-Identifier: GPL-3.0-or-later
"""``Object.analytic_bump``: an object's height settings, the one source of truth for its bump
material and its displaced twins (see ``sync``)."""

import bpy

from . import guard
from . import bump_inputs
from . import mapping as bump_mapping
from . import properties, sync


def _settings_annotations():
    ann = properties.annotations(update=sync.on_setting_changed, value_update=sync.on_value_changed,
                                 offset_update=sync.on_offset_changed, guard=guard.guarded)
    ann.update(bump_mapping.annotations(sync.on_value_changed, sync.on_setting_changed, guard=guard.guarded))
    ann.update(properties.shading_annotations(update=sync.on_setting_changed))
    ann.update(bump_inputs.annotations(update=bump_inputs.on_changed))
    ann.update({
        "material": bpy.props.PointerProperty(
            name="Bump Material", type=bpy.types.Material,
            description="The analytic-bump material these settings drive"),
        "bump_node_material": bpy.props.PointerProperty(
            name="Bump-Node Material", type=bpy.types.Material,
            description="A material with Blender's Bump node fed by the same height (comparison)"),
        "source": bpy.props.PointerProperty(
            name="Source", type=bpy.types.Object,
            description="For a displaced twin: the object whose settings it follows"),
        "error": bpy.props.StringProperty(name="Error", description="Why the last change was not applied"),
        guard.ACCEPTED: bpy.props.StringProperty(
            name="Accepted Values", options={"HIDDEN"},
            description="The last value of each numeric setting that was accepted (what a refused one goes back to)"),
    })
    return ann


AB_PG_settings = type(
    "AB_PG_settings",
    (bpy.types.PropertyGroup,),
    {"__annotations__": _settings_annotations(), "__doc__": "Analytic Bump height settings"},
)

CLASSES = (AB_PG_settings,)


def register_properties():
    bpy.types.Object.analytic_bump = bpy.props.PointerProperty(type=AB_PG_settings)


def unregister_properties():
    del bpy.types.Object.analytic_bump
