"""The displaced twin (AB Displace, Geometry Nodes) against numpy p + h n, and its link to the
bump material's settings."""

from __future__ import annotations


import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, height="core.height", bump="core.bump", teapot="core.teapot", sync="bump.sync", material="bump.material",
                         normal_error="core.normal_error", build="mesh.build", memory="mesh.memory")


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
    ob, twin = teapot_with_twin(pattern="WAVES", amplitude=0.02, pole_fade=0.0)  # groups named by the pattern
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


def test_control_points_only_where_the_shading_reads_them(clean_scene, ab):
    """A twin shaded with its mesh normals goes without the 16 control-point face attributes
    (192 B a face; only the PATCH frame reads them); the operator again with shading ANALYTIC
    brings them, and back to MESH drops them."""
    ob, twin = teapot_with_twin(twin_resolution=8)
    names = set(ab.build.CONTROL_POINTS)
    assert names <= set(ob.data.attributes.keys())
    assert not names & set(twin.data.attributes.keys())
    bpy.context.view_layer.objects.active = ob
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=8, shading="ANALYTIC") == {"FINISHED"}
    assert names <= set(twin.data.attributes.keys())
    assert not ab.material.missing_attributes(twin.data, frame="PATCH")
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=8, shading="MESH") == {"FINISHED"}
    assert not names & set(twin.data.attributes.keys())
    assert [o for o in bpy.data.objects if o.analytic_bump.source == ob] == [twin]


def test_bump_material_with_a_twin_active_shades_its_teapot(clean_scene, ab):
    """Add Bump Material with a displaced twin active works on the twin's teapot (whose settings
    the panel shows for the twin): the twin keeps its own shading,
    also after the teapot's settings change.  (Put on the twin, the bump material became the
    twin's analytic material, which sync rebuilt as the Patch frame's exact bump: on a twin
    shaded Mesh, without the control points it reads.)"""
    ob, twin = teapot_with_twin(twin_resolution=8, pattern="SCALES", pole_fade=0.0)  # groups named by the pattern
    plain = list(twin.data.materials)
    bpy.context.view_layer.objects.active = twin
    for kw in ({"pattern": "DIMPLES", "pole_fade": 0.0}, {"pattern": "DIMPLES", "pole_fade": 0.0, "frame": "PATCH"}):
        assert bpy.ops.analytic_bump.add_bump_material(**kw) == {"FINISHED"}
        assert (ob.analytic_bump.pattern, ob.analytic_bump.frame) == ("DIMPLES", kw.get("frame", "MESH"))
        assert ab.material.height_node(ob.data.materials[0]).node_tree.name.endswith("Dimples")
        ob.analytic_bump.amplitude += 0.01
        assert ab.sync.sync(ob) == ""
        assert list(twin.data.materials) == plain and twin.analytic_bump.material is None
        assert not [m for m in bpy.data.materials if twin.name in m.name]
    assert not set(ab.build.CONTROL_POINTS) & set(twin.data.attributes.keys())


def test_a_rebuilt_twin_keeps_the_users_material(clean_scene, ab):
    """A material the user put on a twin shaded Mesh stays through a rebuild at another
    resolution (Add Displaced Twin again); asking for the Analytic shading replaces it, as asked."""
    ob, twin = teapot_with_twin(twin_resolution=4)
    gold = bpy.data.materials.new("Gold")
    twin.data.materials[0] = gold
    bpy.context.view_layer.objects.active = ob
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=6) == {"FINISHED"}
    assert len(twin.data.vertices) == 32 * 7 * 7 and list(twin.data.materials) == [gold]
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=6, shading="ANALYTIC") == {"FINISHED"}
    assert list(twin.data.materials) == [twin.analytic_bump.material]
    assert not [m for m in bpy.data.meshes if m.users == 0]
    assert twin.data.name == "Teapot · Displaced"  # the rebuilt meshes' names did not count up


def test_memory_check_counts_control_points_only_where_written(clean_scene, ab, monkeypatch):
    """With the memory available between the two estimates, a MESH twin (no control points) is
    built and an ANALYTIC one refused, with the message, before anything is allocated."""
    ob, twin = teapot_with_twin(twin_resolution=4)
    counts = ab.build.mesh_counts(8)
    lean, full = (ab.memory.estimate_bytes(*counts, control_points=cp) for cp in (False, True))
    assert lean < full
    monkeypatch.setenv(ab.memory.LIMIT_ENV, str((lean + full) // 2))
    bpy.context.view_layer.objects.active = ob
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=8, shading="MESH") == {"FINISHED"}
    assert len(twin.data.vertices) == 32 * 9 * 9
    meshes = len(bpy.data.meshes)
    with pytest.raises(RuntimeError, match="memory"):
        bpy.ops.analytic_bump.add_displaced_twin(resolution=8, shading="ANALYTIC")
    assert len(bpy.data.meshes) == meshes and len(twin.data.vertices) == 32 * 9 * 9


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


# The twin's own (vertex) normals against the exact normal of p + d n at the vertex's (u, v):
# a mesh's normal is an average over its neighbouring faces, so the error is O(1/N) (a margin
# over what was measured).  Measured (bpy 5.2.4; sin(2 pi 2 x), amplitude 0.01,
# L = I, pole fade 0.1): N = 32: median 0.138, p95 1.42, max 11.1 deg; N = 64: median 0.032,
# p95 0.349, max 5.79 deg -- p95 x N = 45 and 22, max x N = 355 and 370 (the max falls as 1/N,
# the p95 as 1/N^2).
TWIN_NORMAL_C = {"p95": 60.0, "max": 480.0}  # deg x N


def _twin_normal_errors(ab, ob, twin, N):
    """Angles at the twin's vertices, leaving out the pole rows (one loose vertex stands for a
    whole collapsed edge) and where the displaced surface nearly folds (|d| kappa > 0.3: the
    spout's tip, where p + d n itself is not a smooth surface to approximate)."""
    _, uv, _, _ = evaluated(twin)
    # the normals the renderer shades with: per corner (custom normals, if any, included),
    # averaged per vertex (smooth shading: all corners of a vertex agree)
    dg = bpy.context.evaluated_depsgraph_get()
    ev = twin.evaluated_get(dg)
    mesh = ev.to_mesh()
    corner_vert = np.empty(len(mesh.loops), np.int32)
    mesh.loops.foreach_get("vertex_index", corner_vert)
    corner = np.empty(len(mesh.loops) * 3, np.float32)
    mesh.corner_normals.foreach_get("vector", corner)
    ev.to_mesh_clear()
    got = np.zeros((len(uv), 3))
    np.add.at(got, corner_vert, corner.reshape(-1, 3).astype(np.float64))
    # (the loose pole vertex has no corners: a zero sum, left out below with the pole rows)
    got /= np.maximum(np.linalg.norm(got, axis=-1, keepdims=True), 1e-30)
    k = vertex_patches(N)
    hs = ab.sync.height_settings(ob)
    exact = ab.normal_error.exact_normals(hs, k, uv[:, 0], uv[:, 1])
    pole_row = np.isin(k, [i for i in range(32) if ab.teapot.collapsed_edges()[i]]) & (uv[:, 1] < 1.5 / N)
    d = ab.teapot.evaluate_points(k, uv[:, 0], uv[:, 1])
    pole = np.array([ab.teapot.pole_axis(i) for i in range(32)])[k]
    h = ab.height.evaluate(hs, uv, pole)[0]
    folding = np.abs(h) * ab.bump.curvature_bound(d) > 0.3
    keep = ~pole_row & ~folding
    assert keep.mean() > 0.95
    err = ab.bump.angle_deg(got, exact)[keep]
    assert np.isfinite(err).all()
    return err


def test_twin_vertex_normals_converge_to_the_displaced_surfaces_normal(clean_scene, ab):
    errors = {}
    ob = None
    for N in (32, 64):
        if ob is None:
            # sin(2 pi 2 x): what Waves 2 x 0 at sharpness 0 was when it was measured (it is cos now)
            ob, twin = teapot_with_twin(twin_resolution=N, pattern="EXPRESSION", expression="sin(4*pi*x)",
                                        amplitude=0.01, pole_fade=0.1)
        else:
            bpy.context.view_layer.objects.active = ob
            assert bpy.ops.analytic_bump.add_displaced_twin(resolution=N) == {"FINISHED"}
        err = _twin_normal_errors(ab, ob, twin, N)
        errors[N] = (float(np.percentile(err, 95)), float(err.max()))
        print(f"[measured] twin N={N}: median {np.median(err):.3f} p95 {errors[N][0]:.3f} max {errors[N][1]:.3f} deg")
        assert errors[N][0] * N <= TWIN_NORMAL_C["p95"], (N, errors[N])
        assert errors[N][1] * N <= TWIN_NORMAL_C["max"], (N, errors[N])
    # and it falls with N: twice the segments, at most 0.4 of the p95 (measured 0.25)
    assert errors[64][0] <= 0.4 * errors[32][0], errors


def test_an_open_seam_shows_as_a_crack_of_the_predicted_width(clean_scene, ab):
    """README: where d∘q is not continuous across a patch seam the twin cracks.  sin(2 pi 4 x)
    at L = I, odd in x, opens exactly the 4 seams where the bottom meets the body reversed;
    the twin's gap there is (p + d_a n_a) - (p + d_b n_b) vertex by vertex, and every other
    seam stays closed."""
    N = 16
    amplitude = 0.05
    ob, twin = teapot_with_twin(twin_resolution=N, pattern="EXPRESSION", expression="sin(2*pi*4*x)",
                                amplitude=amplitude)
    pos, uv, _, _ = evaluated(twin)
    grid = pos.reshape(32, N + 1, N + 1, 3)
    uvg = uv.reshape(32, N + 1, N + 1, 2)
    hs = ab.sync.height_settings(ob)
    edge = {"u0": lambda g: g[:, 0], "u1": lambda g: g[:, -1], "v0": lambda g: g[0, :], "v1": lambda g: g[-1, :]}
    open_edges = []
    for ka, ea, kb, eb, rev in ab.teapot.shared_edges():
        a, b = edge[ea](grid[ka]), edge[eb](grid[kb])
        b = b[::-1] if rev else b
        gap = np.linalg.norm(a - b, axis=-1)
        # the predicted gap, from numpy at both sides' own (u, v)
        sides = []
        for kk, ee, flip in ((ka, ea, False), (kb, eb, rev)):
            t = edge[ee](uvg[kk])
            t = t[::-1] if flip else t
            kv = np.full(len(t), kk)
            d = ab.teapot.evaluate_points(kv, t[:, 0], t[:, 1])
            pole = np.array([ab.teapot.pole_axis(kk)] * len(t))
            h = ab.height.evaluate(hs, t, pole)[0]
            sides.append(ab.bump.displaced_position(d, h))
        predicted = np.linalg.norm(sides[0] - sides[1], axis=-1)
        assert np.abs(gap - predicted).max() <= 1e-5 * ab.teapot.size(), (ka, ea, kb, eb)
        if gap.max() > 1e-3 * amplitude:
            open_edges.append((ka, kb, gap.max()))
    bottom = set(ab.teapot.patch_ids(["BOTTOM"]).tolist())
    assert len(open_edges) == 4, open_edges
    assert all((ka in bottom) != (kb in bottom) for ka, kb, _ in open_edges), open_edges
    # sin(2 pi 4 x) and its mirror image: the gap reaches 2 amplitude (sampled at N + 1 points)
    assert max(g for _, _, g in open_edges) >= 1.8 * amplitude, open_edges


def test_the_twin_record_reads_a_file_saved_with_its_custom_properties(clean_scene, addon, tmp_path):
    """A twin saved as the add-on stores it (three custom properties of the object, under
    these names) loads with its record: tagged, its tolerance and its plan inputs."""
    import json

    record = addon_modules(addon, twin_record="bump.twin_record").twin_record
    ob, twin = teapot_with_twin(resolution=4, twin_resolution=4, pattern="WAVES")
    assert record.read(twin) == record.TwinRecord(tagged=True)  # uniform: no tolerance, no plan
    twin["analytic_bump_pixel_size"] = 0.5
    twin["analytic_bump_plan_inputs"] = json.dumps({"frames": [1, 3]})
    name, teapot = twin.name, ob.name
    path = str(tmp_path / "twin.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    twin = bpy.data.objects[name]
    assert record.read(twin) == record.TwinRecord(tagged=True, pixel_size=0.5, plan_inputs={"frames": [1, 3]})
    assert record.is_twin(twin) and not record.is_twin(bpy.data.objects[teapot])
    record.write(twin, record.TwinRecord(tagged=True))  # uniform again: the adaptive keys go
    assert "analytic_bump_pixel_size" not in twin and "analytic_bump_plan_inputs" not in twin
