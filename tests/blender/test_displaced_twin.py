"""The displaced twin (AB Displace, Geometry Nodes) against numpy p + h n, and its link to the
bump material's settings."""

from __future__ import annotations


import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, height="core.height", bump="core.bump", teapot="core.teapot", sync="bump.sync", material="bump.material")


def teapot_with_twin(resolution=16, twin_resolution=24, size=1.0, **settings):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=resolution, size=size) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(**settings) == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=twin_resolution) == {"FINISHED"}
    twin = bpy.context.active_object if bpy.context.active_object != ob else None
    twin = twin or next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    return ob, twin


def evaluated(ob):
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ob.evaluated_get(dg)
    mesh = ev.to_mesh()
    n = len(mesh.vertices)
    pos = np.empty(n * 3, np.float32)
    mesh.vertices.foreach_get("co", pos)
    uv = np.empty(n * 2, np.float32)
    mesh.attributes["patch_uv"].data.foreach_get("vector", uv)
    normals = np.empty(n * 3, np.float32)
    mesh.vertex_normals.foreach_get("vector", normals) if hasattr(mesh, "vertex_normals") else None
    custom = mesh.attributes.get("custom_normal") is not None
    ev.to_mesh_clear()
    return pos.reshape(-1, 3).astype(np.float64), uv.reshape(-1, 2).astype(np.float64), normals.reshape(-1, 3), custom


def vertex_patches(resolution, patches=32):
    return np.repeat(np.arange(patches), (resolution + 1) ** 2)


@pytest.mark.parametrize("pattern", ["WAVES", "SCALES", "ROUGH"])
def test_displaced_mesh_equals_numpy_p_plus_h_n(clean_scene, ab, pattern):
    N = 23  # not a divisor-friendly count: ROUGH's noise is 0 on its lattice, which N = 24 hits
    ob, twin = teapot_with_twin(twin_resolution=N, pattern=pattern, amplitude=0.05, pole_fade=0.1)
    pos, uv, _, _ = evaluated(twin)
    k = vertex_patches(N)
    hs = ab.sync.height_settings(ob)
    d = ab.teapot.evaluate_points(k, uv[:, 0], uv[:, 1])
    pole = np.array([ab.teapot.pole_axis(i) for i in range(32)])[k]
    h = ab.height.evaluate(hs, uv, pole)[0]
    expect = ab.bump.displaced_position(d, h)
    err = np.abs(pos - expect).max()
    assert err <= 1e-5 * ab.teapot.size(), err
    assert np.abs(h).max() > 0.01  # it did move


def test_twin_follows_the_settings(clean_scene, ab):
    ob, twin = teapot_with_twin(pattern="WAVES", amplitude=0.02)
    before, _, _, _ = evaluated(twin)
    ob.analytic_bump.amplitude = 0.06  # one source of truth: the object's settings
    after, _, _, _ = evaluated(twin)
    assert np.abs(after - before).max() > 0.01
    node = ob.data.materials[0].node_tree.nodes[ab.material.HEIGHT_NODE]
    assert node.inputs["Amplitude"].default_value == pytest.approx(0.06)
    ob.analytic_bump.pattern = "DIMPLES"
    assert twin.modifiers["AB Displace"].node_group.name.endswith("Dimples")
    assert node.node_tree.name.endswith("Dimples")


def test_twin_is_shaded_with_its_own_normals(clean_scene, ab):
    ob, twin = teapot_with_twin(pattern="SCALES", amplitude=0.05)
    _, _, _, custom = evaluated(twin)
    assert not custom  # the exact normals of p no longer apply to p + h n


def test_twin_seams_stay_closed_where_the_pattern_joins(clean_scene, ab):
    """Waves with L = 8 I join across every shared patch edge (seam report: 0), so the
    displaced patches still meet there."""
    N = 16
    ob, twin = teapot_with_twin(twin_resolution=N, pattern="WAVES", amplitude=0.05, matrix=(8.0, 0.0, 0.0, 8.0))
    pos, uv, _, _ = evaluated(twin)
    grid = pos.reshape(32, N + 1, N + 1, 3)
    edge = {"u0": lambda g: g[:, 0], "u1": lambda g: g[:, -1], "v0": lambda g: g[0, :], "v1": lambda g: g[-1, :]}
    worst = 0.0
    for ka, ea, kb, eb, rev in ab.teapot.shared_edges():
        a, b = edge[ea](grid[ka]), edge[eb](grid[kb])
        worst = max(worst, np.abs(a - (b[::-1] if rev else b)).max())
    assert worst <= 1e-5 * ab.teapot.size(), worst


def test_twin_needs_a_teapot(clean_scene, ab):
    bpy.ops.mesh.primitive_cube_add()
    with pytest.raises(RuntimeError, match="not a Bézier teapot"):
        bpy.ops.analytic_bump.add_displaced_twin()


def test_twin_again_reuses_the_twin(clean_scene, ab):
    ob, twin = teapot_with_twin(twin_resolution=8)
    bpy.context.view_layer.objects.active = ob
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=12) == {"FINISHED"}
    twins = [o for o in bpy.data.objects if o.analytic_bump.source == ob]
    assert twins == [twin]
    assert len(twin.data.vertices) == 32 * 13 * 13
    assert not [m for m in bpy.data.meshes if m.users == 0]


def test_undo_of_material_and_twin(clean_scene, ab):
    """Each step undoes on its own, as from the UI (operators called with an undo push)."""
    bpy.ops.ed.undo_push(message="start")  # headless Blender starts without an undo stack
    assert bpy.ops.mesh.primitive_bezier_teapot_add("EXEC_DEFAULT", True, resolution=4) == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_bump_material("EXEC_DEFAULT", True, pattern="SCALES") == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin("EXEC_DEFAULT", True, resolution=6) == {"FINISHED"}
    assert len(bpy.data.objects) == 2
    assert bpy.ops.ed.undo() == {"FINISHED"}  # the twin goes
    assert [o.name for o in bpy.data.objects] == ["Teapot"]
    ob = bpy.data.objects["Teapot"]
    assert ob.analytic_bump.material is not None and ob.analytic_bump.pattern == "SCALES"
    assert bpy.ops.ed.undo() == {"FINISHED"}  # the material goes
    ob = bpy.data.objects["Teapot"]
    assert ob.analytic_bump.material is None and len(ob.data.materials) == 0
    assert bpy.ops.ed.redo() == {"FINISHED"}
    assert bpy.data.objects["Teapot"].analytic_bump.material is not None
