# SPDX-License-Identifier: GPL-3.0-or-later
"""State that belongs to the open file: module-level caches and counters keyed by object or
mesh, forgotten when another file loads (a persistent ``load_post`` handler, registered once)
and when the add-on is disabled.  A file's objects reuse the names of the last file's, so a
stale entry would be taken for theirs."""

from __future__ import annotations

import bpy
from bpy.app.handlers import persistent

from ..core import adaptive_topology
from ..mesh import checksum
from . import animation, sync
from . import twin as bump_twin


def reset() -> None:
    """Forget every module's file state (the adaptive piece cache too: up to its byte limit)."""
    sync.reset_state()
    animation.reset_state()
    checksum.clear_cache()
    adaptive_topology.clear_caches()


@persistent
def on_load_post(*_args) -> None:
    reset()
    bump_twin.tag_untagged_twins()  # a file saved before twins were tagged


def register() -> None:
    if on_load_post not in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.insert(0, on_load_post)  # before the handlers that count objects


def unregister() -> None:
    if on_load_post in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(on_load_post)
    reset()
