# SPDX-License-Identifier: GPL-3.0-or-later
"""The one place where Blender classes, properties and menu entries are registered."""

import bpy

from . import operators, ui

_classes = (
    *operators.CLASSES,
    *ui.CLASSES,
)


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)
    operators.register_menus()
    ui.register_properties()


def unregister():
    ui.unregister_properties()
    operators.unregister_menus()
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
