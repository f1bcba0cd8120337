# SPDX-License-Identifier: GPL-3.0-or-later
"""Keep the bump material and the displaced twins in step with an object's height settings.

The settings on the source object (``Object.analytic_bump``) are the one source of truth: the
material's AB Height node and every twin's AB Displace modifier are views of them.  Changing a
setting (sidebar, Python, an operator) re-pushes the values; changing the pattern swaps the
generated groups (reused when they already exist).
"""

from __future__ import annotations

import contextlib

import bpy

from ..core import height as core_height
from ..nodes.displace_group import displace_group
from ..nodes.height_group import set_inputs
from . import material as bump_material
from . import properties

MODIFIER_NAME = "AB Displace"
_suspended = 0


@contextlib.contextmanager
def suspended():
    """Change several settings at once without re-syncing after each one."""
    global _suspended
    _suspended += 1
    try:
        yield
    finally:
        _suspended -= 1


def settings_of(ob):
    return ob.analytic_bump


def validated(hs: core_height.HeightSettings) -> core_height.HeightSettings:
    """``hs`` if it is usable (values and pattern/expression), else ValueError with a message
    (a bad expression's ExpressionError is one)."""
    hs.validate()
    hs.pattern_obj()
    return hs


def height_settings(ob) -> core_height.HeightSettings:
    """The object's settings as a validated core HeightSettings (ValueError with a message)."""
    return validated(properties.to_height_settings(settings_of(ob)))


def twins_of(ob):
    return [t for t in bpy.data.objects if t.analytic_bump.source == ob and t != ob]


def sync(ob) -> str:
    """Push ``ob``'s settings into its material and twins.  Returns '' or the error message
    (also stored in the settings' ``error``); on error nothing is changed."""
    s = settings_of(ob)
    try:
        hs = height_settings(ob)
        hg = core_height.height_graph(hs.pattern_obj())
    except ValueError as exc:
        message = str(exc)
        if s.error != message:
            s.error = message
        return message
    values = hs.socket_values()  # exactly the sockets a user sets: not UV / Pole Axis (the mesh's)
    for mat in {m for m in (s.material, s.bump_node_material) if m is not None}:
        bump_material.build(mat, hg, mat.get(bump_material.METHOD_KEY, bump_material.ANALYTIC))
        node = bump_material.height_node(mat)
        set_inputs(node, values)
    for twin in twins_of(ob):
        mod = twin.modifiers.get(MODIFIER_NAME)
        if mod is None or mod.type != "NODES":
            continue
        group = displace_group(hg)
        if mod.node_group != group:
            mod.node_group = group
        set_inputs(mod, values)
    if s.error:
        s.error = ""
    return ""


def on_setting_changed(self, context):
    """RNA update callback of every height setting."""
    if _suspended:
        return
    ob = self.id_data
    if isinstance(ob, bpy.types.Object):
        sync(ob)
