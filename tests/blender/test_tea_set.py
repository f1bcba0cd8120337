"""Newell's teacup and teaspoon, and imported .bpt patches, in real Blender: the Add menu's
operator against float64 Bernstein sums of the data at every vertex (tests/patch_reference.py),
the import's refusals, the material, the twin and the comparison on a teacup, and Rebuild."""

import json

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .. import patch_reference  # noqa: E402

FREE_NORMALS = bpy.app.version >= (4, 5, 0)
# Float32 storage.  Measured at N = 6 (5.2.4, cup / spoon): positions 1.5e-8 / 3.7e-8 of the
# size, dp_du and dp_dv 1.3e-7 / 2.0e-7 relative, corner normals 6e-6 / 1.1e-5 degrees, dn_du and
# dn_dv 1.8e-7 / 3.0e-7; corner normals on 4.2.23 (custom normals stored compressed) 0.064 / 0.146
# degrees.
# The targets docs/tea_set.md states:
POSITION_RTOL = 1e-5  # of the model's size
DERIVATIVE_RTOL = 1e-4  # of the vector's length
CORNER_NORMAL_DEG = 0.5
# Vertices where |p_u x p_v| < this fraction of the patch's scale squared are left out of the
# normal checks: the spoon's handle end, where p_v vanishes at seven points (the normal there is
# a one-sided limit; tests/core/test_tea_set.py).
DEGENERATE = 1e-3


@pytest.fixture(scope="module")
def m(addon):
    from .conftest import addon_modules

    return addon_modules(addon, build="mesh.build", tea_set="core.tea_set", bpt="core.bpt", twin="bump.twin",
                         run="compare.run", height="core.height", sync="bump.sync", bump="core.bump",
                         adaptive="mesh.adaptive", topo="core.adaptive_topology", seams="core.seams")


def read(mesh):
    nv, nc, nf = len(mesh.vertices), len(mesh.loops), len(mesh.polygons)

    def get(coll, prop, shape, dtype=np.float32):
        out = np.empty(int(np.prod(shape)), dtype=dtype)
        coll.foreach_get(prop, out)
        return out.reshape(shape).astype(np.float64) if dtype == np.float32 else out.reshape(shape)

    d = {"position": get(mesh.vertices, "co", (nv, 3)),
         "corner_verts": get(mesh.loops, "vertex_index", (nc,), np.int32),
         "loop_start": get(mesh.polygons, "loop_start", (nf,), np.int32),
         "loop_total": get(mesh.polygons, "loop_total", (nf,), np.int32),
         "uv": get(mesh.uv_layers["UVMap"].data, "uv", (nc, 2)),
         "corner_normals": get(mesh.corner_normals, "vector", (nc, 3)),
         "patch_index": get(mesh.attributes["patch_index"].data, "value", (nf,), np.int32)}
    for name, width in (("dp_du", 3), ("dp_dv", 3), ("dn_du", 3), ("dn_dv", 3), ("patch_normal", 3),
                        ("patch_uv", 2), ("pole_axis", 3)):
        d[name] = get(mesh.attributes[name].data, "vector", (nv, width))
    return d


def vertex_patches(d):
    """Each vertex's patch, from the faces' patch_index (every vertex is on a face)."""
    face_of_corner = np.repeat(np.arange(len(d["loop_start"])), d["loop_total"])
    out = np.full(len(d["position"]), -1)
    out[d["corner_verts"]] = d["patch_index"][face_of_corner]
    assert (out >= 0).all()
    return out


def oriented_nets(model, tea_set):
    """The file's nets, transposed where the product's are (asserting nothing else differs)."""
    raw = patch_reference.file_nets(model)
    P = tea_set.patch_set(model).patches()
    out = []
    for r, p in zip(raw, P):
        assert np.array_equal(p, r) or np.array_equal(p, r.transpose(1, 0, 2))
        out.append(p.copy() if np.array_equal(p, r) else r.transpose(1, 0, 2))
    return np.array(out)


def angle_deg(a, b):
    """Angles between rows of a and b, by atan2 (arccos of a float32 dot product floors at 0.016 degrees)."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1)))


def check_against_reference(mesh, nets, size, measured=None):
    """Every vertex's position, dp_du, dp_dv, normal, dn_du, dn_dv and every corner's UV and
    normal against the Bernstein sums of ``nets`` at the vertex's own (patch, u, v)."""
    d = read(mesh)
    patch = vertex_patches(d)
    u, v = d["patch_uv"][:, 0], d["patch_uv"][:, 1]
    ref = {k: np.empty((len(u), 3)) for k in ("position", "dp_du", "dp_dv", "n", "n_u", "n_v")}
    good = np.zeros(len(u), dtype=bool)
    P = nets.reshape(len(nets), -1, 3)
    extent = np.linalg.norm(P.reshape(-1, 3).max(0) - P.reshape(-1, 3).min(0))
    for k in np.unique(patch):
        sel = patch == k
        r = patch_reference.reference(nets[k], u[sel], v[sel])
        n, n_u, n_v, length = patch_reference.normal_and_derivatives(r)
        scale = np.linalg.norm(P[k].max(0) - P[k].min(0))
        good[sel] = length > DEGENERATE * scale ** 2
        for key, val in (("position", r["position"]), ("dp_du", r["dp_du"]), ("dp_dv", r["dp_dv"]),
                         ("n", n), ("n_u", n_u), ("n_v", n_v)):
            ref[key][sel] = val
    err = {"position": np.abs(d["position"] - size * ref["position"]).max() / (size * extent)}
    for key in ("dp_du", "dp_dv"):
        length = np.linalg.norm(ref[key], axis=1) * size
        rel = np.linalg.norm(d[key] - size * ref[key], axis=1) / np.maximum(length, 1e-3 * size * extent)
        err[key] = rel.max()
    err["corner_normal_deg"] = angle_deg(d["corner_normals"], ref["n"][d["corner_verts"]])[good[d["corner_verts"]]].max()
    err["patch_normal_deg"] = angle_deg(d["patch_normal"], ref["n"])[good].max()
    for key, name in (("n_u", "dn_du"), ("n_v", "dn_dv")):  # unchanged by the size
        scale = np.maximum(np.linalg.norm(ref[key], axis=1), 1.0)
        err[name] = (np.linalg.norm(d[name] - ref[key], axis=1) / scale)[good].max()
    if measured is not None:
        measured.update(err)
    assert err["position"] <= POSITION_RTOL, err
    assert err["dp_du"] <= DERIVATIVE_RTOL and err["dp_dv"] <= DERIVATIVE_RTOL, err
    assert err["corner_normal_deg"] <= CORNER_NORMAL_DEG and err["patch_normal_deg"] <= CORNER_NORMAL_DEG, err
    assert err["dn_du"] <= 1e-5 and err["dn_dv"] <= 1e-5, err  # relative to max(|n_u|, 1)
    np.testing.assert_allclose(d["uv"], d["patch_uv"][d["corner_verts"]], atol=1e-6)
    np.testing.assert_array_equal(d["pole_axis"], np.tile([0.0, 0.0, 1.0], (len(u), 1)))
    for name, a in d.items():
        assert np.isfinite(a).all(), name
    assert mesh.validate(verbose=True) is False
    return d


@pytest.mark.parametrize("model,size", [("TEACUP", 1.0), ("TEASPOON", 2.5)])
def test_add_menu_model_matches_the_data(clean_scene, m, model, size):
    assert bpy.ops.mesh.primitive_bezier_patches_add(model=model, resolution=6, size=size) == {"FINISHED"}
    ob = bpy.context.active_object
    assert ob.name == m.tea_set.LABELS[model]
    mesh = ob.data
    assert mesh[m.build.MODEL_KEY] == model
    assert m.build.patch_set_of(mesh) is m.tea_set.patch_set(model)
    count = len(m.tea_set.patch_set(model))
    assert len(mesh.vertices) == count * 49 and len(mesh.polygons) == count * 36
    measured = {}
    d = check_against_reference(mesh, oriented_nets(model, m.tea_set), size, measured)
    if model == "TEACUP":  # the inner wall (patches 8-11) faces the cavity, the outer (4-7) away
        patch = vertex_patches(d)
        radial = np.sum(d["position"][:, :2] * d["patch_normal"][:, :2], axis=1)
        assert (radial[np.isin(patch, (8, 9, 10, 11))] < 0).all()
        assert (radial[np.isin(patch, (4, 5, 6, 7))] > 0).all()
    print(f"[measured] {model}", {k: float(f"{x:.3g}") for k, x in measured.items()})


def test_the_teapot_through_the_new_operator_is_the_teapot(clean_scene, m):
    assert bpy.ops.mesh.primitive_bezier_patches_add(model="TEAPOT", resolution=3) == {"FINISHED"}
    a = bpy.context.active_object.data
    b = m.build.teapot_mesh(3)
    pa, pb = (np.empty(len(x.vertices) * 3, dtype=np.float32) for x in (a, b))
    a.vertices.foreach_get("co", pa)
    b.vertices.foreach_get("co", pb)
    assert np.array_equal(pa, pb) and a[m.build.MODEL_KEY] == "TEAPOT"


def test_menus_offer_the_tea_set_and_the_import(addon):
    add = bpy.types.VIEW3D_MT_mesh_add
    imp = bpy.types.TOPBAR_MT_file_import
    names = [f.__name__ for f in add._dyn_ui_initialize()] + [f.__name__ for f in imp._dyn_ui_initialize()]
    assert "menu_add" in names and "menu_import" in names


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_import_reads_a_bpt_file(clean_scene, m, tmp_path):
    nets = patch_reference.file_nets("TEASPOON")
    path = write(tmp_path, "spoon.bpt", m.bpt.format_patches(nets))
    assert bpy.ops.import_mesh.bezier_patches(filepath=path, resolution=6, size=2.0) == {"FINISHED"}
    ob = bpy.context.active_object
    assert ob.name == "spoon" and ob.data[m.build.MODEL_KEY] == m.tea_set.IMPORTED
    ps = m.build.patch_set_of(ob.data)
    assert np.array_equal(ps.patches(), m.tea_set.patch_set("TEASPOON").patches())  # oriented alike
    check_against_reference(ob.data, oriented_nets("TEASPOON", m.tea_set), 2.0)
    # The nets recorded on the mesh survive a save and reload (a fresh session has no cache).
    blend = str(tmp_path / "spoon.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    m.tea_set._imported.clear()
    m.tea_set._recent_imports.clear()
    bpy.ops.wm.open_mainfile(filepath=blend)
    ob = bpy.data.objects["spoon"]
    assert np.array_equal(m.build.patch_set_of(ob.data).patches(), ps.patches())


def test_import_keeps_the_files_orientation_when_asked(clean_scene, m, tmp_path):
    nets = patch_reference.file_nets("TEACUP")
    flipped = np.array([n.transpose(1, 0, 2) if k % 3 == 0 else n for k, n in enumerate(nets)])
    path = write(tmp_path, "cup.bpt", m.bpt.format_patches(flipped))
    assert bpy.ops.import_mesh.bezier_patches(filepath=path, resolution=2) == {"FINISHED"}
    fixed = m.build.patch_set_of(bpy.context.active_object.data).patches()
    assert np.array_equal(fixed, nets)  # every third patch swapped back
    assert bpy.ops.import_mesh.bezier_patches(filepath=path, resolution=2, orient=False) == {"FINISHED"}
    assert np.array_equal(m.build.patch_set_of(bpy.context.active_object.data).patches(), flipped)


GOOD = "1\n3 3\n" + "\n".join(f"{i % 4} {i // 4} {(i % 3) * 0.1}" for i in range(16)) + "\n"


@pytest.mark.parametrize("text,message", [
    ("", "empty"),
    (GOOD.replace("3 3", "2 2"), "line 2: .*only bicubic"),
    ("\n".join(GOOD.split("\n")[:10]), "ends after 8 of the 16"),
    (GOOD.replace("0 1 0.1", "0 1 nan", 1), "line 7: coordinate 'nan' is not a finite number"),
    ("2\n" + GOOD[2:], "ends before patch 2 of 2"),
    ("3 3\n", "expected the patch count"),
])
def test_bad_files_are_refused_and_leave_the_scene_unchanged(clean_scene, m, tmp_path, text, message):
    bpy.ops.mesh.primitive_cube_add()
    before = (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.context.scene.objects))
    path = write(tmp_path, "bad.bpt", text)
    with pytest.raises(RuntimeError, match=message):
        bpy.ops.import_mesh.bezier_patches(filepath=path)
    assert (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.context.scene.objects)) == before


def test_missing_and_binary_files_are_refused(clean_scene, tmp_path):
    with pytest.raises(RuntimeError, match="Cannot read"):
        bpy.ops.import_mesh.bezier_patches(filepath=str(tmp_path / "none.bpt"))
    (tmp_path / "bin.bpt").write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(RuntimeError, match="Cannot read"):
        bpy.ops.import_mesh.bezier_patches(filepath=str(tmp_path / "bin.bpt"))
    assert len(bpy.data.meshes) == 0


def test_material_and_twin_on_a_teacup(clean_scene, m):
    """The bump material takes the cup (no error); its twin is the cup's patches moved by
    p + h n, as numpy computes it from the cup's own patches (not the teapot's)."""
    assert bpy.ops.mesh.primitive_bezier_patches_add(model="TEACUP", resolution=4) == {"FINISHED"}
    cup = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", amplitude=0.02, frame="PATCH") == {"FINISHED"}
    assert cup.analytic_bump.error == ""
    N = 5
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=N) == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == cup)
    assert twin.data[m.build.MODEL_KEY] == "TEACUP"
    assert len(twin.data.vertices) == 26 * (N + 1) ** 2
    ev = twin.evaluated_get(bpy.context.evaluated_depsgraph_get())
    mesh = ev.to_mesh()
    pos = np.array([v.co[:] for v in mesh.vertices])
    uv = np.empty(len(mesh.vertices) * 2, np.float32)
    mesh.attributes["patch_uv"].data.foreach_get("vector", uv)
    ev.to_mesh_clear()
    uv = uv.reshape(-1, 2).astype(np.float64)
    k = np.repeat(np.arange(26), (N + 1) ** 2)
    ps = m.tea_set.patch_set("TEACUP")
    d = ps.evaluate_points(k, uv[:, 0], uv[:, 1])
    h = m.height.evaluate(m.sync.height_settings(cup), uv, ps.pole_axes()[k])[0]
    expect = m.bump.displaced_position(d, h)
    assert np.abs(pos - expect).max() <= 1e-5 * ps.size()
    assert np.abs(h).max() > 0.01  # it did move


def test_adaptive_twin_of_a_teacup_is_closed_and_stored(clean_scene, m):
    """The planner takes the cup's patches: the adaptive twin is the cup's (its record, its 26
    patches), closed after displacement across the 42 shared edges where the cup is smooth,
    although rates differ along them (Dimples at L = 2 I join there: core.seams), and its stored
    plan reads back for the cup.  Along the 4 creased edges (outer wall / foot, 121 degrees:
    core.seams.crease_angles) p + h n opens, as it must, by at most |h| |n_a - n_b| <= 2 |h|."""
    from .test_adaptive_twin import add_camera, evaluated_mesh

    add_camera(clean_scene, location=(0.0, -6.0, 3.0), target=(0.0, 0.0, 0.4))
    assert bpy.ops.mesh.primitive_bezier_patches_add(model="TEACUP", resolution=4) == {"FINISHED"}
    cup = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="DIMPLES", amplitude=0.02, matrix=(2.0, 0.0, 0.0, 2.0)) \
        == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution_mode="ADAPTIVE", pixel_size=2.0, spacing=0.0) \
        == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == cup)
    assert twin.data[m.build.MODEL_KEY] == "TEACUP"
    plan = m.adaptive.stored_plan(twin.data)
    assert plan is not None and plan.patch_set is m.tea_set.patch_set("TEACUP") and len(plan.patches) == 26
    assert plan.collapsed == (None,) * len(plan.rates)  # the cup has no poles (the teapot's would be read)
    topo = plan.topology()
    pos, _ = evaluated_mesh(twin)
    assert len(pos) == topo.vertex_count
    ps = m.tea_set.patch_set("TEACUP")
    creased = {(ka, ea, kb, eb) for ka, ea, kb, eb, angle in m.seams.crease_angles(ps) if angle > 1.0}
    assert len(creased) == 4
    worst, crease_gap, differing, smooth = 0.0, 0.0, 0, 0
    for ka, ea, kb, eb, rev in ps.shared_edges():
        a = m.topo.edge_vertices(topo, ka, ea)
        b = m.topo.edge_vertices(topo, kb, eb)
        assert len(a) == len(b), (ka, ea, kb, eb)
        b = b[::-1] if rev else b
        gap = float(np.abs(pos[a] - pos[b]).max())
        if (ka, ea, kb, eb) in creased:
            crease_gap = max(crease_gap, gap)
            continue
        smooth += 1
        worst = max(worst, gap)
        differing += len(np.unique(np.diff(topo.vertex_uv[a], axis=0).round(12), axis=0)) > 1
    assert smooth == 42
    assert worst <= 1e-5 * ps.size(), worst  # float32 positions of one surface point
    assert 0.0 < crease_gap <= 2 * 0.02 + 1e-5, crease_gap
    assert differing > 0 and len(np.unique(plan.rates)) > 2, plan.summary()


def test_rebuild_keeps_settings_material_and_twin(clean_scene, m):
    assert bpy.ops.mesh.primitive_bezier_patches_add(model="TEACUP", resolution=3) == {"FINISHED"}
    cup = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="TILES", amplitude=0.012) == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=2) == {"FINISHED"}
    bpy.context.view_layer.objects.active = cup
    mat = cup.data.materials[0]
    meshes = len(bpy.data.meshes)
    assert bpy.ops.analytic_bump.rebuild_patches(resolution=5) == {"FINISHED"}
    assert len(cup.data.vertices) == 26 * 36 and cup.data[m.build.PARAMETERS_KEY]["resolution"] == 5
    assert cup.data.materials[0] == mat and cup.analytic_bump.amplitude == pytest.approx(0.012)
    assert cup.data[m.build.MODEL_KEY] == "TEACUP" and len(bpy.data.meshes) == meshes  # the old mesh went
    check_against_reference(cup.data, oriented_nets("TEACUP", m.tea_set), 1.0)
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == cup)
    assert len(twin.data.vertices) == 26 * 9  # not rebuilt: the cup's geometry did not change
    # With no arguments: the object's own values kept.
    assert bpy.ops.analytic_bump.rebuild_patches() == {"FINISHED"}
    assert cup.data[m.build.PARAMETERS_KEY]["resolution"] == 5
    # A new size rebuilds the twin at its own resolution, at the new size.
    height = cup.dimensions.z
    assert bpy.ops.analytic_bump.rebuild_patches(size=2.0) == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == cup)
    assert len(twin.data.vertices) == 26 * 9 and float(twin.data[m.build.PARAMETERS_KEY]["size"]) == 2.0
    assert cup.dimensions.z == pytest.approx(2 * height, rel=1e-6)
    # Refused for a mesh whose record is unreadable (the mesh kept), and without a patch object.
    kept = cup.data
    kept[m.build.MODEL_KEY] = "MUG"
    with pytest.raises(RuntimeError, match="unknown patch set"):
        bpy.ops.analytic_bump.rebuild_patches(resolution=4)
    assert cup.data == kept and len(kept.vertices) == 26 * 36
    bpy.ops.mesh.primitive_cube_add()
    assert not bpy.ops.analytic_bump.rebuild_patches.poll()


def test_teapot_rebuild_changes_parts(clean_scene, m):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    pot = bpy.context.active_object
    assert bpy.ops.analytic_bump.rebuild_patches(parts={"LID", "BODY"}) == {"FINISHED"}
    assert sorted(pot.data[m.build.PARAMETERS_KEY]["parts"]) == ["BODY", "LID"]
    assert len(pot.data.polygons) == 16 * 4


@pytest.mark.slow
def test_comparison_on_a_teacup(clean_scene, m, tmp_path):
    assert bpy.ops.mesh.primitive_bezier_patches_add(model="TEACUP", resolution=4) == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_bump_material(pattern="TILES", amplitude=0.01) == {"FINISHED"}
    assert bpy.ops.analytic_bump.compare(out_dir=str(tmp_path), resolution=4, twin_resolution=8,
                                         width=128, height=48, samples=1) == {"FINISHED"}
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["mesh"]["model"] == "TEACUP"
    assert {"bump", "bump_node", "twin_adaptive"} <= set(saved["methods"])
    for method, entry in saved["methods"].items():
        assert entry["nan_pixels"] == 0 and entry["pixels"] > 50, method
    assert saved["seams"]["open_seams"] == 0


@pytest.mark.slow
def test_tea_set_script_renders_the_three_models(tmp_path):
    """bench/tea_set.py (docs/tea_set.md's picture), tiny: a lit picture, not blank."""
    from .test_scripts import one_line_error, run_bench

    r = run_bench("tea_set.py", "--out", str(tmp_path), "--size", "64x32", "--samples", "1", "--resolution", "3")
    assert r.returncode == 0, r.stdout + r.stderr
    img = bpy.data.images.load(str(tmp_path / "tea_set.png"))
    try:
        px = np.array(img.pixels[:]).reshape(-1, 4)
    finally:
        bpy.data.images.remove(img)
    assert px.shape[0] == 64 * 32 and np.isfinite(px).all() and px[:, :3].std() > 0.02
    bad = run_bench("tea_set.py", "--out", str(tmp_path), "--size", "8x8")
    assert bad.returncode == 2 and "error" in one_line_error(bad)
