# SPDX-License-Identifier: GPL-3.0-or-later
"""Height presets through Blender's preset system: a menu in the Height Pattern header with
the shipped presets (``presets/height/``, one per library pattern) and the user's own, saved
the standard way (``+``: scripts/presets/analytic_bump/height/<name>.py in the user folder)."""

from __future__ import annotations

import os

import bpy
from bl_operators.presets import AddPresetBase

from ..bump import properties
from ..selection import teapot_of

PRESET_SUBDIR = os.path.join("analytic_bump", "height")
SHIPPED_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "presets", "height")
# L last, exactly as saved: Scale/Rotation/Shear before it cannot hold every L (a singular one)
_MAPPING = ("scale", "rotation", "shear", "use_raw_matrix", "matrix")


def search_paths() -> list[str]:
    """Shipped presets first, then the user's (Blender's own preset folders)."""
    return [SHIPPED_DIR, *bpy.utils.preset_paths(PRESET_SUBDIR)]


def user_dir(create: bool = True) -> str:
    return bpy.utils.user_resource("SCRIPTS", path=os.path.join("presets", PRESET_SUBDIR), create=create)


def _presets_in(folder: str) -> dict:
    """{menu label: file} of the presets in ``folder`` (labels as Blender shows a preset's name)."""
    if not folder or not os.path.isdir(folder):
        return {}
    return {bpy.path.display_name(f, title_case=False): os.path.join(folder, f)
            for f in sorted(os.listdir(folder)) if f.lower().endswith(".py")}


def shipped_presets() -> dict:
    return _presets_in(SHIPPED_DIR)


def user_presets() -> dict:
    out = {}
    for folder in bpy.utils.preset_paths(PRESET_SUBDIR):
        out.update({k: v for k, v in _presets_in(folder).items() if k not in out})
    return out


def preset_entries() -> list:
    """(label, file) of each menu entry, sorted by label: a preset of the user's named like a
    shipped one replaces it (one entry, the user's: what they saved last is what they get)."""
    entries = {**shipped_presets(), **user_presets()}
    return sorted(entries.items(), key=lambda item: item[0].lower())


MENU_LABEL = "Height Presets"


class AB_MT_height_presets(bpy.types.Menu):
    bl_label = MENU_LABEL  # the chosen preset's name once one is applied (script.execute_preset)
    bl_idname = "AB_MT_height_presets"
    preset_subdir = PRESET_SUBDIR
    preset_operator = "script.execute_preset"

    def draw(self, context):
        for label, path in preset_entries():
            props = self.layout.operator(self.preset_operator, text=label, translate=False)
            props.filepath = path
            props.menu_idname = self.bl_idname


class AB_OT_height_preset_add(AddPresetBase, bpy.types.Operator):
    """Save the active teapot's height settings as a preset (or remove the chosen one)"""

    bl_idname = "analytic_bump.height_preset_add"
    bl_label = "Add Height Preset"
    preset_menu = AB_MT_height_presets.bl_idname
    preset_subdir = PRESET_SUBDIR
    preset_defines = ["ob = bpy.context.active_object", "s = (ob.analytic_bump.source or ob).analytic_bump"]

    @property
    def preset_values(self):
        """The pattern first (it picks the groups), then its own parameters and the values."""
        ob = bpy.context.active_object
        s = teapot_of(ob).analytic_bump
        names = ["pattern"]
        if s.pattern == properties.EXPRESSION:
            names += ["expression", "expression_params"]
        else:
            names += [prop for prop, pid, _param in properties.pattern_param_properties() if pid == s.pattern]
        names += ["amplitude", *_MAPPING, "period_min", "period_max", "offset", "pole_fade"]  # B before t
        return [f"s.{n}" for n in names]

    @classmethod
    def poll(cls, context):
        ob = context.active_object
        return ob is not None and ob.type == "MESH"

    def execute(self, context):
        if self.remove_active:
            message = removal_refusal(getattr(bpy.types, self.preset_menu).bl_label)
            if message:
                self.report({"ERROR"}, message)
                return {"CANCELLED"}
        return super().execute(context)


def removal_refusal(name: str) -> str:
    """Why "−" cannot remove the preset ``name`` ('' when it can: one of the user's)."""
    if name in user_presets():
        return ""
    if name in shipped_presets():
        return (f"'{name}' ships with Analytic Bump and cannot be removed; a preset of yours saved as "
                f"'{name}' replaces it in the menu")
    if name == MENU_LABEL:
        return "Choose a preset of yours in the menu first, then remove it with −"
    return f"No preset of yours is named '{name}'"


def draw_header_preset(layout):
    row = layout.row(align=True)
    row.menu(AB_MT_height_presets.bl_idname, text=AB_MT_height_presets.bl_label, icon="PRESET")
    row.operator(AB_OT_height_preset_add.bl_idname, text="", icon="ADD")
    row.operator(AB_OT_height_preset_add.bl_idname, text="", icon="REMOVE").remove_active = True


CLASSES = (AB_MT_height_presets, AB_OT_height_preset_add)
