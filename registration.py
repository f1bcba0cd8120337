# SPDX-License-Identifier: GPL-3.0-or-later
"""The one place where Blender classes, properties and menu entries are registered."""

import bpy

from . import operators, ui
from .bump import settings

_classes = (
    *settings.CLASSES,
    *operators.CLASSES,
    *ui.CLASSES,
)


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)
    settings.register_properties()
    operators.register_menus()


def unregister():
    operators.unregister_menus()
    settings.unregister_properties()
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
