# SPDX-License-Identifier: GPL-3.0-or-later
"""Edit › Preferences › Add-ons › Analytic Bump: memory budget, default output folder, samples."""

from __future__ import annotations

import bpy

from ..mesh import memory

ADDON_PACKAGE = __package__.rpartition(".")[0]  # the extension's own package, as Blender imported it
_GIB = 1024 ** 3


def _apply_budget(self, _context=None):
    memory.set_budget(int(self.memory_budget_gib * _GIB) if self.memory_budget_gib > 0 else None)


class AB_preferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_PACKAGE

    memory_budget_gib: bpy.props.FloatProperty(
        name="Memory Budget (GiB)", default=0.0, min=0.0, soft_max=256.0, precision=1, update=_apply_budget,
        description="Refuse teapots and twins whose mesh would need more than this much memory "
                    "(0: what the system has available; the ANALYTIC_BUMP_MEMORY_LIMIT environment "
                    "variable, in bytes, still wins)")
    output_folder: bpy.props.StringProperty(
        name="Comparison Output", subtype="DIR_PATH", default="",
        description="Default folder for the comparison's compare.png, error.png and metrics.json "
                    "(empty: next to the .blend file, or the temporary folder)")
    samples: bpy.props.IntProperty(
        name="Comparison Samples", default=32, min=1, max=4096,
        description="Default Cycles samples of the comparison's renders")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "memory_budget_gib")
        layout.prop(self, "output_folder")
        layout.prop(self, "samples")


def get(context=None):
    """The add-on's preferences, or None (e.g. while it is not enabled)."""
    context = context or bpy.context
    addon = context.preferences.addons.get(ADDON_PACKAGE)
    return addon.preferences if addon is not None else None


def apply_saved():
    """Called on register: the saved memory budget takes effect."""
    prefs = get()
    if prefs is not None:
        _apply_budget(prefs)


CLASSES = (AB_preferences,)
