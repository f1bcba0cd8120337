"""The teapot mesh in real Blender: mesh.build against the core at every vertex, counts,
validity, and the Add › Mesh operator (redo properties, undo, refusals, bad input)."""

import importlib
import math
import subprocess
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from ..conftest import REPO  # noqa: E402

OP = "mesh.primitive_bezier_teapot_add"
FREE_NORMALS = bpy.app.version >= (4, 5, 0)
# Float32 storage: 1e-5 of the teapot's size.  Below 4.5 custom normals are stored compressed
# (two int16 angles per corner, ~1e-4 rad), so corner normals get a looser bound there.
REL_TOL = 1e-5
CORNER_NORMAL_TOL = REL_TOL if FREE_NORMALS else 2e-3


@pytest.fixture(scope="session")
def build(addon):
    return importlib.import_module(addon.__name__ + ".mesh.build")


@pytest.fixture(scope="session")
def memory(addon):
    return importlib.import_module(addon.__name__ + ".mesh.memory")


@pytest.fixture(scope="session")
def teapot(addon):
    return importlib.import_module(addon.__name__ + ".core.teapot")


def add_teapot(undo=False, **props):
    """Run the operator as the UI does ('EXEC_DEFAULT'; ``undo`` pushes an undo step)."""
    return getattr(bpy.ops.mesh, "primitive_bezier_teapot_add")("EXEC_DEFAULT", undo, **props)


def read(mesh) -> dict:
    """The mesh's arrays through the public, element-wise API (independent of the fast path)."""
    nv, nc, nf, ne = len(mesh.vertices), len(mesh.loops), len(mesh.polygons), len(mesh.edges)

    def get(coll, prop, shape, dtype=np.float32):
        out = np.empty(int(np.prod(shape)), dtype=dtype)
        coll.foreach_get(prop, out)
        return out.reshape(shape)

    d = {
        "position": get(mesh.vertices, "co", (nv, 3)),
        "corner_verts": get(mesh.loops, "vertex_index", (nc,), np.int32),
        "corner_edges": get(mesh.loops, "edge_index", (nc,), np.int32),
        "loop_start": get(mesh.polygons, "loop_start", (nf,), np.int32),
        "loop_total": get(mesh.polygons, "loop_total", (nf,), np.int32),
        "edge_verts": get(mesh.edges, "vertices", (ne, 2), np.int32),
        "uv": get(mesh.uv_layers["UVMap"].data, "uv", (nc, 2)),
        "corner_normals": get(mesh.corner_normals, "vector", (nc, 3)),
        "patch_index": get(mesh.attributes["patch_index"].data, "value", (nf,), np.int32),
    }
    for name, width in (("dp_du", 3), ("dp_dv", 3), ("patch_normal", 3), ("pole_axis", 3), ("patch_uv", 2)):
        d[name] = get(mesh.attributes[name].data, "vector", (nv, width))
    return d


def core_at_vertices(teapot, n, ids, size=1.0):
    """The core's float64 values in the mesh's vertex order (patch, v row, u column)."""
    g = teapot.evaluate_grid(n, ids)
    flat = {k: np.asarray(g[k]).reshape(-1, 3) for k in ("position", "dp_du", "dp_dv", "normal")}
    for k in ("position", "dp_du", "dp_dv"):
        flat[k] = flat[k] * size
    flat["uv"] = np.tile(g["uv"].reshape(-1, 2), (len(ids), 1))
    flat["pole_axis"] = np.repeat(np.array([teapot.pole_axis(int(k)) for k in ids]), (n + 1) ** 2, axis=0)
    flat["patch"] = np.repeat(np.asarray(ids), (n + 1) ** 2)
    return flat


def expected_counts(teapot, n, ids):
    kc = sum(1 for k in ids if teapot.collapsed_edges()[k])
    k = len(ids)
    return {"vertices": k * (n + 1) ** 2, "faces": k * n * n, "triangles": kc * n,
            "corners": 4 * k * n * n - kc * n, "edges": 2 * k * n * (n + 1) - kc}


@pytest.mark.parametrize("n,parts,size", [(7, None, 1.0), (4, ("LID", "SPOUT"), 2.5), (1, ("BOTTOM",), 0.1)])
def test_mesh_matches_core_at_vertices(clean_scene, build, teapot, n, parts, size):
    parts = teapot.PARTS if parts is None else parts
    ids = teapot.patch_ids(parts)
    mesh = build.teapot_mesh(n, parts, size)
    d = read(mesh)
    ref = core_at_vertices(teapot, n, ids, size)
    tol = REL_TOL * teapot.size() * size
    for name, key in (("position", "position"), ("dp_du", "dp_du"), ("dp_dv", "dp_dv")):
        np.testing.assert_allclose(d[name], ref[key], rtol=0, atol=tol, err_msg=name)
    np.testing.assert_allclose(d["patch_normal"], ref["normal"], rtol=0, atol=REL_TOL)
    np.testing.assert_allclose(np.linalg.norm(d["patch_normal"], axis=1), 1.0, atol=REL_TOL)
    # Corner normals (what shading uses) are the exact normals of the corner's vertex.
    np.testing.assert_allclose(d["corner_normals"], ref["normal"][d["corner_verts"]], rtol=0, atol=CORNER_NORMAL_TOL)
    np.testing.assert_allclose(d["patch_uv"], ref["uv"], rtol=0, atol=REL_TOL)
    np.testing.assert_allclose(d["uv"], ref["uv"][d["corner_verts"]], rtol=0, atol=REL_TOL)
    np.testing.assert_array_equal(d["pole_axis"], ref["pole_axis"])
    # A face's patch is that of its first corner's vertex.
    np.testing.assert_array_equal(d["patch_index"], ref["patch"][d["corner_verts"][d["loop_start"]]])
    for name, a in d.items():
        assert np.all(np.isfinite(a)), name
    assert mesh.has_custom_normals
    assert mesh.validate(verbose=True) is False


@pytest.mark.parametrize("parts", [None, ("RIM",), ("LID",), ("BODY", "BOTTOM"), ("HANDLE", "SPOUT", "LID")])
@pytest.mark.parametrize("n", [1, 3, 16])
def test_counts_per_part_set(clean_scene, build, teapot, n, parts):
    parts = teapot.PARTS if parts is None else parts
    ids = teapot.patch_ids(parts)
    mesh = build.teapot_mesh(n, parts)
    want = expected_counts(teapot, n, ids)
    sizes = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", sizes)
    got = {"vertices": len(mesh.vertices), "faces": len(mesh.polygons), "corners": len(mesh.loops),
           "edges": len(mesh.edges), "triangles": int((sizes == 3).sum())}
    assert got == want
    assert set(np.unique(sizes).tolist()) <= {3, 4}
    assert build.mesh_counts(n, parts) == (want["vertices"], want["edges"], want["corners"], want["faces"])
    assert mesh.validate(verbose=True) is False


def test_full_teapot_counts_and_loose_vertices(clean_scene, build, teapot):
    n = 16
    mesh = build.teapot_mesh(n)
    assert len(mesh.vertices) == 32 * (n + 1) ** 2
    cv = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", cv)
    loose = np.setdiff1d(np.arange(len(mesh.vertices)), cv)
    # One per collapsed row (lid top and bottom: 8 patches), the row's u = 1 end (v = 0).
    assert len(loose) == 8
    patch, local = np.divmod(loose, (n + 1) ** 2)
    assert sorted(patch.tolist()) == [k for k in range(32) if teapot.collapsed_edges()[k]]
    assert np.all(local == n)
    uv = np.empty(len(mesh.vertices) * 2, dtype=np.float32)
    mesh.attributes["patch_uv"].data.foreach_get("vector", uv)
    np.testing.assert_array_equal(uv.reshape(-1, 2)[loose], np.tile([1.0, 0.0], (8, 1)))


def test_no_zero_area_faces_and_no_degenerate_edges(clean_scene, build, teapot):
    n = 12
    d = read(build.teapot_mesh(n))
    p = d["position"].astype(np.float64)
    size = teapot.size()
    # Every edge of every face has length: no face has two coincident corners.
    e = p[d["edge_verts"][:, 0]] - p[d["edge_verts"][:, 1]]
    assert np.linalg.norm(e, axis=1).min() > 1e-4 * size / n
    # Fan areas (vector area, Newell) of every face.
    area = np.zeros((len(d["loop_start"]), 3))
    for k in range(4):
        i = d["loop_start"] + np.minimum(k, d["loop_total"] - 1)
        j = d["loop_start"] + (np.minimum(k, d["loop_total"] - 1) + 1) % d["loop_total"]
        a, b = p[d["corner_verts"][i]], p[d["corner_verts"][j]]
        area += np.where((k < d["loop_total"])[:, None], np.cross(a, b), 0.0)
    area = 0.5 * np.linalg.norm(area, axis=1)
    assert area.min() > 1e-4 * (size / n) ** 2
    # Faces are oriented like the exact normal (outwards).
    v0, v1, v2 = (p[d["corner_verts"][d["loop_start"] + k]] for k in range(3))
    fn = np.cross(v1 - v0, v2 - v0)
    assert np.all(np.einsum("ij,ij->i", fn, d["patch_normal"][d["corner_verts"][d["loop_start"]]]) > 0)


def test_shared_edges_coincide(clean_scene, build, teapot):
    """Every patch side that meets another patch's side in the float64 core meets it in the mesh."""
    n = 8
    d = read(build.teapot_mesh(n))
    pos = d["position"].reshape(32, n + 1, n + 1, 3)
    ref = np.asarray(teapot.evaluate_grid(n)["position"])

    def sides(grid):
        return [grid[0, :], grid[-1, :], grid[:, 0], grid[:, -1]]

    ref_sides = [s for k in range(32) for s in sides(ref[k])]
    mesh_sides = [s for k in range(32) for s in sides(pos[k])]
    point = [np.ptp(s, axis=0).max() < 1e-9 * teapot.size() for s in ref_sides]  # collapsed sides
    shared = 0
    for a in range(len(ref_sides)):
        if point[a]:
            continue
        for b in range(a + 4 - a % 4, len(ref_sides)):  # sides of other patches only
            for flip in (False, True):
                rb = ref_sides[b][::-1] if flip else ref_sides[b]
                if np.abs(ref_sides[a] - rb).max() < 1e-12 * teapot.size():
                    mb = mesh_sides[b][::-1] if flip else mesh_sides[b]
                    assert np.abs(mesh_sides[a] - mb).max() <= 1e-6 * teapot.size(), (a, b)
                    shared += 1
    # exactly the core's 52 shared patch edges (tests/core/test_teapot.py counts them): the rings
    # of rim, body, lid and bottom and the seams of the handle and spout tubes
    assert shared == 52


def test_build_parameters_recorded_on_the_mesh(clean_scene, build):
    mesh = build.teapot_mesh(3, {"SPOUT", "LID"}, 2.0)
    stored = mesh[build.PARAMETERS_KEY]
    assert (stored["resolution"], list(stored["parts"]), stored["size"]) == (3, ["LID", "SPOUT"], 2.0)


def check_progress(reported, first_step_end):
    """A build's progress: non-decreasing from above 0 to exactly 1, with reports inside its
    first step (the evaluation's blocks), not only at the steps' ends."""
    assert reported and reported[-1] == 1.0, reported
    assert all(0.0 < a <= b <= 1.0 for a, b in zip(reported, reported[1:])), reported
    assert any(0.0 < f < first_step_end for f in reported), reported


def test_a_build_reports_its_progress(clean_scene, build):
    reported = []
    # 40 segments: 32 x 41^2 = 53,792 points, 4 blocks of BLOCK_POINTS (9 patches each), then 3 writes
    build.teapot_mesh(40, progress=reported.append)
    check_progress(reported, build.UNIFORM_STEP_ENDS[0])
    assert len(reported) == 4 + 4
    assert reported[3] == build.UNIFORM_STEP_ENDS[0]  # the last block ends the evaluation


def test_smooth_shading_and_fast_paths(clean_scene, build):
    mesh = build.teapot_mesh(4)
    sharp = mesh.attributes.get("sharp_face")
    if sharp is not None:
        flags = np.empty(len(mesh.polygons), dtype=bool)
        sharp.data.foreach_get("value", flags)
        assert not flags.any()
    smooth = np.empty(len(mesh.polygons), dtype=bool)
    mesh.polygons.foreach_get("use_smooth", smooth)
    assert smooth.all()
    assert mesh.has_custom_normals
    attrs = {a.name: (a.data_type, a.domain) for a in mesh.attributes}
    for name, spec in build.ATTRIBUTES.items():
        assert attrs[name] == spec
    assert attrs["UVMap"] == ("FLOAT2", "CORNER") and mesh.uv_layers.active.name == "UVMap"
    if FREE_NORMALS:
        assert attrs["custom_normal"] == ("FLOAT_VECTOR", "POINT")


def test_custom_normals_fallback_used_below_4_5(clean_scene, build, teapot, monkeypatch):
    """The < 4.5 path (normals_split_custom_set_from_vertices), run on this Blender."""
    monkeypatch.setattr(build, "FREE_NORMALS", False)
    n = 5
    mesh = build.teapot_mesh(n)
    d = read(mesh)
    ref = core_at_vertices(teapot, n, np.arange(32))
    np.testing.assert_allclose(d["corner_normals"], ref["normal"][d["corner_verts"]], rtol=0, atol=2e-3)
    assert mesh.has_custom_normals and mesh.validate(verbose=True) is False


def test_element_api_fallback_gives_the_same_mesh(clean_scene, build, monkeypatch):
    """Where a Blender does not expose the internal attributes, the element collections are
    written instead: same mesh."""
    fast = read(build.teapot_mesh(3))
    monkeypatch.setattr(build, "_write", lambda mesh, a, p, values, coll, prop: coll.foreach_set(prop, values))
    mesh = build.teapot_mesh(3)
    slow = read(mesh)
    for name in fast:
        np.testing.assert_array_equal(slow[name], fast[name], err_msg=name)
    assert mesh.validate(verbose=True) is False


@pytest.mark.parametrize("faces", [5_000, 50])
def test_face_starts_written_in_place_are_what_the_api_reads(clean_scene, addon, faces):
    """mesh.face_offsets writes the faces' first corners straight into Blender's array on every
    supported Blender (40x foreach_set's speed), except for small meshes; the API reads back
    exactly the starts asked for, of faces of mixed sizes, and the mesh is valid."""
    face_offsets = importlib.import_module(addon.__name__ + ".mesh.face_offsets")
    sizes = np.random.default_rng(3).integers(3, 6, faces).astype(np.int32)  # triangles to pentagons
    starts = np.concatenate(([0], np.cumsum(sizes)[:-1])).astype(np.int32)
    corners = int(sizes.sum())
    mesh = bpy.data.meshes.new("offsets")
    mesh.vertices.add(corners)  # each face its own vertices
    mesh.vertices.foreach_set("co", np.random.default_rng(4).random(3 * corners).astype(np.float32))
    mesh.loops.add(corners)
    mesh.loops.foreach_set("vertex_index", np.arange(corners, dtype=np.int32))
    mesh.polygons.add(faces)
    if faces >= face_offsets.FAST_MIN_FACES:
        with face_offsets.through_api():  # the API path on demand (bench/mesh_build.py compares them)
            assert face_offsets.write(mesh.polygons, starts) is False
    assert face_offsets.write(mesh.polygons, starts) is (faces >= face_offsets.FAST_MIN_FACES)
    got = {p: np.empty(faces, dtype=np.int32) for p in ("loop_start", "loop_total")}
    for p, out in got.items():
        mesh.polygons.foreach_get(p, out)
    np.testing.assert_array_equal(got["loop_start"], starts)
    np.testing.assert_array_equal(got["loop_total"], sizes)
    mesh.update(calc_edges=True)
    assert mesh.validate(verbose=True) is False
    with pytest.raises(ValueError, match="face starts"):
        face_offsets.write(mesh.polygons, starts[:-1])


@pytest.mark.parametrize("bad", [dict(parts=()), dict(parts=("LID", "TEA")), dict(resolution=0),
                                 dict(resolution=513), dict(resolution=2.5), dict(size=0.0),
                                 dict(size=float("nan")), dict(size=-1.0), dict(size="big"),
                                 dict(resolution=None)])
def test_build_rejects_bad_arguments_before_allocating(clean_scene, build, bad):
    before = len(bpy.data.meshes)
    with pytest.raises(ValueError):
        build.teapot_mesh(**bad)
    assert len(bpy.data.meshes) == before


def test_operator_adds_one_object_at_location(clean_scene, build):
    assert add_teapot(resolution=5, location=(1.0, 2.0, 3.0), rotation=(0.0, 0.0, math.pi / 2)) == {"FINISHED"}
    assert len(bpy.data.objects) == 1 and len(bpy.data.meshes) == 1
    ob = bpy.context.active_object
    assert ob.type == "MESH" and ob.select_get()
    assert tuple(ob.location) == pytest.approx((1.0, 2.0, 3.0))
    assert tuple(ob.rotation_euler) == pytest.approx((0.0, 0.0, math.pi / 2))
    assert len(ob.data.vertices) == 32 * 36
    assert ob.data.validate(verbose=True) is False
    op = bpy.types.MESH_OT_primitive_bezier_teapot_add
    assert op.bl_label == "Bézier Teapot" and {"REGISTER", "UNDO"} <= set(op.bl_options)


def test_operator_in_add_mesh_menu(addon):
    draw_funcs = bpy.types.VIEW3D_MT_mesh_add._dyn_ui_initialize()
    assert any(getattr(f, "__module__", "").startswith(addon.__name__) for f in draw_funcs)


def test_operator_properties(clean_scene):
    props = bpy.ops.mesh.primitive_bezier_teapot_add.get_rna_type().properties
    res = props["resolution"]
    assert (res.default, res.hard_min, res.hard_max) == (16, 1, 512)
    assert set(props["parts"].default_flag) == {"RIM", "BODY", "LID", "HANDLE", "SPOUT", "BOTTOM"}
    assert props["parts"].is_enum_flag
    assert props["size"].default == 1.0
    for name in ("location", "rotation", "align"):
        assert name in props


def test_redo_size_scales_dp_du(clean_scene):
    """What the redo panel does: undo the step, run again with the changed property."""
    bpy.ops.ed.undo_push(message="before")
    assert add_teapot(undo=True, resolution=3) == {"FINISHED"}
    one = read(bpy.context.active_object.data)
    bpy.ops.ed.undo()
    assert len(bpy.data.objects) == 0
    assert add_teapot(undo=True, resolution=3, size=2.5) == {"FINISHED"}
    assert len(bpy.data.objects) == 1
    two = read(bpy.context.active_object.data)
    for name in ("position", "dp_du", "dp_dv"):
        np.testing.assert_allclose(two[name], 2.5 * one[name], rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(two["patch_normal"], one["patch_normal"])


def test_undo_removes_added_object_and_redo_restores_it(clean_scene):
    bpy.ops.ed.undo_push(message="before")  # headless Blender starts without an undo stack
    assert add_teapot(undo=True, resolution=4) == {"FINISHED"}
    assert [o.name for o in bpy.data.objects] == ["Teapot"]
    assert bpy.ops.ed.undo() == {"FINISHED"}
    assert len(bpy.data.objects) == 0 and len(bpy.data.meshes) == 0
    assert bpy.ops.ed.redo() == {"FINISHED"}
    mesh = bpy.data.objects["Teapot"].data
    assert len(mesh.vertices) == 32 * 25 and mesh.has_custom_normals
    assert "dp_du" in mesh.attributes and mesh.validate(verbose=True) is False


def test_parts_subset_through_operator(clean_scene, teapot):
    assert add_teapot(resolution=6, parts={"LID", "HANDLE"}) == {"FINISHED"}
    mesh = bpy.context.active_object.data
    ids = teapot.patch_ids(("LID", "HANDLE"))
    assert len(mesh.vertices) == len(ids) * 49
    pi = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.attributes["patch_index"].data.foreach_get("value", pi)
    assert sorted(np.unique(pi).tolist()) == sorted(ids.tolist())


def test_empty_parts_is_an_error_report_not_a_traceback(clean_scene):
    # bpy.ops turns an ERROR report into RuntimeError; an exception inside execute would carry
    # "Traceback" in the message instead.
    with pytest.raises(RuntimeError) as info:
        add_teapot(parts=set())
    assert "no teapot parts" in str(info.value) and "Traceback" not in str(info.value)
    assert len(bpy.data.objects) == 0 and len(bpy.data.meshes) == 0


def test_over_large_resolution_is_refused_before_allocating(clean_scene, build, memory, teapot, monkeypatch):
    monkeypatch.setenv(memory.LIMIT_ENV, str(64 * 2**20))  # pretend 64 MiB are free

    def must_not_run(*args, **kwargs):
        raise AssertionError("evaluated before the memory check")

    monkeypatch.setattr(teapot, "evaluate_grid", must_not_run)
    with pytest.raises(build.MeshTooLarge, match="memory"):
        build.teapot_mesh(256)
    with pytest.raises(build.MeshTooLarge):
        build.check_memory(256, ("BODY",))
    assert build.check_memory(2) > 0
    with pytest.raises(RuntimeError) as info:
        add_teapot(resolution=256)
    message = str(info.value)
    assert "GiB" in message and "available" in message and "resolution" in message and "Traceback" not in message
    assert len(bpy.data.objects) == 0 and len(bpy.data.meshes) == 0


def test_memory_estimate(build, memory):
    need = memory.estimate_bytes(*build.mesh_counts(512))
    # 8.4 M vertices: well inside 24 GiB (measured peak growth is about half the estimate).
    assert 2 * 2**30 < need < 8 * 2**30
    assert memory.estimate_bytes(*build.mesh_counts(16)) < 128 * 2**20
    assert memory.available_bytes() is None or memory.available_bytes() > 0


def test_small_mesh_is_not_refused_under_a_tight_limit(clean_scene, memory, monkeypatch):
    monkeypatch.setenv(memory.LIMIT_ENV, str(256 * 2**20))
    assert add_teapot(resolution=8) == {"FINISHED"}


def test_bench_script_prints_its_table():
    """bench/mesh_build.py as users run it (its own process, the add-on from a built zip)."""
    # N = 15 has a target (the README's table; the script says ok or SLOW against it: a test
    # never judges a timing, the benchmark's table does); N = 3 has none.
    r = subprocess.run([sys.executable, str(REPO / "bench" / "mesh_build.py"), "--resolutions", "3", "15", "--repeat", "1"],
                       capture_output=True, text=True, timeout=300, cwd=str(REPO))
    assert r.returncode == 0, r.stdout + r.stderr
    lines = [ln.split() for ln in r.stdout.splitlines()]
    head = next(ln for ln in lines if ln[:2] == ["N", "vertices"])
    assert head[2:8] == ["evaluation", "topology", "attributes", "normals", "build", "first"]
    assert head[-1] == "target"
    rows = {ln[0]: ln for ln in lines if ln and ln[0] in ("3", "15")}
    assert [(n, rows[n][1]) for n in ("3", "15")] == [("3", "512"), ("15", "8,192")]
    assert rows["15"][-2:] in (["ok", "<=15"], ["SLOW", "<=15"]), rows["15"]
    assert rows["3"][-1] != "<=15" and not rows["3"][-1].startswith("<=")  # no target, no verdict
    for cell in rows["15"][2:-2]:
        assert float(cell) >= 0.0
    assert any(ln.startswith("face offsets at N = 15 (") and "through foreach_set" in ln for ln in r.stdout.splitlines())
    bad = subprocess.run([sys.executable, str(REPO / "bench" / "mesh_build.py"), "--resolutions", "0"],
                         capture_output=True, text=True, timeout=300, cwd=str(REPO))
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
