# SPDX-License-Identifier: GPL-3.0-or-later
"""Animated and driven settings reach the node inputs: drivers, and a bake for portable files.

RNA update callbacks do not run when animation changes a value, so pushing values (``sync``)
cannot follow a keyframed Amplitude.  Instead every managed input (the AB Height node of each
material, the AB Displace modifier of each twin) carries a **driver** that reads the source
object's setting (``analytic_bump.amplitude`` ...): Blender evaluates it per frame in the
viewport, in ``render.render(animation=True)`` and on a farm.

Those driver paths resolve only while the add-on is registered (from Blender 5.0 bpy.props live
apart from ID properties, so no ``["analytic_bump"]`` fallback path exists).  So that a saved
.blend renders its animation **without the add-on**, saving bakes: for every animated setting the
node inputs get keyframes, one per frame of the scene's range, computed in float64 by
``core.height`` (offset reduced, L composed), and the drivers are saved muted (an unresolvable,
unmuted driver would write 0).  With the add-on, loading unmutes them and they override the
baked keys (drivers are evaluated after the action).  Drivers of the settings themselves are
followed live, but baked only as keyframed values: a driven setting saved for a file without
the add-on keeps its value at save time (said in the README).
"""

from __future__ import annotations

import bpy
from bpy.app.handlers import persistent

from ..core import mapping as core_mapping
from ..nodes.height_group import modifier_input_target
from ..studio import engines
from . import material as bump_material
from . import properties, twin_record

MODIFIER_NAME = "AB Displace"  # = sync.MODIFIER_NAME (not imported: sync imports this module)
SETTINGS = "analytic_bump"
# offset reduced into [0, b − a), as core.height.reduce_offset, in the driver language
_OFFSET_EXPRESSION = "t - (b - a) * floor(t / (b - a))"
_LINEAR = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["LINEAR"].value  # foreach_set wants ints


def component_sources(s) -> dict:
    """{(socket name, component index): (expression or None, {variable: settings path})} for
    every socket value the settings drive (what ``HeightSettings.socket_values`` gives)."""
    src = {}
    for i, (sock, comp) in enumerate((("Pattern Matrix Row 1", 0), ("Pattern Matrix Row 1", 1),
                                      ("Pattern Matrix Row 2", 0), ("Pattern Matrix Row 2", 1))):
        if s.use_raw_matrix:
            src[(sock, comp)] = (None, {"m": f"matrix[{i}]"})
        else:
            src[(sock, comp)] = (core_mapping.MATRIX_EXPRESSIONS[i],
                                 dict(zip(core_mapping.MATRIX_VARIABLES,
                                          ("scale[0]", "scale[1]", "rotation", "shear"))))
    for c in (0, 1):
        src[("Pattern Offset", c)] = (_OFFSET_EXPRESSION, {"t": f"offset[{c}]", "a": f"period_min[{c}]",
                                                           "b": f"period_max[{c}]"})
        src[("Period Min", c)] = (None, {"a": f"period_min[{c}]"})
        src[("Period Max", c)] = (None, {"b": f"period_max[{c}]"})
    src[("Amplitude", -1)] = (None, {"amplitude": "amplitude"})
    src[("Pole Fade", -1)] = (None, {"fade": "pole_fade"})
    if s.pattern != properties.EXPRESSION:  # an expression's parameters live in a string
        for prop, pid, param in properties.pattern_param_properties():
            if pid == s.pattern:
                src[(param.label, -1)] = (None, {"p": prop})
    return src


def managed_materials(source, twins) -> set:
    """The source's bump materials and every material of its twins (the analytic twin's
    shading material included)."""
    s = source.analytic_bump
    mats = {m for m in (s.material, s.bump_node_material) if m is not None}
    for twin in twins:  # the slots' materials: an object-linked one (after Alt+D) over the mesh's
        mats.update(m for m in (twin.analytic_bump.material, *(slot.material for slot in twin.material_slots))
                    if m is not None)
    return mats


def targets(source, twins):
    """(struct, data path, index, spec) of every driven input of ``source``'s materials and
    ``twins`` (their AB Displace modifier and any material of theirs with an AB Height node)."""
    sources = component_sources(source.analytic_bump)
    for mat in managed_materials(source, twins):
        node = bump_material.height_node(mat)
        if node is None:
            continue
        for (name, comp), spec in sources.items():
            sock = node.inputs.get(name)
            if sock is not None and hasattr(sock, "default_value"):
                yield sock, "default_value", comp, spec
    for twin in twins:
        mod = twin.modifiers.get(MODIFIER_NAME)
        if mod is None or mod.type != "NODES" or mod.node_group is None:
            continue
        for (name, comp), spec in sources.items():
            target = modifier_input_target(mod, name)
            if target is not None:
                yield target[0], target[1], comp, spec


def _clear_drivers(source, twins) -> None:
    """Remove every driver on a managed node or modifier (their paths hold socket indices,
    which change with the pattern)."""
    owners = []
    for mat in managed_materials(source, twins):
        node = bump_material.height_node(mat)
        if node is not None:
            owners.append((mat.node_tree, node.path_from_id()))
    owners += [(twin, f'modifiers["{MODIFIER_NAME}"]') for twin in twins]
    for id_data, prefix in owners:
        drivers = _drivers_of(id_data)
        if drivers is None:
            continue
        for fc in [fc for fc in drivers if fc.data_path.startswith(prefix)]:
            drivers.remove(fc)


def ensure_drivers(source, twins) -> int:
    """(Re)make the drivers of every managed input; returns how many."""
    _clear_drivers(source, twins)
    count = 0
    for struct, path, comp, (expression, variables) in targets(source, twins):
        index = comp if comp >= 0 else -1
        fc = struct.driver_add(path, index)
        driver = fc.driver
        driver.type = "SCRIPTED" if expression else "AVERAGE"
        while driver.variables:
            driver.variables.remove(driver.variables[0])
        for name, setting in variables.items():
            var = driver.variables.new()
            var.name = name
            var.type = "SINGLE_PROP"
            var.targets[0].id_type = "OBJECT"
            var.targets[0].id = source
            var.targets[0].data_path = f"{SETTINGS}.{setting}"
        if expression:
            driver.expression = expression
        fc.mute = False
        count += 1
    return count


# -- the bake for files opened without the add-on ----------------------------------------------

def animated_settings(ob) -> set:
    """Names of ``ob``'s settings that have F-curves (keyframes)."""
    fcurves = engines.fcurves_of(ob)
    prefix = SETTINGS + "."
    if fcurves is None:
        return set()
    return {fc.data_path[len(prefix):] for fc in fcurves if fc.data_path.startswith(prefix)}


def _sampled_values(ob, frames) -> list[dict]:
    """Socket values per frame, from the settings' F-curves evaluated at each frame."""
    s = ob.analytic_bump
    fcurves = [fc for fc in (engines.fcurves_of(ob) or ()) if fc.data_path.startswith(SETTINGS + ".")]
    base = {name: getattr(s, name) for name in (*properties.VALUE_PROPERTY_NAMES, "scale", "rotation", "shear")}
    base = {k: (list(v) if hasattr(v, "__len__") and not isinstance(v, str) else v) for k, v in base.items()}
    out = []
    for f in frames:
        vals = {k: (list(v) if isinstance(v, list) else v) for k, v in base.items()}
        for fc in fcurves:
            name = fc.data_path[len(SETTINGS) + 1:]
            if name not in vals:
                continue
            value = fc.evaluate(f)
            if isinstance(vals[name], list):
                vals[name][fc.array_index] = value
            else:
                vals[name] = value
        if not s.use_raw_matrix:
            vals["matrix"] = list(core_mapping.compose(vals["scale"][0], vals["scale"][1], vals["rotation"],
                                                       vals["shear"]))
        hs = properties.to_height_settings(_Snapshot(s, vals))
        try:
            out.append(hs.socket_values())
        except ValueError:
            out.append(None)
    return out


class _Snapshot:
    """The settings with some values replaced (for ``properties.to_height_settings``)."""

    def __init__(self, settings, values):
        self._s, self._v = settings, values

    def __getattr__(self, name):
        return self._v[name] if name in self._v else getattr(self._s, name)


def _clear_baked(struct, path, comp):
    fcurves, fc = engines.find_fcurve(struct.id_data, _full_path(struct, path), max(comp, 0))
    if fc is not None:
        fcurves.remove(fc)


def bake(source, twins, scene) -> int:
    """Keyframes on the managed inputs for every animated setting of ``source``, one per frame
    of ``scene``'s range; returns the number of inputs keyed."""
    drivers = list(targets(source, twins))
    for struct, path, comp, _spec in drivers:
        _clear_baked(struct, path, comp)
    if not animated_settings(source):
        return 0
    frames = range(scene.frame_start, scene.frame_end + 1)
    samples = _sampled_values(source, frames)
    keyed = 0
    for struct, path, comp, _spec in drivers:
        name = _socket_name(struct, path)
        series = [None if v is None else _component(v[name], comp) for v in samples]
        finite = [x for x in series if x is not None]
        if not finite or max(finite) - min(finite) == 0.0:
            continue
        points = [(float(f), x) for f, x in zip(frames, series) if x is not None]
        _write_keys(struct, path, comp, points)
        keyed += 1
    return keyed


def _write_keys(struct, path, comp, points) -> None:
    """One linear key per (frame, value): the first through ``keyframe_insert`` (it makes the
    F-curve, in whatever action layout this Blender uses), the rest in one ``foreach_set``."""
    struct.keyframe_insert(path, index=comp if comp >= 0 else -1, frame=points[0][0])
    _fcurves, fc = engines.find_fcurve(struct.id_data, _full_path(struct, path), max(comp, 0))
    if fc is None:
        raise RuntimeError(f"no F-curve for {_full_path(struct, path)} after keying it")
    kp = fc.keyframe_points
    while len(kp) > 1:  # a stale key at another frame
        kp.remove(kp[-1])
    kp.add(len(points) - 1)
    kp.foreach_set("co", [c for point in points for c in point])
    kp.foreach_set("interpolation", [_LINEAR] * len(points))
    fc.update()


def _component(value, comp):
    return float(value[comp]) if comp >= 0 else float(value)


def _socket_name(struct, path):
    if isinstance(struct, bpy.types.NodeSocket):
        return struct.name
    mod = struct if isinstance(struct, bpy.types.Modifier) else None
    if mod is not None:  # 4.x: '["Socket_7"]'
        identifier = path[2:-2]
    else:  # 5.2: modifier.properties.inputs.<identifier>
        identifier = struct.path_from_id().rsplit(".", 1)[-1]
        mod = struct.id_data.modifiers[MODIFIER_NAME]
    return next(i.name for i in mod.node_group.interface.items_tree
                if i.item_type == "SOCKET" and getattr(i, "identifier", None) == identifier)


def _set_muted(muted: bool) -> None:
    for ob, twins in _sources_and_twins().items():
        for struct, path, comp, _spec in targets(ob, twins):
            fcurves = _drivers_of(struct.id_data)
            if fcurves is None:
                continue
            fc = fcurves.find(_full_path(struct, path), index=max(comp, 0))
            if fc is not None:
                fc.mute = muted


def _drivers_of(id_data):
    anim = getattr(id_data, "animation_data", None)
    return anim.drivers if anim is not None else None


def _full_path(struct, path):
    if path.startswith("["):
        return struct.path_from_id() + path
    return struct.path_from_id(path)


def _sources_and_twins() -> dict:
    """{source object: [its twins]} for every object whose settings drive something (one pass
    over the objects: this runs on every save)."""
    twins: dict = {}
    for ob in bpy.data.objects:
        src = ob.analytic_bump.source
        if src is not None and src != ob:
            twins.setdefault(src, []).append(ob)
    out = {}
    for ob in bpy.data.objects:
        s = ob.analytic_bump
        if twin_record.is_tagged(ob):  # a twin, its teapot deleted or not: its settings drive nothing
            continue
        if s.source is None and (s.material is not None or s.bump_node_material is not None or ob in twins):
            out[ob] = twins.get(ob, [])
    return out


@persistent
def on_save_pre(*_args):
    scene = bpy.context.scene or (bpy.data.scenes[0] if bpy.data.scenes else None)
    for ob, twins in _sources_and_twins().items():
        try:
            if scene is not None:
                bake(ob, twins, scene)
        except (ValueError, RuntimeError, TypeError) as exc:  # never stop a save; say why
            print(f"Analytic Bump: {ob.name}'s animation not baked for files without the add-on: {exc}")
    _set_muted(True)


@persistent
def on_save_post(*_args):
    _set_muted(False)


@persistent
def on_load_post(*_args):
    _set_muted(False)
    mute_orphaned_drivers()  # a file saved with a twin whose teapot was deleted
    _object_count[0] = len(bpy.data.objects)


# -- a twin whose teapot was deleted --------------------------------------------------------------

def mute_orphaned_drivers() -> int:
    """Mute the drivers this add-on made whose source object is gone (a teapot deleted while its
    twin or a material of its stays): unresolvable, they would write 0 into the inputs they
    drive (a twin flattened, its material's pattern gone) and report an error on every frame.
    Muted, they leave the inputs at the values they had, so the twin stays as it was.  (Muted,
    not removed: removing F-curves from a depsgraph handler crashes Blender 4.2.)  Returns how
    many it muted."""
    muted = 0
    owners = [ob for ob in bpy.data.objects] + [m.node_tree for m in bpy.data.materials if m.node_tree is not None]
    for id_data in owners:
        for fc in _drivers_of(id_data) or ():
            if not fc.mute and _lost_source(fc.driver):
                fc.mute = True
                muted += 1
    return muted


def _lost_source(driver) -> bool:
    """A driver of ours (its variables read ``analytic_bump.*``) with a variable whose object is gone."""
    ours = [v for v in driver.variables if v.type == "SINGLE_PROP" and v.targets[0].data_path.startswith(SETTINGS + ".")]
    return bool(ours) and any(v.targets[0].id is None for v in ours)


_object_count = [-1]  # objects at the last depsgraph update: a deletion makes it drop


def reset_state() -> None:
    """Forget what was counted in the file before (a file load, the add-on disabled)."""
    _object_count[0] = -1


@persistent
def on_update_pre(*_args):
    """Before an update or a frame change evaluates the drivers (after it, one would have
    written its 0)."""
    count = len(bpy.data.objects)
    if count < _object_count[0]:
        mute_orphaned_drivers()
    _object_count[0] = count


HANDLERS = (("save_pre", on_save_pre), ("save_post", on_save_post), ("load_post", on_load_post),
            ("depsgraph_update_pre", on_update_pre), ("frame_change_pre", on_update_pre))


def register_handlers():
    for name, fn in HANDLERS:
        getattr(bpy.app.handlers, name).append(fn)


def unregister_handlers():
    for name, fn in HANDLERS:
        handlers = getattr(bpy.app.handlers, name)
        if fn in handlers:
            handlers.remove(fn)
