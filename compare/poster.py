# SPDX-License-Identifier: GPL-3.0-or-later
"""error.png: the per-pixel angle heat map with its legend, laid out and rendered in a
throw-away Blender scene (image planes and text objects, emission only), so the labels need no
imaging library.  Everything the poster adds is removed again."""

from __future__ import annotations

import bpy
import numpy as np

from ..core import heatmap
from ..studio import compat, engines, stage

UNIT = 0.01  # scene units per image pixel


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    # IEC 61966-2-1 transfer function, inverted
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _image(name, rgb: np.ndarray):
    """An image of display colours (sRGB values), stored linear and raw (Non-Color): emitted and
    rendered through the Standard view, they come out as the given display colours."""
    h, w = rgb.shape[:2]
    img = bpy.data.images.new(name, w, h, alpha=True, float_buffer=True)
    img.colorspace_settings.name = "Non-Color"
    linear = _srgb_to_linear(np.clip(rgb, 0.0, 1.0))
    rgba = np.concatenate([linear, np.ones(rgb.shape[:2] + (1,))], axis=-1)[::-1]  # bottom row first
    img.pixels.foreach_set(rgba.astype(np.float32).ravel())
    return img


def _emission_material(name, image=None, color=(1, 1, 1, 1)):
    mat = bpy.data.materials.new(name)
    tree = compat.node_tree(mat)
    for n in list(tree.nodes):
        if n.bl_idname != "ShaderNodeOutputMaterial":
            tree.nodes.remove(n)
    out = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    emit = tree.nodes.new("ShaderNodeEmission")
    if image is not None:
        tex = tree.nodes.new("ShaderNodeTexImage")
        tex.image = image
        tex.interpolation = "Closest"
        tex.extension = "EXTEND"
        tree.links.new(tex.outputs["Color"], emit.inputs["Color"])
    else:
        emit.inputs["Color"].default_value = color
    tree.links.new(emit.outputs["Emission"], out.inputs["Surface"])
    return mat


def _plane(scene, name, width, height, centre, mat, made):
    mesh = bpy.data.meshes.new(name)
    x0, y0 = centre[0] - width / 2, centre[1] - height / 2
    mesh.from_pydata([(x0, y0, 0), (x0 + width, y0, 0), (x0 + width, y0 + height, 0), (x0, y0 + height, 0)],
                     [], [(0, 1, 2, 3)])
    uv = mesh.uv_layers.new(name="UVMap")
    uv.data.foreach_set("uv", [0, 0, 1, 0, 1, 1, 0, 1])
    mesh.materials.append(mat)
    ob = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(ob)
    made += [ob, mesh]
    return ob


def _text(scene, body, x, y, size, made, mat, align="CENTER"):
    curve = bpy.data.curves.new(f"AB Poster Text {body}", type="FONT")
    curve.body = body
    curve.size = size
    curve.align_x = align
    curve.align_y = "CENTER"
    curve.materials.append(mat)
    ob = bpy.data.objects.new(curve.name, curve)
    ob.location = (x, y, 0.01)
    scene.collection.objects.link(ob)
    made += [ob, curve]
    return ob


def _format(value: float) -> str:
    return f"{value:g}°"


def write(path: str, angles: np.ndarray, mask: np.ndarray, columns: list[tuple[float, str]],
          lo: float = 0.01, hi: float = 10.0, title: str = "") -> None:
    """Write the heat map of ``angles`` (H, W; degrees; ``mask`` where a teapot is seen) with a
    logarithmic legend from ``lo`` to ``hi`` degrees; ``columns`` are (x fraction, label)
    written above the image (one per teapot)."""
    h, w = angles.shape
    band_top, band_bottom = 0.16 * h, 0.28 * h  # title row above, legend below (pixels)
    total_h = int(round(h + band_top + band_bottom))
    made = []
    scene = bpy.data.scenes.new("AB Error Poster")
    try:
        stage.set_output(scene, w, total_h)
        engines.use_cycles_cpu(scene, samples=8)
        engines.use_standard_view(scene)
        scene.world = None
        white = _emission_material("AB Poster White", color=(0.85, 0.85, 0.85, 1))
        made.append(white)
        heat = _image("AB Error Heat Map", heatmap.colorize(angles, lo, hi, mask))
        made.append(heat)
        mat = _emission_material("AB Poster Heat", heat)
        made.append(mat)
        top = total_h / 2 * UNIT
        img_cy = top - (band_top + h / 2) * UNIT
        _plane(scene, "AB Poster Heat", w * UNIT, h * UNIT, (0, img_cy), mat, made)
        for frac, label in columns:
            _text(scene, label, (frac - 0.5) * w * UNIT, top - band_top * 0.72 * UNIT, 0.055 * h * UNIT, made, white)
        if title:
            _text(scene, title, 0, top - band_top * 0.28 * UNIT, 0.045 * h * UNIT, made, white)
        # legend: a horizontal bar of the scale with decade ticks
        bar_w, bar_h = 0.6 * w * UNIT, 0.05 * h * UNIT
        bar_cy = top - (band_top + h + band_bottom * 0.35) * UNIT
        ramp = heatmap.colorize(np.logspace(np.log10(lo), np.log10(hi), 256)[None, :], lo, hi)
        bar_img = _image("AB Error Legend", ramp)
        made.append(bar_img)
        bar_mat = _emission_material("AB Poster Legend", bar_img)
        made.append(bar_mat)
        _plane(scene, "AB Poster Legend", bar_w, bar_h, (0, bar_cy), bar_mat, made)
        for t in heatmap.ticks(lo, hi):
            x = (float(heatmap.scale_position(t, lo, hi)) - 0.5) * bar_w
            _text(scene, _format(t), x, bar_cy - 1.4 * bar_h, 0.04 * h * UNIT, made, white)
        _text(scene, "angle to the exact normal of p + d·n", 0, bar_cy - 2.6 * bar_h, 0.04 * h * UNIT, made, white)
        cam_data = bpy.data.cameras.new("AB Poster Camera")
        cam_data.type = "ORTHO"
        cam_data.ortho_scale = max(w, total_h) * UNIT
        cam = bpy.data.objects.new("AB Poster Camera", cam_data)
        cam.location = (0, 0, 10)
        scene.collection.objects.link(cam)
        scene.camera = cam
        made += [cam, cam_data]
        stage.render_still(scene, path)
    finally:
        bpy.data.scenes.remove(scene)
        for block in made:
            collection = {bpy.types.Object: bpy.data.objects, bpy.types.Mesh: bpy.data.meshes,
                          bpy.types.Material: bpy.data.materials, bpy.types.Image: bpy.data.images,
                          bpy.types.Camera: bpy.data.cameras}.get(type(block), bpy.data.curves)
            try:
                collection.remove(block)
            except (ReferenceError, RuntimeError):
                pass
