# SPDX-License-Identifier: GPL-3.0-or-later
"""The comparison scene: three teapots side by side, labelled, under one camera and light --
analytic bump, true displacement (the twin), and Blender's Bump node fed by the same height."""

from __future__ import annotations

import bpy
from mathutils import Vector

from ..bump import material as bump_material
from ..bump import properties, sync
from ..bump import twin as bump_twin
from ..mesh import build as mesh_build
from ..studio import stage

METHODS = ("bump", "displacement", "bump_node")
LABELS = {"bump": "Analytic bump", "displacement": "True displacement", "bump_node": "Bump node"}
COMPARE_TAG = "analytic_bump_compare"  # custom property: method name, on what the comparison adds
SPACING = 1.15  # teapot widths between neighbours' centres


def no_terminator_tricks(ob, mat=None) -> None:
    """Switch off Cycles' shadow-terminator corrections (see README): the bump-map correction
    darkens diffuse light where the shading normal leaves the smooth normal -- only for
    bumped normals, never for the displaced mesh -- and the offsets move shadow rays."""
    for attr in ("shadow_terminator_geometry_offset", "shadow_terminator_shading_offset",
                 "shadow_terminator_normal_offset"):
        if hasattr(ob, attr):
            setattr(ob, attr, 0.0)
    if mat is not None and hasattr(mat, "cycles") and hasattr(mat.cycles, "use_bump_map_correction"):
        mat.cycles.use_bump_map_correction = False


def _teapot(scene, name, resolution, size, method):
    mesh = mesh_build.teapot_mesh(resolution, size=size, name=name)
    ob = bpy.data.objects.new(name, mesh)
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


def build(scene, hs, resolution: int = 32, twin_resolution: int = 128, size: float = 1.0) -> dict:
    """Add the three teapots for the height settings ``hs`` to ``scene``; {method: object}."""
    bump_ob = _teapot(scene, "AB Compare · Analytic Bump", resolution, size, "bump")
    with sync.suspended():
        properties.set_from_height_settings(bump_ob.analytic_bump, hs)
    mat = bump_material.new_material("AB Compare · Analytic Bump", bump_material.ANALYTIC)
    bump_ob.analytic_bump.material = mat
    bump_ob.data.materials.append(mat)
    node_ob = _teapot(scene, "AB Compare · Bump Node", resolution, size, "bump_node")
    node_mat = bump_material.new_material("AB Compare · Bump Node", bump_material.BUMP_NODE)
    bump_ob.analytic_bump.bump_node_material = node_mat
    node_ob.data.materials.append(node_mat)
    error = sync.sync(bump_ob)
    if error:
        raise ValueError(error)
    twin = bump_twin.make_twin(bump_ob, twin_resolution, spacing=SPACING)
    twin[COMPARE_TAG] = "displacement"
    width = bump_ob.dimensions.x
    objects = {"bump": bump_ob, "displacement": twin, "bump_node": node_ob}
    for i, method in enumerate(METHODS):
        objects[method].location = Vector(((i - 1) * SPACING * width, 0.0, 0.0))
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
