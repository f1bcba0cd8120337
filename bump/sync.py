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
from ..mesh.build import upgrade_control_points
from ..nodes import groups as node_groups
from ..nodes.displace_group import displace_group, is_displace_group
from ..nodes.height_group import set_inputs
from . import animation, applied_scale
from . import bump_inputs
from . import mapping as bump_mapping
from . import material as bump_material
from . import properties, twin_record

MODIFIER_NAME = "AB Displace"
# Custom property of a managed material: the object whose settings hold it (``_own``).
OWNER_KEY = "analytic_bump_owner"
# The settings' material pointers ``_own`` looks after: a source's (its bump material, and the
# Bump-node one of a comparison) and a twin's (its analytic material, under "material" too).
MATERIAL_POINTERS = ("material", "bump_node_material")
_suspended = 0
# {object name: the structural settings of its last successful sync}: what a cancelled group
# build goes back to
last_structure: dict = {}
# The handler ``set_long_work`` installs (the UI's, ui.group_builds): long_work(ob) -> True when
# it took a structural change's sync over as a modal job; None: sync here and now.
_long_work = None


@contextlib.contextmanager
def suspended():
    """Change several settings at once without re-syncing after each one."""
    global _suspended
    _suspended += 1
    try:
        yield
    finally:
        _suspended = max(0, _suspended - 1)  # a file loaded inside the block reset it to 0


def set_long_work(handler) -> None:
    """Let ``handler(ob) -> bool`` take a structural change's sync over (True: it did, as a
    modal job with groups to build first); None removes it (the add-on disabled)."""
    global _long_work
    _long_work = handler


def reset_state() -> None:
    """Forget what the module knows of the objects of the file before (keyed by their names,
    which the next file reuses): on a file load and when the add-on is disabled."""
    global _suspended
    _suspended = 0
    last_structure.clear()
    _fade_variant.clear()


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


is_twin = twin_record.is_twin


def twin_message(twin) -> str:
    """What a change of a twin's own settings gets: they are not its (it follows its teapot's)."""
    source = twin.analytic_bump.source
    if source is None:
        return f"{twin.name!r} is the twin of a deleted teapot: it has no settings to change"
    return f"{twin.name!r} is a displaced twin: it follows {source.name!r}'s settings (set them there)"


def displace_modifier(twin):
    """The twin's AB Displace modifier: the one of that name, else a Geometry Nodes modifier the
    user added by hand with a generated AB Displace group, which then takes the name (and so the
    teapot's settings)."""
    mod = twin.modifiers.get(MODIFIER_NAME)
    if mod is not None:
        return mod if mod.type == "NODES" else None
    for mod in twin.modifiers:
        if mod.type == "NODES" and is_displace_group(mod.node_group):
            mod.name = MODIFIER_NAME
            return mod
    return None


def hand_added_displace(twin) -> bool:
    """Whether ``twin`` has a Geometry Nodes modifier with a generated AB Displace group that is
    not its AB Displace modifier yet (added by hand): ``displace_modifier`` takes it on the next sync."""
    return twin.modifiers.get(MODIFIER_NAME) is None and any(
        mod.type == "NODES" and is_displace_group(mod.node_group) for mod in twin.modifiers)


def stray_displace(ob) -> str:
    """'' or a note for an object that is not a twin but has an AB Displace group on a modifier
    (Copy Modifiers from a twin, or added by hand): it displaces by the group's own values."""
    if ob is None or ob.type != "MESH" or is_twin(ob):
        return ""
    for mod in ob.modifiers:
        if mod.type == "NODES" and is_displace_group(mod.node_group):
            return (f"Modifier {mod.name!r} displaces by its group's own values, not these settings "
                    "(remove it: Add Displaced Twin makes a twin that follows them)")
    return ""


_fade_variant: dict = {}  # {object name: whether its groups have the pole-fade stage}


def _fade_in_graph(ob, hs) -> bool:
    """Whether ``ob``'s height groups need the pole-fade stage: the fade is on, or animated or
    driven (then its value changes without a sync, so the stage must already be there)."""
    if core_height.uses_fade(hs.pole_fade):
        return True
    if "pole_fade" in animation.animated_settings(ob):
        return True
    anim = ob.animation_data
    return anim is not None and any(d.data_path.endswith("pole_fade") for d in anim.drivers)


def height_graph_of(ob, hs: core_height.HeightSettings) -> core_height.HeightGraph:
    """The height graph ``ob``'s groups are built from: its pattern, with the pole-fade stage
    only where ``_fade_in_graph`` (a fade of 0 needs no fade nodes: a smaller, faster group)."""
    return core_height.height_graph(hs.pattern_obj(), fade=_fade_in_graph(ob, hs))


def _own(ob, attr: str = "material") -> bool:
    """Make the material ``ob.analytic_bump.<attr>`` ob's own.  Duplicating an object (Shift+D,
    Alt+D) shares its materials, while the settings that build them are per object: without
    this, editing the copy would rebuild the original's material too.  The material's recorded
    owner keeps it; any other object still holding it gets a copy (in its material slots too,
    linked to the object where the mesh is shared).  A material with no owner, or whose owner
    let go of it, is claimed.  True when it made a copy."""
    s = settings_of(ob)
    mat = getattr(s, attr)
    if mat is None:
        return False
    owner = mat.get(OWNER_KEY)
    if owner == ob:
        return False
    if not isinstance(owner, bpy.types.Object) or getattr(owner.analytic_bump, attr) != mat:
        mat[OWNER_KEY] = ob
        return False
    own = mat.copy()
    own[OWNER_KEY] = ob
    setattr(s, attr, own)
    for slot in ob.material_slots:
        if slot.material == mat:
            if slot.link == "DATA" and ob.data.users > 1:
                slot.link = "OBJECT"  # the mesh is shared (Alt+D): the copy on this object only
            slot.material = own
    return True


def _own_all(ob, twins) -> bool:
    """``_own`` for ``ob``'s materials and its twins' analytic materials; True if any was copied."""
    copied = [_own(ob, attr) for attr in MATERIAL_POINTERS]
    copied += [_own(twin) for twin in twins]
    return any(copied)


def _failed(s, message: str) -> str:
    """Record why the last change was not applied (only when it changed) and return it."""
    if s.error != message:
        s.error = message
    return message


def sync(ob) -> str:
    """Push ``ob``'s settings into its material and twins.  Returns '' or the error message
    (also stored in the settings' ``error``); on error nothing is changed."""
    s = settings_of(ob)
    if is_twin(ob):  # a script set a twin's own (hidden) settings: its teapot's are the ones
        source = s.source
        if source is not None and source != ob:
            sync(source)
        return _failed(s, twin_message(ob))
    try:
        hs = height_settings(ob)
        hg = height_graph_of(ob, hs)
    except ValueError as exc:
        return _failed(s, str(exc))
    applied_scale.follow(ob)  # an applied scale: the tangents along (an unequal one: the operators say so)
    values = hs.socket_values()  # exactly the sockets a user sets: not UV / Pole Axis (the mesh's)
    twins = twins_of(ob)
    for mesh in {o.data for o in [ob] + twins if o.type == "MESH" and o.data.library is None}:
        upgrade_control_points(mesh)  # appended from a file saved before they were packed
    _own_all(ob, twins)
    with node_groups.batch():  # every material and twin asks for the same few groups
        _sync_groups(ob, s, hg, values, twins)
    animation.ensure_drivers(ob, twins)
    _fade_variant[ob.name_full] = hg.fade
    last_structure[ob.name_full] = {n: getattr(s, n) for n in properties.STRUCTURE_PROPERTY_NAMES}
    if s.error:
        s.error = ""
    return ""


def _sync_groups(ob, s, hg, values, twins) -> None:
    """``sync``'s node work: the materials' and twins' groups and inputs."""
    for mat in {m for m in (s.material, s.bump_node_material) if m is not None}:
        bump_material.build(mat, hg, mat.get(bump_material.METHOD_KEY, bump_material.ANALYTIC),
                            frame=s.frame,
                            bump_model=s.bump_model if mat == s.material else None)
        node = bump_material.height_node(mat)
        set_inputs(node, values)
    bump_inputs.push(s)  # Strength, Distance, Invert: a new bump model swapped the AB Bump group
    for twin in twins:
        mod = displace_modifier(twin)
        if mod is None:
            continue
        group = displace_group(hg, keep=mod.node_group)  # the user's edit of it stays
        if mod.node_group != group:
            node_groups.keep_or_let_go(mod.node_group, group)
            mod.node_group = group
        set_inputs(mod, values)
        shading = twin.analytic_bump.material  # the analytic twin's material (bump.twin), or None
        if shading is not None:
            # the exact model on the patch's own frame: independent of the twin's resolution (a
            # prepared mesh's twin has no patches: its interpolated frame, bump.mesh_twin)
            frame = bump_material.twin_frame(twin.data)
            bump_material.build(shading, hg, bump_material.ANALYTIC, frame=frame, bump_model=bump_material.EXACT)
            set_inputs(bump_material.height_node(shading), values)


def _value_targets(ob, twins):
    """Every AB Height node and AB Displace modifier that shows ``ob``'s settings (``twins``: its
    twins)."""
    for mat in animation.managed_materials(ob, twins):
        node = bump_material.height_node(mat)
        if node is not None:
            yield node
    for twin in twins:
        mod = displace_modifier(twin)
        if mod is not None and mod.node_group is not None:
            yield mod


def push_values(ob) -> str:
    """The cheap edit path: push ``ob``'s socket values into the inputs that already show its
    pattern -- no group lookup, no fingerprint, no relinking (``sync`` does those when the
    pattern or the groups change).  Falls back to ``sync`` if an input is missing."""
    s = settings_of(ob)
    if is_twin(ob):
        return sync(ob)  # refused, the twin kept in step with its teapot
    try:
        hs = height_settings(ob)
        values = hs.socket_values()
    except ValueError as exc:
        return _failed(s, str(exc))
    if _fade_variant.get(ob.name_full) != _fade_in_graph(ob, hs):
        return sync(ob)  # the pole fade crossed 0: the other group variant
    twins = twins_of(ob)
    if _own_all(ob, twins):
        return sync(ob)  # a duplicate's first edit: its own materials, and drivers reading it
    try:
        for target in _value_targets(ob, twins):
            set_inputs(target, values)
    except KeyError:  # the inputs are not this pattern's (e.g. after an undo): rebuild
        return sync(ob)
    if s.error:
        s.error = ""
    return ""


def on_setting_changed(self, context):
    """RNA update callback of the structural settings (pattern, expression ...): full sync."""
    if _suspended:
        return
    ob = self.id_data
    if isinstance(ob, bpy.types.Object):
        if not is_twin(ob) and _long_work is not None and _long_work(ob):
            return
        sync(ob)


def on_value_changed(self, context):
    """RNA update callback of the value settings (amplitude, L, t, B, fade, parameters): keeps
    Scale/Rotation/Shear and L in step, pushes values only."""
    ob = self.id_data
    if not isinstance(ob, bpy.types.Object):
        return
    bump_mapping.follow_matrix(self)
    if _suspended:
        return
    push_values(ob)


def on_offset_changed(self, context):
    """RNA update callback of the offset t: wrapped into one period, then pushed (the wrap
    re-enters here once with t already inside; under ``suspended`` nothing is wrapped, so that
    t set before B is not wrapped against the old B)."""
    if not _suspended:
        bump_mapping.wrap_offset(self)
    on_value_changed(self, context)
