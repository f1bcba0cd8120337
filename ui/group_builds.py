# SPDX-License-Identifier: GPL-3.0-or-later
"""A pattern change whose node groups do not exist yet is built as a modal job (``jobs``):
one group per step, the stage in the status bar, Esc goes back to the previous pattern and
removes what the job made.  When the groups exist (the usual case) the change syncs at once."""

from __future__ import annotations

import bpy

from ..bump import sync
from ..nodes.groups import find_group
from ..nodes.height_group import TREE_TYPES, content_hash, group_name, height_group
from . import jobs


def missing_groups(ob) -> list:
    """[(stage label, build callable)] for the height groups ``ob``'s sync would have to build."""
    try:
        hs = sync.height_settings(ob)
    except ValueError:
        return []  # sync reports the message
    hg = sync.height_graph_of(ob, hs)  # the variant sync builds (pole fade on or off)
    s = ob.analytic_bump
    kinds = []
    if s.material is not None or s.bump_node_material is not None or sync.twins_of(ob):
        kinds.append("SHADER")
    if sync.twins_of(ob):
        kinds.append("GEOMETRY")
    out = []
    for kind in kinds:
        if find_group(TREE_TYPES[kind], content_hash(hg, kind)) is None:
            out.append((f"building {group_name(hg, kind)}", lambda kind=kind: height_group(hg, kind)))
    return out


def build_job(ob, needed) -> jobs.Job:
    name = ob.name_full
    before = {g.as_pointer() for g in bpy.data.node_groups}
    previous = dict(sync.last_structure.get(name, {}))

    def steps():
        for label, build in needed:
            yield label
            build()
        yield "updating the material and twins"
        target = bpy.data.objects.get(name)
        if target is not None:
            error = sync.sync(target)
            if error:
                raise ValueError(error)

    def cancel():
        for group in [g for g in bpy.data.node_groups if g.as_pointer() not in before]:
            bpy.data.node_groups.remove(group)
        target = bpy.data.objects.get(name)
        if target is not None and previous:
            with sync.suspended():
                for prop, value in previous.items():
                    setattr(target.analytic_bump, prop, value)

    return jobs.Job(title=f"Analytic Bump · {ob.analytic_bump.pattern.title()}", steps=steps(), cancel=cancel)


def long_work(ob) -> bool:
    """The handler of ``sync.set_long_work``: take the sync over as a modal job when groups must
    be built and a window can show it; False lets the caller sync at once."""
    if not jobs.interactive() or jobs.current() is not None:
        return False
    needed = missing_groups(ob)
    if not needed:
        return False
    return jobs.start(build_job(ob, needed))


def register():
    sync.set_long_work(long_work)


def unregister():
    sync.set_long_work(None)
