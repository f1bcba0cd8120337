# SPDX-License-Identifier: GPL-3.0-or-later
"""Bake a teapot's analytic bump to images for other renderers and game engines: the normal
in tangent space and the height d, on the bake atlas (``core.atlas``: one tile per patch).

The normal map is Cycles' own NORMAL bake in tangent space (+X, +Y, +Z: Blender's and OpenGL's
convention) of the bump material, over the atlas UV map: the tangent frame is MikkTSpace's for
that UV map, which is what other engines compute from the exported mesh.  The height is an
EMIT bake of the AB Height group's Height output, in object units (signed: an OpenEXR float
image).  The atlas is kept on the mesh as the UV map ``ATLAS_UV`` (export it with the mesh);
the material still reads the patch parameters from ``UVMap``.
"""

from __future__ import annotations

import os

import bpy
import numpy as np

from ..core import atlas
from ..studio import compat
from . import material as bump_material

ATLAS_UV = "AB Bake Atlas"
MAPS = ("NORMAL", "HEIGHT")


def bleed(width: int) -> int:
    """Texels a bake bleeds past a tile's edge (Cycles' margin): inside the atlas' gap between
    tiles, 2 MARGIN of a tile (7.7 texels at 1024 wide, 1.9 at 256), from each side."""
    return 2 if width >= 512 else 0


FLAT_NORMAL = (0.5, 0.5, 1.0)  # the tangent-space colour of n itself: texels no patch covers
_FILES = {"NORMAL": ("normal", "png"), "HEIGHT": ("height", "exr")}


def output_paths(ob, directory: str, maps) -> dict:
    """{map: file path} of ``ob``'s bake into ``directory`` (absolute)."""
    stem = bpy.path.clean_name(ob.name)
    return {m: os.path.join(directory, f"{stem}_{_FILES[m][0]}.{_FILES[m][1]}") for m in MAPS if m in maps}


def check(ob) -> str:
    """'' if ``ob`` can be baked, else what to do."""
    if ob is None or ob.type != "MESH":
        return "Select a Bézier Teapot first"
    mesh = ob.data
    if "patch_index" not in mesh.attributes or "UVMap" not in mesh.uv_layers:
        return f"{ob.name!r} is not a Bézier teapot made by Analytic Bump (Add › Mesh › Bézier Teapot)"
    mat = ob.analytic_bump.material
    if mat is None or bump_material.height_node(mat) is None or mat.name not in mesh.materials:
        return f"{ob.name!r} has no bump material to bake: Add Bump Material first"
    return ""


def ensure_atlas(mesh, name: str = ATLAS_UV, margin: float = atlas.MARGIN):
    """The mesh's atlas UV map ``name`` (made, or rewritten from ``UVMap`` and ``patch_index``),
    each tile inset by ``margin`` of its side (``core.atlas``)."""
    uv = np.empty(len(mesh.loops) * 2, np.float32)
    mesh.uv_layers["UVMap"].data.foreach_get("uv", uv)
    patch = np.empty(len(mesh.polygons), np.int32)
    mesh.attributes["patch_index"].data.foreach_get("value", patch)
    totals = np.empty(len(mesh.polygons), np.int32)
    mesh.polygons.foreach_get("loop_total", totals)
    coords = atlas.atlas_uv(np.repeat(patch, totals), uv.reshape(-1, 2), margin)
    layer = mesh.uv_layers.get(name) or mesh.uv_layers.new(name=name, do_init=False)
    layer.data.foreach_set("uv", coords.astype(np.float32).ravel())
    return layer


def _image(name: str, width: int, height: int, fill):
    """The float, Non-Color image ``name`` at this size (reused: a second bake makes no copy),
    filled with ``fill``."""
    image = bpy.data.images.get(name)
    if image is not None and (tuple(image.size) != (width, height) or not image.is_float):
        bpy.data.images.remove(image)
        image = None
    if image is None:
        image = bpy.data.images.new(name, width, height, alpha=False, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    pixels = np.empty((width * height, 4), np.float32)
    pixels[:, :3], pixels[:, 3] = fill, 1.0
    image.pixels.foreach_set(pixels.ravel())
    return image


def _save(image, path: str, scene, fmt: str) -> None:
    """Write ``image`` as it is (Non-Color: no view transform): 16-bit PNG or float OpenEXR."""
    settings = scene.render.image_settings
    saved = {k: getattr(settings, k) for k in ("file_format", "color_depth", "color_mode")}
    saved_media = getattr(settings, "media_type", None)
    try:
        compat.use_still_image(settings)
        if fmt == "png":
            settings.file_format, settings.color_mode, settings.color_depth = "PNG", "RGB", "16"
        else:
            settings.file_format, settings.color_mode, settings.color_depth = "OPEN_EXR", "BW", "32"
        image.save_render(path, scene=scene)
    finally:
        if saved_media is not None:
            settings.media_type = saved_media
        for k, v in saved.items():
            setattr(settings, k, v)


def bake(ob, width: int, directory: str, maps=MAPS, samples: int = 1, scene=None) -> dict:
    """Bake ``ob``'s maps into ``directory`` (made if missing); returns {map: path}.
    ValueError with a message if it cannot (``check``)."""
    error = check(ob)
    if error:
        raise ValueError(error)
    maps = [m for m in MAPS if m in maps]
    if not maps:
        raise ValueError(f"choose at least one map to bake ({', '.join(MAPS)})")
    scene = scene or bpy.context.scene
    os.makedirs(directory, exist_ok=True)
    paths = output_paths(ob, directory, maps)
    w, h = atlas.image_size(width)
    layer = ensure_atlas(ob.data)
    uv_layers = ob.data.uv_layers
    saved_uv = uv_layers.active
    mat = ob.analytic_bump.material
    tree = mat.node_tree
    view_layer = bpy.context.view_layer
    saved_render = (scene.render.engine, scene.cycles.samples, scene.render.bake.margin,
                    scene.render.bake.use_selected_to_active)
    saved_active, saved_selection = view_layer.objects.active, [o for o in view_layer.objects if o.select_get()]
    saved_output = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial" and n.is_active_output), None)
    temporary = []
    try:
        scene.render.engine = "CYCLES"
        scene.cycles.samples = samples
        scene.render.bake.use_selected_to_active = False
        for o in saved_selection:
            o.select_set(False)
        ob.select_set(True)
        view_layer.objects.active = ob
        # the normal's tangent space is the active UV map's: the atlas' (the material reads
        # UVMap by name, so which one is active changes nothing else)
        uv_layers.active = layer
        texture = tree.nodes.new("ShaderNodeTexImage")
        temporary.append(texture)
        for node in tree.nodes:
            node.select = False
        texture.select = True
        tree.nodes.active = texture
        for name in maps:
            image = _image(f"AB Bake · {ob.name} · {name.title()}", w, h,
                           FLAT_NORMAL if name == "NORMAL" else 0.0)
            texture.image = image
            kw = dict(margin=bleed(width), use_clear=False, target="IMAGE_TEXTURES", uv_layer=ATLAS_UV)
            if name == "NORMAL":
                # through a Diffuse BSDF of the bump's normal: Cycles adjusts a specular BSDF's
                # normal where its reflection would leave the surface (up to 22 degrees off,
                # measured on Waves), and bakes that; a diffuse closure's normal it leaves alone
                diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
                output = tree.nodes.new("ShaderNodeOutputMaterial")
                temporary += [diffuse, output]
                tree.links.new(tree.nodes[bump_material.BUMP_NODE_NAME].outputs["Normal"], diffuse.inputs["Normal"])
                tree.links.new(diffuse.outputs["BSDF"], output.inputs["Surface"])
                output.is_active_output = True
                result = bpy.ops.object.bake(type="NORMAL", normal_space="TANGENT", normal_r="POS_X",
                                             normal_g="POS_Y", normal_b="POS_Z", **kw)
            else:
                emission = tree.nodes.new("ShaderNodeEmission")
                output = tree.nodes.new("ShaderNodeOutputMaterial")
                temporary += [emission, output]
                emission.inputs["Strength"].default_value = 1.0
                tree.links.new(bump_material.height_node(mat).outputs[bump_material.HEIGHT], emission.inputs["Color"])
                tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])
                output.is_active_output = True
                result = bpy.ops.object.bake(type="EMIT", **kw)
            if result != {"FINISHED"}:
                raise RuntimeError(f"the {name.lower()} bake failed: {result}")
            _save(image, paths[name], scene, _FILES[name][1])
    finally:
        for node in temporary:
            tree.nodes.remove(node)
        if saved_output is not None:
            saved_output.is_active_output = True
        (scene.render.engine, scene.cycles.samples, scene.render.bake.margin,
         scene.render.bake.use_selected_to_active) = saved_render
        ob.select_set(False)
        for o in saved_selection:
            o.select_set(True)
        view_layer.objects.active = saved_active
        uv_layers.active = saved_uv
    return paths
