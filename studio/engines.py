"""Render-engine settings that differ between Blender versions."""

import bpy


def eevee_id() -> str:
    """EEVEE's engine identifier: 'BLENDER_EEVEE_NEXT' in 4.2-4.5, 'BLENDER_EEVEE' from 5.0."""
    return "BLENDER_EEVEE_NEXT" if bpy.app.version < (5, 0, 0) else "BLENDER_EEVEE"


def use_cycles_cpu(scene, samples: int = 16, seed: int = 0) -> None:
    """Cycles on the CPU, deterministic (fixed seed, no denoiser, no adaptive sampling)."""
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device = "CPU"
    cycles.samples = samples
    cycles.preview_samples = samples
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.seed = seed
    scene.render.use_persistent_data = False


def use_eevee(scene, samples: int = 16) -> None:
    scene.render.engine = eevee_id()
    scene.eevee.taa_render_samples = samples


def use_standard_view(scene) -> None:
    """Standard view transform: a neutral mapping, so images compare like for like."""
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0


# -- Cycles' shadow-terminator corrections, per object and per material --

# The object's offsets: on the Object itself in 4.5+ (geometry, shading, normal), on
# ``Object.cycles`` in 4.2 (geometry, and 'shadow_terminator_offset' for the shading one).
_TERMINATOR_ON_OBJECT = ("shadow_terminator_geometry_offset", "shadow_terminator_shading_offset",
                         "shadow_terminator_normal_offset")
_TERMINATOR_ON_CYCLES = ("shadow_terminator_geometry_offset", "shadow_terminator_offset")


def shadow_terminator_offsets(ob) -> list[tuple[object, str]]:
    """(owner, property name) of every shadow-terminator offset of ``ob``.  No silent no-op:
    the version's own properties are named, so a renamed one raises AttributeError when it is
    set (tests/blender/test_compare.py reads them all back on every version)."""
    if "shadow_terminator_geometry_offset" in ob.bl_rna.properties:  # 4.5+
        out = [(ob, name) for name in _TERMINATOR_ON_OBJECT]
        # Cycles still registers its older per-object copies there: set those too
        cycles = getattr(ob, "cycles", None)
        if cycles is not None:
            out += [(cycles, name) for name in _TERMINATOR_ON_CYCLES if name in cycles.bl_rna.properties]
        return out
    return [(ob.cycles, name) for name in _TERMINATOR_ON_CYCLES]  # 4.2


def disable_terminator_corrections(ob, mat=None) -> None:
    """Shadow-terminator offsets of ``ob`` to 0 and, for ``mat``, Cycles' bump-map correction
    off (``Material.cycles.use_bump_map_correction``, in every supported version)."""
    for owner, name in shadow_terminator_offsets(ob):
        setattr(owner, name, 0.0)
    if mat is not None:
        mat.cycles.use_bump_map_correction = False


# -- animation data across versions (slotted actions from 4.4, legacy ``Action.fcurves`` before) --

def fcurves_of(id_data):
    """The F-curve collection (with ``.remove``) animating ``id_data``, or None when it has no
    action.  4.4+: the channelbag of the ID's action slot; 4.2-4.3: ``action.fcurves``."""
    anim = getattr(id_data, "animation_data", None)
    action = anim.action if anim is not None else None
    if action is None:
        return None
    slot = getattr(anim, "action_slot", None)
    if slot is not None:
        from bpy_extras import anim_utils

        bag = anim_utils.action_get_channelbag_for_slot(action, slot)
        return bag.fcurves if bag is not None else None
    return action.fcurves


def find_fcurve(id_data, data_path: str, index: int):
    fcurves = fcurves_of(id_data)
    if fcurves is None:
        return None, None
    for fc in fcurves:
        if fc.data_path == data_path and fc.array_index == index:
            return fcurves, fc
    return fcurves, None
