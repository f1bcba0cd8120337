# SPDX-License-Identifier: GPL-3.0-or-later
"""Data views of the comparison scene: float renders of what each pixel sees.

A data view temporarily points every teapot material's output at an Emission shader that
emits a quantity instead of light -- the shading normal (world space, encoded 0.5 + 0.5 n), or
(u, v, id) with id = 1 + patch + 32 backfacing + 64 method (core.normal_error) -- renders one
sample per pixel at the pixel centre (filter width 0.01) to a 32-bit EXR and reads it back.
Camera rays that hit an emitter return its colour exactly, so the pixels are the values.
"""

from __future__ import annotations

import contextlib
import os
import tempfile

import bpy
import numpy as np

from ..core import normal_error
from ..bump import material as bump_material
from ..nodes.emit import input_socket
from ..studio import compat
from .scene import METHODS

VIEW_NODE_PREFIX = "AB View"
# The view kind "attribute:NAME" emits the mesh attribute NAME (a prepared mesh's frame, for its
# reference normal: core.normal_error.mesh_angle_errors).
ATTRIBUTE_VIEW = "attribute:"


def _emission(tree, name):
    node = tree.nodes.new("ShaderNodeEmission")
    node.name = f"{VIEW_NODE_PREFIX} {name}"
    node.inputs["Strength"].default_value = 1.0
    return node


def _normal_source(tree):
    """The socket carrying the shading normal the BSDF uses in this material."""
    bsdf = tree.nodes.get(bump_material.BSDF_NODE) or next(
        (n for n in tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled"), None)
    if bsdf is not None and bsdf.inputs["Normal"].is_linked:
        return bsdf.inputs["Normal"].links[0].from_socket
    geo = tree.nodes.new("ShaderNodeNewGeometry")
    geo.name = f"{VIEW_NODE_PREFIX} geometry"
    return geo.outputs["Normal"]


def _add_view_nodes(tree, kind: str, method_index: int):
    """Nodes emitting the data-view quantity; returns (emission node, nodes added)."""
    added = []
    emit = _emission(tree, kind)
    added.append(emit)
    if kind.startswith(ATTRIBUTE_VIEW):  # a mesh attribute as it is interpolated (object space)
        attr = tree.nodes.new("ShaderNodeAttribute")
        attr.attribute_type = "GEOMETRY"
        attr.attribute_name = kind[len(ATTRIBUTE_VIEW):]
        tree.links.new(attr.outputs["Vector"], emit.inputs["Color"])
        added.append(attr)
    elif kind == "normal":
        src = _normal_source(tree)
        if src.node.name.startswith(VIEW_NODE_PREFIX):
            added.append(src.node)
        enc = tree.nodes.new("ShaderNodeVectorMath")
        enc.operation = "MULTIPLY_ADD"
        tree.links.new(src, input_socket(enc, "Vector"))
        input_socket(enc, "Vector_001").default_value = (0.5, 0.5, 0.5)
        input_socket(enc, "Vector_002").default_value = (0.5, 0.5, 0.5)
        tree.links.new(enc.outputs["Vector"], emit.inputs["Color"])
        added.append(enc)
    else:
        uv = tree.nodes.new("ShaderNodeUVMap")
        uv.uv_map = "UVMap"
        patch = tree.nodes.new("ShaderNodeAttribute")
        patch.attribute_type = "GEOMETRY"
        patch.attribute_name = "patch_index"
        geo = tree.nodes.new("ShaderNodeNewGeometry")
        # id = 1 + patch + 32 backfacing + 64 method
        code = tree.nodes.new("ShaderNodeMath")
        code.operation = "MULTIPLY_ADD"
        tree.links.new(geo.outputs["Backfacing"], input_socket(code, "Value"))
        input_socket(code, "Value_001").default_value = float(normal_error.ID_PATCH)
        input_socket(code, "Value_002").default_value = 1.0 + normal_error.ID_METHOD * method_index
        total = tree.nodes.new("ShaderNodeMath")
        total.operation = "ADD"
        tree.links.new(patch.outputs["Fac"], input_socket(total, "Value"))
        tree.links.new(code.outputs["Value"], input_socket(total, "Value_001"))
        sep = tree.nodes.new("ShaderNodeSeparateXYZ")
        tree.links.new(uv.outputs["UV"], sep.inputs["Vector"])
        comb = tree.nodes.new("ShaderNodeCombineXYZ")
        tree.links.new(sep.outputs["X"], comb.inputs["X"])
        tree.links.new(sep.outputs["Y"], comb.inputs["Y"])
        tree.links.new(total.outputs["Value"], comb.inputs["Z"])
        tree.links.new(comb.outputs["Vector"], emit.inputs["Color"])
        added += [uv, patch, geo, code, total, sep, comb]
    return emit, added


@contextlib.contextmanager
def data_view(objects: dict, kind: str, methods=METHODS):
    """Within the block, every comparison material emits the ``kind`` quantity; a method's
    index in the id is its position in ``methods`` (the comparison's METHODS by default)."""
    restore = []
    try:
        for method, ob in objects.items():
            for mat in {m for m in ob.data.materials if m is not None}:
                tree = mat.node_tree
                out = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial" and n.is_active_output)
                old = out.inputs["Surface"].links[0].from_socket if out.inputs["Surface"].is_linked else None
                emit, added = _add_view_nodes(tree, kind, tuple(methods).index(method))
                tree.links.new(emit.outputs["Emission"], out.inputs["Surface"])
                # The emitter is a value, not a light: without this Cycles builds a light tree
                # over every triangle (measured: a 1 M-triangle twin's view took 21 s, not 2 s).
                sampling = mat.cycles.emission_sampling
                mat.cycles.emission_sampling = "NONE"
                restore.append((mat, sampling, tree, out, old, added))
        yield
    finally:
        for mat, sampling, tree, out, old, added in restore:
            if old is not None:
                tree.links.new(old, out.inputs["Surface"])
            for node in added:
                tree.nodes.remove(node)
            mat.cycles.emission_sampling = sampling


@contextlib.contextmanager
def data_render_settings(scene):
    """One sample at each pixel centre, no bounces, transparent film, raw 32-bit EXR."""
    saved = {}
    cyc, render, img = scene.cycles, scene.render, scene.render.image_settings
    plan = [
        (cyc, "samples", 1), (cyc, "filter_width", 0.01), (cyc, "max_bounces", 0),
        (cyc, "use_denoising", False), (cyc, "use_adaptive_sampling", False),
        (render, "film_transparent", True), (scene.view_settings, "view_transform", "Raw"),
        (scene.view_settings, "look", "None"), (img, "file_format", "OPEN_EXR"),
        (img, "color_depth", "32"), (img, "color_mode", "RGBA"), (img, "exr_codec", "ZIP"),
    ]
    if compat.HAS_MEDIA_TYPE:
        plan.insert(8, (img, "media_type", "IMAGE"))
    try:
        for owner, attr, value in plan:
            saved[(id(owner), attr)] = (owner, attr, getattr(owner, attr))
            setattr(owner, attr, value)
        yield
    finally:
        for owner, attr, value in reversed(list(saved.values())):
            setattr(owner, attr, value)


def read_image(path: str) -> np.ndarray:
    """An image file as float32 (H, W, 4), top row first, values as stored."""
    img = bpy.data.images.load(path, check_existing=False)
    try:
        img.colorspace_settings.name = "Non-Color"
        w, h = img.size
        buf = np.empty(w * h * 4, dtype=np.float32)
        img.pixels.foreach_get(buf)
    finally:
        bpy.data.images.remove(img)
    return buf.reshape(h, w, 4)[::-1]


def render_view(scene, objects: dict, kind: str, hidden=(), methods=METHODS) -> np.ndarray:
    """Render the ``kind`` data view ('normal', 'id' or 'attribute:NAME'); (H, W, 4) float32.  ``methods``: the
    method ids in id order (see ``data_view``)."""
    with tempfile.TemporaryDirectory(prefix="analytic_bump_view_") as tmp:
        path = os.path.join(tmp, f"{kind.replace(':', '_')}.exr")
        with data_render_settings(scene), data_view(objects, kind, methods), hide_render(hidden):
            scene.render.filepath = path
            bpy.ops.render.render(write_still=True, scene=scene.name)
        return read_image(path)


@contextlib.contextmanager
def hide_render(objects):
    saved = [(ob, ob.hide_render) for ob in objects]
    try:
        for ob in objects:
            ob.hide_render = True
        yield
    finally:
        for ob, value in saved:
            ob.hide_render = value

