"""Evaluate shader node graphs inside Blender by baking (Cycles on the CPU, bake type EMIT).

An Emission shader (strength 1) fed with a colour emits exactly that colour, and an EMIT bake
writes it, unclamped and unconverted, into a float image with a Non-Color colour space: so a
bake returns three float32 channels of whatever the graph computes at each texel's shading
point.  Conventions measured (Blender 4.5 and 5.2) and relied on here:

* Texel (i, j) -- column i, row j counted from the bottom, as in ``Image.pixels`` -- is shaded
  at uv = ((i + 0.501) / W, (j + 0.502) / H): pixel centres plus the small offset Blender's bake
  rasteriser adds to dodge pixel-aligned edges (``RE_bake_pixels_populate``).  ``texel_uv``
  gives exactly these points.
* Negative values come through unchanged (no clamping), so no offset/scale encoding is needed.
* Texels no face covers are not written.  With ``use_clear`` the image is first cleared to
  (0, 0, 0, 1), indistinguishable from a result; so the image is pre-filled with alpha 0 and
  baked without clearing: covered texels get alpha 1, which is the coverage mask.  From 5.3 on
  a face also writes texels it only overlaps, shaded elsewhere (``OFF_CENTRE_TEXELS``); those
  are taken out of the mask.
* One sample suffices: sample 0 is taken exactly at the shading point (later samples jitter
  within the texel).

``grid_object`` builds a flat grid whose UV map equals its xy coordinates, for evaluating a
graph over the UV square.
"""

from __future__ import annotations

import bpy
import numpy as np

_IS_4X = bpy.app.version < (5, 0, 0)
# From 5.3 on, a bake also writes texels whose centre no face covers but a face overlaps, shaded
# at a point of that face (measured, bpy 5.3.1: a texel at uv (0.0199, 0.0036) of a teapot
# patch's pole row, in a gap between its triangles, shaded at the vertex (0.0208, 0.0104)).
# Such texels are not results at ``texel_uv``: bake_emission drops them from ``covered``, found
# by baking the UV map itself (a second bake, on these versions only).
OFF_CENTRE_TEXELS = bpy.app.version >= (5, 3, 0)
# Texel widths a baked UV may be from the texel's centre and still count as shaded there:
# measured (96-segment teapot, 512 x 256 atlas) up to 1e-4 at the centres (float32), 0.42-0.43
# at the 312 off-centre texels 5.3.1 adds (5.2.4: none).
CENTRE_TOL = 0.01


def grid_object(name: str = "AB Bake Grid", quads: int = 64, v_max: float = 1.0,
                uv_map: str = "UVMap"):
    """A flat grid of quads x quads faces on [0,1] x [0,v_max], UV map (u, v) = (x, y),
    linked to the scene's collection."""
    n = quads
    xs = np.linspace(0.0, 1.0, n + 1)
    ys = np.linspace(0.0, v_max, n + 1)
    X, Y = np.meshgrid(xs, ys)  # vertex k = j*(n+1) + i  at (xs[i], ys[j])
    verts = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], axis=1)
    j, i = np.mgrid[0:n, 0:n]
    k = (j * (n + 1) + i).ravel()
    faces = np.stack([k, k + 1, k + n + 2, k + n + 1], axis=1)
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts.tolist(), [], faces.tolist())
    mesh.update()
    uv = mesh.uv_layers.new(name=uv_map)
    loop_vert = np.empty(len(mesh.loops), np.int32)
    mesh.loops.foreach_get("vertex_index", loop_vert)
    uv.data.foreach_set("uv", verts[loop_vert, :2].astype(np.float32).ravel())
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def texel_uv(resolution) -> tuple[np.ndarray, np.ndarray]:
    """(u, v), each H x W, of the points a bake shades; row j is v, column i is u."""
    w, h = _size(resolution)
    u = (np.arange(w) + 0.501) / w
    v = (np.arange(h) + 0.502) / h
    return np.broadcast_to(u[None, :], (h, w)).copy(), np.broadcast_to(v[:, None], (h, w)).copy()


def _size(resolution) -> tuple[int, int]:
    if isinstance(resolution, int):
        return resolution, resolution
    return int(resolution[0]), int(resolution[1])


def new_material(name: str = "AB Bake"):
    """A material with an empty node tree (4.x needs use_nodes; 5.x always has nodes)."""
    mat = bpy.data.materials.new(name)
    if _IS_4X:
        mat.use_nodes = True
    tree = mat.node_tree
    for node in list(tree.nodes):
        tree.nodes.remove(node)
    return mat


def _material_of_tree(obj, tree):
    for slot in obj.material_slots:
        if slot.material is not None and slot.material.node_tree == tree:
            return slot.material
    raise ValueError(f"the socket's node tree is not a material of {obj.name!r}")


def bake_emission(obj, source, resolution, *, samples: int = 1, _centres_only: bool = True):
    """Bake what ``source`` computes over ``obj``'s UV map.

    ``source`` is either a socket of a node tree of one of ``obj``'s materials, or a callable
    ``build(node_tree) -> socket`` that builds the graph into a fresh temporary material
    (used on all of ``obj``'s faces for the bake, then removed).  A float socket bakes as grey.

    Returns ``(rgb, covered)``: rgb is H x W x 3 float64 indexed [row j (v), column i (u)] at
    the points ``texel_uv`` gives; covered is the H x W mask of texels some face covers
    (elsewhere rgb is 0 and not a result).
    """
    w, h = _size(resolution)
    scene = bpy.context.scene
    temp_material = None
    saved_slots = None
    if callable(source):
        temp_material = new_material("AB Bake Temporary")
        tree = temp_material.node_tree
        socket = source(tree)
        mesh = obj.data
        saved_slots = [m for m in mesh.materials]
        if not saved_slots:
            mesh.materials.append(temp_material)
        for k in range(len(mesh.materials)):
            mesh.materials[k] = temp_material
    else:
        socket = source
        tree = socket.id_data
        if not isinstance(tree, bpy.types.NodeTree):
            tree = tree.node_tree
        _material_of_tree(obj, tree)  # the socket must be in one of obj's materials

    previous_output = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial"
                            and n.is_active_output), None)
    emission = tree.nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    output = tree.nodes.new("ShaderNodeOutputMaterial")
    output.target = "ALL"
    tree.links.new(socket, emission.inputs["Color"])
    tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])
    output.is_active_output = True

    image = bpy.data.images.new("AB Bake Target", w, h, alpha=True, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    image.pixels.foreach_set(np.zeros(w * h * 4, np.float32))
    texture = tree.nodes.new("ShaderNodeTexImage")
    texture.image = image
    for node in tree.nodes:
        node.select = False
    texture.select = True
    tree.nodes.active = texture

    saved = (scene.render.engine, scene.cycles.device, scene.cycles.samples)
    view_layer = bpy.context.view_layer
    saved_active = view_layer.objects.active
    saved_selection = [o for o in view_layer.objects if o.select_get()]
    try:
        scene.render.engine = "CYCLES"
        scene.cycles.device = "CPU"
        scene.cycles.samples = samples
        scene.render.bake.margin = 0
        scene.render.bake.use_selected_to_active = False
        for o in saved_selection:
            o.select_set(False)
        obj.select_set(True)
        view_layer.objects.active = obj
        result = bpy.ops.object.bake(type="EMIT", margin=0, use_clear=False,
                                     target="IMAGE_TEXTURES")
        if result != {"FINISHED"}:
            raise RuntimeError(f"bake failed: {result}")
        pixels = np.empty(w * h * 4, np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        scene.render.engine, scene.cycles.device, scene.cycles.samples = saved
        obj.select_set(False)
        for o in saved_selection:
            o.select_set(True)
        view_layer.objects.active = saved_active
        for node in (texture, output, emission):
            tree.nodes.remove(node)
        if previous_output is not None:
            previous_output.is_active_output = True
        bpy.data.images.remove(image)
        if temp_material is not None:
            mesh = obj.data
            if saved_slots:
                for k, m in enumerate(saved_slots):
                    mesh.materials[k] = m
            else:
                mesh.materials.clear()
            bpy.data.materials.remove(temp_material)
    pixels = pixels.reshape(h, w, 4).astype(np.float64)
    rgb, covered = pixels[..., :3].copy(), pixels[..., 3] > 0.5
    if _centres_only and OFF_CENTRE_TEXELS:
        covered &= _shaded_at_centre(obj, resolution)
    return rgb, covered


def _shaded_at_centre(obj, resolution) -> np.ndarray:
    """H x W mask of the texels a bake shades at their centre (``texel_uv``): where it bakes the
    UV map it rasterises (the active one) as the texel's own (u, v).  One sample: the shading
    point itself (more would average UVs jittered within the texel)."""
    layer = obj.data.uv_layers.active.name

    def uv_of(tree):
        node = tree.nodes.new("ShaderNodeUVMap")
        node.uv_map = layer
        return node.outputs["UV"]

    shaded, _ = bake_emission(obj, uv_of, resolution, samples=1, _centres_only=False)
    u, v = texel_uv(resolution)
    w, h = _size(resolution)
    tol = CENTRE_TOL / max(w, h)
    return (np.abs(shaded[..., 0] - u) <= tol) & (np.abs(shaded[..., 1] - v) <= tol)


__all__ = ["grid_object", "texel_uv", "new_material", "bake_emission"]
