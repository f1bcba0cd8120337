# SPDX-License-Identifier: GPL-3.0-or-later
"""The one place where Blender classes, properties and menu entries are registered."""

import bpy

from . import operators, ui
from .ui import group_builds, preferences
from .ui import jobs
from .bump import animation, settings
from .bump import session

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
    animation.register_handlers()
    session.register()
    jobs.register()
    group_builds.register()
    preferences.apply_saved()
    bpy.types.WindowManager.analytic_bump_compare = bpy.props.StringProperty(
        name="Last Comparison", description="The last comparison's metrics, shown in the sidebar",
        options={"SKIP_SAVE"})


def unregister():
    del bpy.types.WindowManager.analytic_bump_compare
    group_builds.unregister()
    animation.unregister_handlers()
    session.unregister()
    jobs.unregister()
    operators.unregister_menus()
    settings.unregister_properties()
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
