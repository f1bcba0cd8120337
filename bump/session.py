# SPDX-License-Identifier: GPL-3.0-or-later
"""State that belongs to the open file: module-level caches and counters keyed by object or
mesh, forgotten when another file loads (a persistent ``load_post`` handler, registered once)
and when the add-on is disabled.  A file's objects reuse the names of the last file's, so a
stale entry would be taken for theirs."""

from __future__ import annotations

import bpy
from bpy.app.handlers import persistent

from ..core import adaptive_topology
from ..mesh import checksum, memory
from . import animation, applied_scale, sync, twin_record
from . import material as bump_material
from . import twin as bump_twin


def reset() -> None:
    """Forget every module's file state (the adaptive piece cache too: up to its byte limit)."""
    sync.reset_state()
    animation.reset_state()
    checksum.clear_cache()
    applied_scale.clear_cache()
    adaptive_topology.clear_caches()


@persistent
def on_load_post(*_args) -> None:
    reset()
    bump_twin.tag_untagged_twins()  # a file saved before twins were tagged
    bump_material.upgrade_legacy_control_points()  # a file saved before they were packed


@persistent
def on_depsgraph_update_post(_scene, depsgraph) -> None:
    """After Apply Scale (or any change of a teapot's vertices): ``applied_scale.follow``, so the
    bump's tangents are right before the next render (only teapots that are shaded or have
    twins); after an AB Displace modifier was added to a twin by hand: the teapot's settings
    into it (``sync.displace_modifier``).  Only objects whose geometry changed."""
    for update in depsgraph.updates:
        ob = update.id.original if isinstance(update.id, bpy.types.Object) else None
        if ob is None or not update.is_updated_geometry or ob.type != "MESH":
            continue
        if twin_record.is_twin(ob):
            source = ob.analytic_bump.source
            if source is not None and sync.hand_added_displace(ob):
                sync.sync(source)  # the teapot's settings into it, at once
        elif ob.analytic_bump.material is not None or sync.twins_of(ob):
            applied_scale.follow(ob)


_HANDLERS = (("load_post", on_load_post), ("depsgraph_update_post", on_depsgraph_update_post))


def register() -> None:
    for name, fn in _HANDLERS:
        handlers = getattr(bpy.app.handlers, name)
        if fn not in handlers:
            handlers.insert(0, fn)  # load_post: before the handlers that count objects


def unregister() -> None:
    for name, fn in _HANDLERS:
        handlers = getattr(bpy.app.handlers, name)
        if fn in handlers:
            handlers.remove(fn)
    reset()
    memory.set_budget(None)  # the Preferences' budget goes with the add-on (register applies it again)
