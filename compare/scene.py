# SPDX-License-Identifier: GPL-3.0-or-later
"""The comparison scene: teapots side by side, labelled, under one camera and light -- the
analytic bump (first-order and exact models), true displacement (the twin, shaded by its mesh
and analytically), and Blender's Bump node fed by the same height."""

from __future__ import annotations

import bpy
from mathutils import Vector

from ..bump import material as bump_material
from ..bump import mesh_twin
from ..bump import properties, sync
from ..bump import twin as bump_twin
from ..bump import twin_plan
from ..mesh import build as mesh_build
from ..studio import engines, stage
from . import methods as method_table

# Every method the comparison knows (compare.methods, the one table), in the pictures' left-to-right
# order; ``build`` makes the teapot of each through BUILDERS.  The camera-adaptive twin is planned
# for the comparison's own camera (plan_adaptive).
METHODS = method_table.ids(method_table.COMPARE)
ALL_METHODS = METHODS
# On a prepared mesh of the user's (``build(template=...)``): all but the adaptive twin, which
# plans Bézier patches.
RUNGS = {r.ids[method_table.COMPARE]: r for r in method_table.of(method_table.COMPARE)}
OBJECT_METHODS = tuple(m for m, r in RUNGS.items() if r.family != method_table.TWIN or r.uniform)
LABELS = {m: r.label for m, r in RUNGS.items()}
COMPARE_TAG = "analytic_bump_compare"  # custom property: method name, on what the comparison adds
SPACING = 1.15  # teapot widths between neighbours' centres


def no_terminator_tricks(ob, mat=None) -> None:
    """Switch off Cycles' shadow-terminator corrections (see README): the bump-map correction
    darkens diffuse light where the shading normal leaves the smooth normal -- only for
    bumped normals, never for the displaced mesh -- and the offsets move shadow rays.  Where
    the properties live differs by version: studio.engines."""
    engines.disable_terminator_corrections(ob, mat)


def _teapot(scene, name, resolution, size, method, patch_set=None, template=None):
    """A teapot of ``resolution`` and ``size`` (of ``patch_set``'s patches, the teapot's by
    default), or with a ``template`` (a prepared mesh object of the user's: ``compare.run``) a
    copy of its mesh, turned and scaled as it is."""
    if template is None:
        mesh = mesh_build.teapot_mesh(resolution, size=size, name=name, patch_set=patch_set)
    else:
        mesh = template.data.copy()
        mesh.name = name
        mesh.materials.clear()
    ob = bpy.data.objects.new(name, mesh)
    if template is not None:
        ob.matrix_world = template.matrix_world
    scene.collection.objects.link(ob)
    ob[COMPARE_TAG] = method
    return ob


def _label(scene, text, location, size, facing):
    curve = bpy.data.curves.new(f"AB Label {text}", type="FONT")
    curve.body = text
    curve.align_x = "CENTER"
    curve.align_y = "CENTER"
    curve.size = size
    ob = bpy.data.objects.new(f"AB Label {text}", curve)
    ob.location = location
    ob.rotation_euler = facing
    ob[COMPARE_TAG] = "label"
    scene.collection.objects.link(ob)
    mat = bpy.data.materials.get("AB Label") or bump_material.new_material("AB Label", "PLAIN")
    tree = mat.node_tree
    emit = tree.nodes.get("AB Emit") or tree.nodes.new("ShaderNodeEmission")
    emit.name = "AB Emit"
    emit.inputs["Color"].default_value = (0.9, 0.9, 0.9, 1.0)
    out = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    tree.links.new(emit.outputs["Emission"], out.inputs["Surface"])
    curve.materials.append(mat)
    return ob


def check_methods(methods) -> tuple:
    """``methods`` (names or one comma-separated string) as a tuple in METHODS order; ValueError
    naming the unknown ones or when empty."""
    if isinstance(methods, str):
        methods = [m.strip() for m in methods.split(",") if m.strip()]
    methods = list(methods)
    unknown = [m for m in methods if m not in ALL_METHODS]
    if unknown:
        raise ValueError(f"unknown comparison method(s) {', '.join(unknown)}; choose from {', '.join(ALL_METHODS)}")
    if not methods:
        raise ValueError(f"no comparison methods chosen; choose from {', '.join(ALL_METHODS)}")
    return tuple(m for m in ALL_METHODS if m in methods)


def _bump_teapot(scene, hs, name, method, resolution, size, bump_model, frame=bump_material.FRAME_MESH,
                 patch_set=None, template=None):
    """A teapot (or ``template``'s copy) with its own settings ``hs`` and an analytic material of
    ``bump_model`` on ``frame``; ``patch_set``: its patches (the teapot's by default)."""
    ob = _teapot(scene, name, resolution, size, method, patch_set, template)
    with sync.suspended():
        properties.set_from_height_settings(ob.analytic_bump, hs)
        ob.analytic_bump.bump_model = bump_model
        ob.analytic_bump.frame = frame
    mat = bump_material.new_material(name, bump_material.ANALYTIC)
    ob.analytic_bump.material = mat
    ob.data.materials.append(mat)
    return ob


def _bump(scene, hs, source, opts):
    return source


def _analytic(method, bump_model):
    def make(scene, hs, source, opts):
        return _bump_teapot(scene, hs, f"AB Compare · {LABELS[method].title()}", method, opts["resolution"],
                            opts["size"], bump_model, opts["frame"], opts["patch_set"], opts["template"])
    return make


def _bump_node(scene, hs, source, opts):
    ob = _teapot(scene, "AB Compare · Bump Node", opts["resolution"], opts["size"], "bump_node", opts["patch_set"],
                 opts["template"])
    mat = bump_material.new_material("AB Compare · Bump Node", bump_material.BUMP_NODE)
    source.analytic_bump.bump_node_material = mat
    ob.data.materials.append(mat)
    return ob


def _twin(shading, method):
    def make(scene, hs, source, opts):
        twin = bump_twin.make_twin(source, opts["twin_resolution"], spacing=SPACING, shading=shading, new=True)
        twin[COMPARE_TAG] = method
        return twin
    return make


# The adaptive twin is planned for the comparison's camera, which is placed after every teapot
# (``frame``): it starts as a coarse uniform twin and ``plan_adaptive`` re-plans it.
ADAPTIVE_PIXEL_SIZE = 1.0
_PLACEHOLDER_RESOLUTION = 4


def _adaptive_twin(scene, hs, source, opts):
    # Shaded analytically: the planner leaves detail smaller than its tolerance on screen to the
    # shading, which the exact normal does exactly (its material is the twin's own).
    twin = bump_twin.make_twin(source, _PLACEHOLDER_RESOLUTION, spacing=SPACING, shading="ANALYTIC", new=True)
    twin[COMPARE_TAG] = "twin_adaptive"
    return twin


def plan_adaptive(scene, objects: dict, pixel_size: float = ADAPTIVE_PIXEL_SIZE) -> None:
    """Plan the adaptive twin (if shown) for the scene's camera at its render size."""
    twin = objects.get("twin_adaptive")
    if twin is not None:
        twin_plan.replan(twin, scene, pixel_size=pixel_size)
        no_terminator_tricks(twin, twin.data.materials[0] if twin.data.materials else None)


def _builder(method, rung):
    """How the comparison builds ``rung`` (its id ``method``): the source itself (the "bump"
    teapot, which carries the settings), another analytic bump, the Bump node, or a twin."""
    if rung.family == method_table.BUMP and rung.material == method_table.BUMP_NODE:
        return _bump_node
    if rung.family == method_table.BUMP:
        return _bump if method == SOURCE else _analytic(method, rung.bump["bump_model"])
    if rung.family == method_table.TWIN:
        return _twin(rung.twin["shading"], method) if rung.uniform else _adaptive_twin
    raise ValueError(f"the comparison cannot build {rung.key}")


SOURCE = "bump"  # the teapot carrying the settings the others follow
BUILDERS = {m: _builder(m, r) for m, r in RUNGS.items()}


def build(scene, hs, resolution: int = 32, twin_resolution: int = 128, size: float = 1.0,
          methods=METHODS, bump_model: str = bump_material.FIRST_ORDER, frame: str = bump_material.FRAME_MESH,
          patch_set=None, template=None) -> dict:
    """Add a teapot per method (``METHODS`` order) for the height settings ``hs`` to ``scene``;
    {method: object}.  The "bump" teapot (``bump_model``, first order by default) carries the
    settings the twins and the Bump-node material follow; without "bump" among ``methods`` it
    stays hidden.  Both bump teapots shade on ``frame``.  ``patch_set``: the patches of every
    object (the teapot's by default).  With a ``template`` (a prepared mesh object, bump.prepare)
    copies of its mesh stand in for the teapots; its twins are uniform (``OBJECT_METHODS``)."""
    methods = check_methods(methods)
    if template is not None and "twin_adaptive" in methods:
        raise ValueError(f"twin_adaptive: {mesh_twin.ADAPTIVE_REFUSAL}")
    source = _bump_teapot(scene, hs, "AB Compare · Analytic Bump", "bump", resolution, size, bump_model, frame,
                          patch_set, template)
    opts = {"resolution": resolution, "twin_resolution": twin_resolution, "size": size, "frame": frame,
            "patch_set": patch_set, "template": template}
    objects = {}
    for method in methods:
        if RUNGS[method].family == method_table.TWIN:
            continue  # after the source's materials exist (make_twin syncs)
        objects[method] = BUILDERS[method](scene, hs, source, opts)
    for ob in {source, *objects.values()}:
        error = sync.sync(ob)
        if error:
            raise ValueError(error)
    for method in methods:
        if method not in objects:
            objects[method] = BUILDERS[method](scene, hs, source, opts)
    objects = {m: objects[m] for m in methods}
    if "bump" not in objects:
        source.hide_render = source.hide_viewport = True
    width = source.dimensions.x
    for i, method in enumerate(methods):
        objects[method].location = Vector(((i - (len(methods) - 1) / 2) * SPACING * width, 0.0, 0.0))
    stage.refresh(scene)
    for method, ob in objects.items():
        no_terminator_tricks(ob, ob.data.materials[0] if ob.data.materials else None)
    return objects


def add_labels(scene, objects: dict, facing) -> list:
    """A label under each teapot, turned by ``facing`` (the camera's rotation)."""
    labels = []
    for method, ob in objects.items():
        lo, hi = stage.world_bounds([ob])
        size = 0.09 * (hi.x - lo.x)
        where = Vector(((lo.x + hi.x) / 2, (lo.y + hi.y) / 2, lo.z - 1.2 * size))
        labels.append(_label(scene, LABELS[method], where, size, facing))
    stage.refresh(scene)
    return labels


def frame(scene, objects: dict, elevation_deg: float = 18.0):
    """Labels, camera and lights for the row of teapots; returns (camera, labels).  The camera
    is placed twice: once to know which way the labels face, then to fit teapots and labels."""
    probe = stage.add_camera(scene, list(objects.values()), azimuth_deg=0.0, elevation_deg=elevation_deg)
    labels = add_labels(scene, objects, probe.rotation_euler.copy())
    data = probe.data
    bpy.data.objects.remove(probe)
    bpy.data.cameras.remove(data)
    cam = stage.add_camera(scene, list(objects.values()) + labels, azimuth_deg=0.0, elevation_deg=elevation_deg)
    stage.add_lights(scene)
    return cam, labels
