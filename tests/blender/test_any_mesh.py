"""Any UV-mapped mesh: Prepare Mesh (analytic_bump.prepare_mesh), then the bump, the twin and
their refusals, on real Blender; the UV sphere against its closed form (tests/blender/sphere.py)."""

from __future__ import annotations

import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402

from . import sphere  # noqa: E402

PREPARED = ("dp_du", "dp_dv", "dn_du", "dn_dv", "patch_normal")


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, height="core.height", bump="core.bump", mesh_frames="core.mesh_frames",
                         material="bump.material", sync="bump.sync", properties="bump.properties",
                         prepare="bump.prepare", mesh_twin="bump.mesh_twin", twin="bump.twin",
                         stage="studio.stage", compat="studio.compat", run="compare.run",
                         panel="ui.panel")


def vectors(mesh, name):
    attr = mesh.attributes[name]
    out = np.empty(len(attr.data) * 3, dtype=np.float32)
    attr.data.foreach_get("vector", out)
    return out.reshape(-1, 3)


def test_sphere_at_64_segments_meets_the_target_and_beats_the_bump_node(clean_scene, ab):
    """docs/any_mesh.md's target at 64 x 32 away from the poles: median <= 0.25 deg, p99 <= 1 deg of the
    true sphere's first-order bump, and closer than the Bump node on the same height.  Measured
    (5.2.4 and 4.2.23 alike): analytic median 0.033, p99 0.116 deg; Bump node 0.134, 0.54 deg
    (4.2.23: 0.48, 0.91); the pattern tilts the true normal by 6.4 deg (median), 11.2 deg (max).
    The tighter bounds below are a margin over that: dp_du and dp_dv swapped fails them at a
    median of 8.4 deg."""
    ob = sphere.add_sphere(64)
    hs = sphere.shade(ab, ob)
    analytic, tilt = sphere.angles(ab, ob, hs, "ANALYTIC")
    node, _ = sphere.angles(ab, ob, hs, "BUMP_NODE")
    a, b, t = sphere.stats(analytic), sphere.stats(node), sphere.stats(tilt)
    assert a["texels"] > 0.55 * sphere.BAKE_SIZE[0] * sphere.BAKE_SIZE[1]
    assert 5.0 <= t["median"] and t["max"] <= 12.0, t  # the pattern tilts the normal by 5-12 deg
    assert a["median"] <= 0.25 and a["p99"] <= 1.0, a  # docs/any_mesh.md's target
    assert a["median"] <= 0.06 and a["p99"] <= 0.25, a  # measured 0.033 / 0.116
    assert a["median"] < b["median"] and a["p99"] < b["p99"], (a, b)


def test_prepare_writes_corner_frames_and_keeps_the_users_uv_map(clean_scene, ab):
    ob = sphere.add_sphere(16)
    mesh = ob.data
    mesh.uv_layers["UVMap"].name = "Mine"
    before = np.empty(len(mesh.loops) * 2, dtype=np.float32)
    mesh.uv_layers["Mine"].data.foreach_get("uv", before)
    assert bpy.ops.analytic_bump.prepare_mesh() == {"FINISHED"}
    assert mesh.uv_layers.active.name == "Mine" and "UVMap" in mesh.uv_layers
    copied = np.empty_like(before)
    mesh.uv_layers["UVMap"].data.foreach_get("uv", copied)
    assert np.array_equal(copied, before)
    for name in PREPARED:
        attr = mesh.attributes[name]
        assert (attr.domain, attr.data_type) == ("CORNER", "FLOAT_VECTOR"), name
        assert np.isfinite(vectors(mesh, name)).all()
    assert mesh.attributes["patch_index"].domain == "FACE"
    assert ab.material.missing_attributes(mesh) == []
    assert ab.material.missing_attributes(mesh, bump_model="EXACT") == []
    # dp/du against the closed form, seam column u = 0 | 1 included (pooled across the wrap:
    # core.mesh_frames.frame_groups)
    uv = before.reshape(-1, 2).astype(np.float64)
    band = np.abs(uv[:, 1] - 0.5) < 0.3
    exact = ab.mesh_frames.uv_sphere_frame(uv[band, 0], uv[band, 1])
    rel = np.linalg.norm(vectors(mesh, "dp_du")[band] - exact["dp_du"], axis=1) / np.linalg.norm(exact["dp_du"], axis=1)
    assert rel.max() < 0.08  # measured 0.061 at 16 x 8 (0.20 at the seam if it were split)


def test_a_mesh_without_uvs_is_refused_unchanged(clean_scene, ab):
    bpy.ops.mesh.primitive_cube_add()
    ob = bpy.context.active_object
    while ob.data.uv_layers:
        ob.data.uv_layers.remove(ob.data.uv_layers[0])
    names = set(ob.data.attributes.keys())
    with pytest.raises(RuntimeError, match="no UV map"):
        bpy.ops.analytic_bump.prepare_mesh()
    assert set(ob.data.attributes.keys()) == names and not ab.prepare.is_prepared(ob.data)
    with pytest.raises(RuntimeError, match="Prepare Mesh first"):
        bpy.ops.analytic_bump.add_bump_material()


def test_an_inactive_uvmap_and_a_teapot_are_refused(clean_scene, ab):
    ob = sphere.add_sphere(8)
    mine = ob.data.uv_layers.new(name="Mine")
    ob.data.uv_layers.active = mine
    with pytest.raises(RuntimeError, match="not the active one"):
        bpy.ops.analytic_bump.prepare_mesh()
    assert "dp_du" not in ob.data.attributes
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    with pytest.raises(RuntimeError, match="Bézier patch mesh"):
        bpy.ops.analytic_bump.prepare_mesh()


def test_patch_frame_and_adaptive_twin_are_refused_on_a_prepared_mesh(clean_scene, ab):
    ob = sphere.add_sphere(8)
    assert bpy.ops.analytic_bump.prepare_mesh() == {"FINISHED"}
    with pytest.raises(RuntimeError, match="Patch frame needs their control points"):
        bpy.ops.analytic_bump.add_bump_material(frame="PATCH")
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    with pytest.raises(RuntimeError, match="Adaptive resolution"):
        bpy.ops.analytic_bump.add_displaced_twin(resolution_mode="ADAPTIVE")
    assert ab.sync.twins_of(ob) == []


def test_the_twin_moves_each_point_by_h_n(clean_scene, ab):
    """The twin's evaluated points, with and without AB Displace: apart by h(patch_uv) times the
    unit interpolated normal, on a subdivided copy split at the UV seams."""
    ob = sphere.add_sphere(16)
    hs = sphere.shade(ab, ob)
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=3) == {"FINISHED"}
    twin = ab.sync.twins_of(ob)[0]
    assert [m.name for m in twin.modifiers] == [ab.mesh_twin.SUBDIVIDE_MODIFIER, ab.sync.MODIFIER_NAME]
    assert ab.twin.build_settings(twin)["resolution"] == 4  # 3 rounded up to a power of two

    def evaluated():
        dg = bpy.context.evaluated_depsgraph_get()
        me = twin.evaluated_get(dg).data
        co = np.empty(len(me.vertices) * 3, dtype=np.float32)
        me.vertices.foreach_get("co", co)
        uv = np.empty(len(me.vertices) * 2, dtype=np.float32)
        me.attributes["patch_uv"].data.foreach_get("vector", uv)
        return co.reshape(-1, 3), uv.reshape(-1, 2), vectors(me, "patch_normal"), len(me.polygons)

    moved, uv, normal, faces = evaluated()
    assert faces == 4 * sum(p.loop_total for p in ob.data.polygons)  # level 2: n-gon -> n quads, x4
    twin.modifiers[ab.sync.MODIFIER_NAME].show_viewport = False
    base, _, _, _ = evaluated()
    h, _, _ = ab.height.evaluate(hs, uv.astype(np.float64))
    n = normal / np.linalg.norm(normal, axis=1, keepdims=True)
    assert np.isfinite(moved).all()
    # measured 4.5e-8 (float32 positions)
    assert np.abs(moved - (base + h[:, None] * n)).max() < 1e-6
    assert np.abs(h).max() > 0.01


def _render_exr(ab, scene, path):
    ab.stage.set_output(scene, 64, 48)
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.cycles.samples = 4
    ab.stage.render_still(scene, path)
    img = bpy.data.images.load(path, check_existing=False)
    try:
        buf = np.empty(img.size[0] * img.size[1] * 4, dtype=np.float32)
        img.pixels.foreach_get(buf)
    finally:
        bpy.data.images.remove(img)
    return buf.reshape(48, 64, 4)


@pytest.mark.slow
def _subdivided_cube():
    """The default cube, each face cut 4 x 4 (its edges' corner normals 45 deg apart)."""
    bpy.ops.mesh.primitive_cube_add()
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.mesh.subdivide(number_cuts=3)
    bpy.ops.object.mode_set(mode="OBJECT")


@pytest.mark.parametrize("shape", ["SUZANNE", "CUBE"])
def test_suzanne_and_a_subdivided_cube_take_bump_and_twin_without_nan(clean_scene, ab, shape, tmp_path):
    if shape == "SUZANNE":
        bpy.ops.mesh.primitive_monkey_add()
    else:
        _subdivided_cube()
    ob = bpy.context.active_object
    ob.data.polygons.foreach_set("use_smooth", [True] * len(ob.data.polygons))
    assert bpy.ops.analytic_bump.prepare_mesh() == {"FINISHED"}
    for name in PREPARED:
        assert np.isfinite(vectors(ob.data, name)).all(), name
    assert bpy.ops.analytic_bump.add_bump_material(pattern="DIMPLES", amplitude=0.02,
                                                   matrix=(4.0, 0.0, 0.0, 4.0)) == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_bump_material(bump_model="EXACT") == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=4) == {"FINISHED"}
    analytic = ab.twin.make_twin(ob, 4, shading="ANALYTIC", new=True)
    assert analytic.data.materials[0].node_tree.nodes.get(ab.material.PATCH_FRAME_NODE) is None
    dg = bpy.context.evaluated_depsgraph_get()
    for twin in ab.sync.twins_of(ob):
        me = twin.evaluated_get(dg).data
        co = np.empty(len(me.vertices) * 3, dtype=np.float32)
        me.vertices.foreach_get("co", co)
        assert np.isfinite(co).all() and len(me.polygons) > 8 * len(ob.data.polygons)
    scene = clean_scene
    ab.stage.add_camera(scene, [ob] + ab.sync.twins_of(ob))
    ab.stage.add_lights(scene)
    pixels = _render_exr(ab, scene, os.path.join(str(tmp_path), "render.exr"))
    assert np.isfinite(pixels).all()
    assert pixels[..., :3].max() > 0.05  # something was lit


@pytest.mark.slow
def test_the_comparison_runs_on_a_prepared_mesh(clean_scene, ab, tmp_path):
    """compare.run on an object of the file (a UV sphere, prepared by the run): every pixel
    measured against the exact normal of p + h n on the mesh's own frame.  Measured at 256 x 64
    (5.2.4): exact bump median 5e-6 deg, p95 0.039; first order p95 0.146; Bump node p95 7.4;
    no NaN.  A reference that skips projecting the frame onto n's plane: exact median 0.030."""
    run = ab.run
    sphere.add_sphere(64).name = "Ball"
    hs = ab.height.HeightSettings(pattern="DIMPLES", amplitude=0.01, matrix=(6.0, 0.0, 0.0, 6.0))
    options = run.Options(out_dir=str(tmp_path), settings=hs, twin_resolution=2, width=256, height=64, samples=1,
                          methods=("bump", "bump_exact", "displacement", "bump_node"), template="Ball")
    metrics = run.run(options, progress=lambda *_: None)
    m = metrics["methods"]
    assert all(e["nan_pixels"] == 0 and e["pixels"] > 300 for e in m.values()), m
    assert m["bump_exact"]["angle_deg"]["median"] < 0.005 and m["bump_exact"]["angle_deg"]["p95"] < 0.06, m
    assert m["bump"]["angle_deg"]["p95"] < m["bump_node"]["angle_deg"]["p95"], m
    assert metrics["mesh"]["object"] == "Ball" and "seams" not in metrics
    assert ab.prepare.is_prepared(bpy.data.objects["Ball"].data)



def _compare_script(*args):
    import subprocess
    import sys

    from ..conftest import REPO

    r = subprocess.run([sys.executable, str(REPO / "scripts" / "compare.py"), *args], capture_output=True, text=True,
                       timeout=600, cwd=str(REPO))
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert lines and "Traceback" not in r.stderr, r.stdout + r.stderr
    return r.returncode, lines[-1]


@pytest.mark.parametrize("args,message", [(["--object", "Suzanne"], "go together"),
                                          (["--blend", "x.blend"], "go together"),
                                          (["--object", "Suzanne", "--blend", "missing.blend"], "not a .blend file")])
def test_compare_object_options_are_checked(args, message, tmp_path):
    code, line = _compare_script("--out", str(tmp_path), *args)
    assert code == 2 and message in line, line


@pytest.mark.slow
def test_compare_names_an_object_the_file_lacks(clean_scene, tmp_path):
    path = str(tmp_path / "one.blend")
    bpy.ops.mesh.primitive_cube_add()
    bpy.data.libraries.write(path, {bpy.context.active_object})
    code, line = _compare_script("--out", str(tmp_path), "--object", "Nobody", "--blend", path)
    assert code == 1 and "no object called 'Nobody'" in line, line


def test_the_users_own_material_is_kept_when_the_bump_takes_its_slot(clean_scene, ab):
    ob = sphere.add_sphere(8)
    mine = bpy.data.materials.new("Mine")
    ab.compat.node_tree(mine)  # a node material with its Principled BSDF, as a user's is (4.x: made so)
    ob.data.materials.append(mine)
    assert bpy.ops.analytic_bump.prepare_mesh() == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    # the bump goes into the user's own material (operators.add_bump_material.users_material),
    # as on a teapot: nothing of theirs is replaced
    assert ob.data.materials[0] == ob.analytic_bump.material == mine
    assert ab.material.height_node(mine) is not None


def test_the_panel_offers_prepare_on_a_mesh_without_the_attributes(clean_scene, ab):
    ob = sphere.add_sphere(8)
    assert ab.panel.prepare_offer(ob.data) == ab.panel.PREPARE_NOTE
    assert bpy.ops.analytic_bump.prepare_mesh() == {"FINISHED"}
    assert ab.panel.prepare_offer(ob.data) == ab.panel.PREPARE_AGAIN
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    assert ab.panel.prepare_offer(bpy.context.active_object.data) is None


def test_the_exact_model_normalises_the_interpolated_normal(clean_scene, ab, tmp_path):
    """A smooth-shaded subdivided cube: between its corner normals (up to 45 deg apart at the
    edges) the interpolated n is up to 8 % short.  The exact model's a0 = n . (P_u x P_v) scales
    with |n|, so it must use a unit n.  Measured (the comparison at 256 x 64, Dimples 0.01, L = 6 I):
    exact bump p95 0.000 deg, max 0.001; with the interpolated n as it is, p95 1.1 deg, max 2.3."""
    _subdivided_cube()
    ob = bpy.context.active_object
    ob.data.polygons.foreach_set("use_smooth", [True] * len(ob.data.polygons))
    hs = ab.height.HeightSettings(pattern="DIMPLES", amplitude=0.01, matrix=(6.0, 0.0, 0.0, 6.0))
    options = ab.run.Options(out_dir=str(tmp_path), settings=hs, width=256, height=64, samples=1,
                             methods=("bump_exact",), template=ob.name)
    exact = ab.run.run(options, progress=lambda *_: None)["methods"]["bump_exact"]
    assert exact["nan_pixels"] == 0 and exact["pixels"] > 500
    assert exact["angle_deg"]["p95"] < 0.05 and exact["angle_deg"]["max"] < 0.2, exact
