"""EEVEE (and the viewport's Material Preview) read at most 15 mesh attributes per material
(Blender's GPU_ATTR_MAX): a material asking for more is drawn magenta.  Every material the add-on
makes is counted here, by walking its node tree and the groups it uses for the nodes that read a
mesh attribute, and counting distinct names."""

from __future__ import annotations

import pytest

bpy = pytest.importorskip("bpy")

from .test_adaptive_twin import add_camera  # noqa: E402

GPU_ATTR_MAX = 15  # Blender's source/blender/gpu/GPU_material.hh (4.2 .. 5.3)
DEFAULT_UV = "UVMap"  # an empty UV map name reads the active one: the teapot's only UV map


def _linked(node, name):
    sock = node.outputs.get(name)
    return sock is not None and sock.is_linked


def attributes_read(tree, seen=None) -> set[str]:
    """Distinct mesh attributes the nodes of ``tree`` (and, recursively, of the groups it uses)
    ask the GPU for: Attribute (geometry), UV Map, Color Attribute, Normal Map and Tangent (a UV
    map's tangents are one more), Texture Coordinate's UV and Generated (orco)."""
    seen = set() if seen is None else seen
    names = set()
    for node in tree.nodes:
        idname = node.bl_idname
        if idname == "ShaderNodeGroup" and node.node_tree is not None:
            if node.node_tree.name_full not in seen:
                seen.add(node.node_tree.name_full)
                names |= attributes_read(node.node_tree, seen)
        elif idname == "ShaderNodeAttribute" and node.attribute_type == "GEOMETRY":
            names.add(node.attribute_name)
        elif idname == "ShaderNodeUVMap":
            names.add(node.uv_map or DEFAULT_UV)
        elif idname == "ShaderNodeVertexColor":
            names.add(f"color:{node.layer_name}")
        elif idname == "ShaderNodeNormalMap" and node.space == "TANGENT":
            uv = node.uv_map or DEFAULT_UV
            names |= {uv, f"tangent:{uv}"}
        elif idname == "ShaderNodeTangent":
            if node.direction_type == "UV_MAP":
                uv = node.uv_map or DEFAULT_UV
                names |= {uv, f"tangent:{uv}"}
            else:
                names.add("orco")
        elif idname == "ShaderNodeTexCoord":
            if _linked(node, "UV"):
                names.add(DEFAULT_UV)
            if _linked(node, "Generated"):
                names.add("orco")
    return names


def test_the_counter_sees_a_group_inside_a_group(clean_scene):
    """The counter itself: names inside nested groups, a UV Map node's, no duplicates."""
    inner = bpy.data.node_groups.new("inner", "ShaderNodeTree")
    for name in ("a", "b"):
        node = inner.nodes.new("ShaderNodeAttribute")
        node.attribute_name = name
    outer = bpy.data.node_groups.new("outer", "ShaderNodeTree")
    outer.nodes.new("ShaderNodeGroup").node_tree = inner
    outer.nodes.new("ShaderNodeUVMap").uv_map = "UVMap"
    node = outer.nodes.new("ShaderNodeAttribute")
    node.attribute_name = "a"
    assert attributes_read(outer) == {"a", "b", "UVMap"}


def _made_materials():
    return [m for m in bpy.data.materials if m.node_tree is not None and m.get("analytic_bump_method")]


def _check(materials):
    assert materials
    counts = {m.name: sorted(attributes_read(m.node_tree)) for m in materials}
    for name, read in counts.items():
        assert len(read) <= GPU_ATTR_MAX, f"{name} reads {len(read)} attributes: {read}"


@pytest.mark.parametrize("frame", ["MESH", "PATCH"])
@pytest.mark.parametrize("bump_model", ["FIRST_ORDER", "EXACT"])
def test_bump_material_fits_eevee(clean_scene, frame, bump_model):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", frame=frame,
                                                   bump_model=bump_model) == {"FINISHED"}
    _check(_made_materials())


@pytest.mark.parametrize("resolution_mode", ["UNIFORM", "ADAPTIVE"])
@pytest.mark.parametrize("shading", ["MESH", "ANALYTIC"])
def test_twin_materials_fit_eevee(clean_scene, shading, resolution_mode):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", frame="PATCH") == {"FINISHED"}
    extra = {"resolution": 3}
    if resolution_mode == "ADAPTIVE":
        add_camera(clean_scene)
        extra = {"pixel_size": 12.0}
    assert bpy.ops.analytic_bump.add_displaced_twin(shading=shading, resolution_mode=resolution_mode,
                                                    **extra) == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    materials = {m for m in _made_materials()} | {s.material for s in twin.material_slots if s.material}
    _check(sorted(materials, key=lambda m: m.name))


def _make_legacy(pf, ob):
    """Turn ``ob``'s packed control points and AB Patch Frame group into the unpacked ones of a
    file saved before the packing; returns the packed values (faces, 12, 4)."""
    import numpy as np

    mesh, faces = ob.data, len(ob.data.polygons)
    packed = np.empty((faces, 12, 4), np.float32)
    for k, name in enumerate(pf.CONTROL_POINT_NAMES):
        values = np.empty(faces * 4, np.float32)
        mesh.attributes[name].data.foreach_get("color", values)
        packed[:, k] = values.reshape(-1, 4)
        mesh.attributes.remove(mesh.attributes[name])
    nets = packed.reshape(faces, 4, 4, 3)
    for k, name in enumerate(pf.LEGACY_CONTROL_POINT_NAMES):
        mesh.attributes.new(name, "FLOAT_VECTOR", "FACE").data.foreach_set(
            "vector", np.ascontiguousarray(nets[:, k // 4, k % 4]).reshape(-1))
    node = ob.active_material.node_tree.nodes["AB Patch Frame"]
    legacy = node.node_tree.copy()
    reads = [n for n in legacy.nodes if n.bl_idname == "ShaderNodeAttribute"]
    for n, name in zip(reads, pf.LEGACY_CONTROL_POINT_NAMES):
        n.attribute_name = name
    node.node_tree = legacy
    return packed


def _check_upgraded(pf, ob, packed):
    import numpy as np

    mesh = ob.data
    assert not set(pf.LEGACY_CONTROL_POINT_NAMES) & set(mesh.attributes.keys())
    for k, name in enumerate(pf.CONTROL_POINT_NAMES):
        attr = mesh.attributes[name]
        assert (attr.domain, attr.data_type) == ("FACE", "FLOAT_COLOR")
        values = np.empty(len(mesh.polygons) * 4, np.float32)
        attr.data.foreach_get("color", values)
        assert np.array_equal(values.reshape(-1, 4), packed[:, k]), name
    read = attributes_read(ob.active_material.node_tree)
    assert set(pf.CONTROL_POINT_NAMES) <= read and not set(pf.LEGACY_CONTROL_POINT_NAMES) & read
    assert len(read) <= GPU_ATTR_MAX


def test_unpacked_control_points_are_upgraded_by_a_sync(clean_scene, addon):
    """A teapot appended from such a file (no load_post): the next sync of its settings upgrades
    its mesh, and rebuilds its material on today's group."""
    import importlib

    pf = importlib.import_module(f"{addon.__name__}.core.patch_frame")
    sync = importlib.import_module(f"{addon.__name__}.bump.sync")
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", frame="PATCH") == {"FINISHED"}
    packed = _make_legacy(pf, ob)
    assert sync.sync(ob) == ""
    _check_upgraded(pf, ob, packed)


def test_a_file_with_unpacked_control_points_is_upgraded_on_load(clean_scene, addon, tmp_path):
    """A file saved before the packing (16 FLOAT_VECTOR face attributes patch_cp_ij, an AB Patch
    Frame group reading them): on load the mesh holds the same floats packed, the old names are
    gone, and the material reads the packed ones (not nothing: that would shade wrongly)."""
    import importlib

    pf = importlib.import_module(f"{addon.__name__}.core.patch_frame")
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", frame="PATCH") == {"FINISHED"}
    packed = _make_legacy(pf, ob)
    path, name = str(tmp_path / "legacy.blend"), ob.name
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    _check_upgraded(pf, bpy.data.objects[name], packed)
