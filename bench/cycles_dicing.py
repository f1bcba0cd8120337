"""Cycles' adaptive subdivision (dicing at render time), across Blender versions: the one place
where the API difference lives.

Cycles dices a mesh itself when a Subdivision Surface modifier is the *last* in the stack with
adaptive subdivision on (a modifier after it silently turns adaptive off); the material's
Displacement output then moves the diced vertices.
* 4.2-4.5: an experimental feature.  ``scene.cycles.feature_set = 'EXPERIMENTAL'``,
  ``object.cycles.use_adaptive_subdivision``, and the dicing rate in pixels is the scene's
  ``cycles.dicing_rate`` (times the object's ``cycles.dicing_rate``, left at 1).
* 5.0 on: no feature set; the modifier's own ``use_adaptive_subdivision``, ``adaptive_space``
  ('PIXEL') and ``adaptive_pixel_size``.
Baking turns adaptive subdivision off (Cycles' own rule), so it is tested by rendering.
What Cycles dices is the height through a Displacement node (``displacement_material``).
"""

import bpy
import harness

MODIFIER_NAME = "AB Adaptive Subdivision"
MODIFIER_ON_MODIFIER = (5, 0, 0)  # first Blender with adaptive subdivision on the modifier


def adaptive_on_modifier() -> bool:
    return bpy.app.version >= MODIFIER_ON_MODIFIER


def use_adaptive_subdivision(scene, ob, pixel_size: float = 1.0, subdivision_type: str = "SIMPLE"):
    """Make Cycles dice ``ob`` at render time to about ``pixel_size`` pixels per micro-polygon
    edge: a Subdivision Surface modifier (``subdivision_type``: 'SIMPLE' keeps the base shape,
    'CATMULL_CLARK' dices the smoothed limit surface) last in ``ob``'s stack, adaptive.  Returns
    the modifier.  On 4.2-4.5 this also switches the scene to the experimental feature set and
    sets the scene's dicing rate (one rate for the scene there: the last call wins)."""
    if not pixel_size > 0:
        raise ValueError(f"the dicing rate must be a positive number of pixels, got {pixel_size!r}")
    mod = ob.modifiers.get(MODIFIER_NAME)
    if mod is None or mod.type != "SUBSURF":
        mod = ob.modifiers.new(MODIFIER_NAME, "SUBSURF")
    mod.subdivision_type = subdivision_type
    mod.levels = 0  # the viewport shows the base mesh; Cycles dices for the render
    mod.render_levels = 0
    last = len(ob.modifiers) - 1
    index = list(ob.modifiers).index(mod)
    if index != last:
        ob.modifiers.move(index, last)
    if adaptive_on_modifier():
        mod.use_adaptive_subdivision = True
        mod.adaptive_space = "PIXEL"
        mod.adaptive_pixel_size = pixel_size
    else:
        scene.cycles.feature_set = "EXPERIMENTAL"
        ob.cycles.use_adaptive_subdivision = True
        ob.cycles.dicing_rate = 1.0
        scene.cycles.dicing_rate = pixel_size
    return mod


def is_adaptive(ob) -> bool:
    """True when Cycles will dice ``ob`` adaptively (the modifier is last and switched on)."""
    mod = ob.modifiers.get(MODIFIER_NAME)
    if mod is None or not len(ob.modifiers) or ob.modifiers[-1] != mod:
        return False
    if adaptive_on_modifier():
        return bool(mod.use_adaptive_subdivision)
    scene_ok = all(s.cycles.feature_set == "EXPERIMENTAL" for s in ob.users_scene)
    return bool(ob.cycles.use_adaptive_subdivision) and scene_ok


# Cycles' "Displacement and Bump" on adaptively diced geometry bump-maps on the undisplaced
# normal from 5.0 on (Blender's fix #144727); before, the bump adds the displacement's slope a
# second time over the diced surface's own.
DISPLACEMENT_AND_BUMP_ADAPTIVE = (5, 0, 0)
DISPLACEMENT_AND_BUMP_BEFORE_5 = ("Blender before 5.0: Displacement and Bump with adaptive subdivision "
                                  "double-counts the displacement (bumps over the diced surface's own slope; "
                                  "fixed in 5.0, #144727)")


def displacement_and_bump_adaptive() -> bool:
    """Whether Cycles' Displacement and Bump is right on adaptively diced geometry here."""
    return bpy.app.version >= DISPLACEMENT_AND_BUMP_ADAPTIVE


DISPLACEMENT_NODE = "Bench Displacement"


def displacement_material(addon, ob, name: str, displacement_method: str = "DISPLACEMENT"):
    """A new material of ``ob`` (its bump settings, first slot) shading Cycles' own displacement
    of the same height: the add-on's HEIGHT_ONLY material (the height group, the BSDF with the
    surface's own normal) and a Displacement node (object space, midlevel 0, scale 1: h in
    object units) into the output's Displacement.  The add-on keeps the height in sync and leaves
    the node alone (it is not one of its own).  ValueError with the add-on's message if the
    settings cannot be synced."""
    material = harness.module(addon, "bump.material")
    mat = material.new_material(name, material.HEIGHT_ONLY)
    ob.analytic_bump.material = mat
    ob.data.materials[0] = mat
    error = harness.module(addon, "bump.sync").sync(ob)
    if error:
        raise ValueError(error)
    tree = mat.node_tree
    node = tree.nodes.new("ShaderNodeDisplacement")
    node.name, node.label, node.location = DISPLACEMENT_NODE, "Displacement", (300, -350)
    node.space = "OBJECT"
    node.inputs["Midlevel"].default_value = 0.0
    node.inputs["Scale"].default_value = 1.0
    height = material.height_node(mat)
    tree.links.new(height.outputs[harness.module(addon, "nodes.height_group").HEIGHT], node.inputs["Height"])
    output = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial" and n.is_active_output)
    tree.links.new(node.outputs["Displacement"], output.inputs["Displacement"])
    mat.displacement_method = displacement_method
    return mat
