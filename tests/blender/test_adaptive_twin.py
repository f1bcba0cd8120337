"""The camera-adaptive displaced twin: crack-free across shared patch edges after
displacement, as many triangles as planned, the uniform teapot's attributes (less the control
points on a twin shaded with its mesh normals), Re-plan after a camera move, and a message (not a
traceback) without a camera."""

from __future__ import annotations

import importlib
import time

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, teapot="core.teapot", topo="core.adaptive_topology", planner="core.planner",
                         adaptive="mesh.adaptive", twin_plan="bump.twin_plan", twin="bump.twin",
                         twin_panel="ui.twin_panel", build="mesh.build", plan_inputs="core.plan_inputs",
                         shape="core.shape")


def add_camera(scene, location=(0.0, -24.0, 9.0), target=(0.0, 0.0, 1.5)):
    from mathutils import Vector

    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(cam)
    cam.location = location
    cam.rotation_euler = (Vector(target) - Vector(location)).to_track_quat("-Z", "Y").to_euler()
    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 640, 360, 100
    bpy.context.view_layer.update()
    return cam


def adaptive_twin(pixel_size=6.0, shading="MESH", **settings):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=4) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(**settings) == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution_mode="ADAPTIVE", pixel_size=pixel_size,
                                                    spacing=0.0, shading=shading) == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    return ob, twin


def evaluated_mesh(ob):
    """The evaluated (displaced) object's positions (V, 3) and its triangles as Blender
    tessellates them (T, 3)."""
    ev = ob.evaluated_get(bpy.context.evaluated_depsgraph_get())
    mesh = ev.to_mesh()
    try:
        pos = np.empty(len(mesh.vertices) * 3, np.float32)
        mesh.vertices.foreach_get("co", pos)
        mesh.calc_loop_triangles()
        tris = np.empty(len(mesh.loop_triangles) * 3, np.int32)
        mesh.loop_triangles.foreach_get("vertices", tris)
        return pos.reshape(-1, 3).astype(np.float64), tris.reshape(-1, 3)
    finally:
        ev.to_mesh_clear()


def as_sets(tris) -> set:
    """Triangles as sets of vertex indices (one cut, whatever the corner order)."""
    return {tuple(sorted(t)) for t in np.asarray(tris).tolist()}


def test_adaptive_twin_is_closed_across_every_shared_edge(clean_scene, ab):
    """Dimples at L = 2 I join across every shared edge (seam report at 997 samples: 6e-16), so
    after displacement both sides of each of the 52 shared edges must hold the same points,
    even where the two patches' rates differ.  (Not Waves at L = 8 I: it opens the 4 body /
    bottom seams between the seam report's 65 samples.)"""
    add_camera(clean_scene)
    ob, twin = adaptive_twin(pixel_size=2.0, pattern="DIMPLES", amplitude=0.05, matrix=(2.0, 0.0, 0.0, 2.0))
    plan = ab.adaptive.stored_plan(twin.data)
    topo = plan.topology()
    pos, _ = evaluated_mesh(twin)
    assert len(pos) == topo.vertex_count
    where = {k: i for i, k in enumerate(plan.patches)}
    differing = worst = 0.0
    checked = 0
    for ka, ea, kb, eb, rev in ab.teapot.shared_edges():
        a = ab.topo.edge_vertices(topo, where[ka], ea)
        b = ab.topo.edge_vertices(topo, where[kb], eb)
        assert len(a) == len(b), (ka, ea, kb, eb)
        b = b[::-1] if rev else b
        worst = max(worst, float(np.abs(pos[a] - pos[b]).max()))
        differing += len(np.unique(np.diff(topo.vertex_uv[a], axis=0).round(12), axis=0)) > 1
        checked += 1
    assert checked == 52
    assert worst <= 1e-5 * ab.teapot.size(), worst  # float32 positions of one surface point
    # the test means something only if rates change along and across edges (2 px: 13 rates from 2 to 15):
    assert differing > 0 and len(np.unique(plan.rates)) > 3, plan.summary()


def attributes(mesh):
    return {(a.name, a.data_type, a.domain) for a in mesh.attributes if not a.name.startswith(".")}


@pytest.mark.parametrize("shading", ["MESH", "ANALYTIC"])
def test_triangle_count_and_attributes_match(clean_scene, ab, shading):
    """As many triangles as planned, and the teapot's attributes: all of them for the analytic
    twin (its PATCH frame reads the control points), all but the (packed) control points for a twin
    shaded with its mesh normals; after a Re-plan too."""
    add_camera(clean_scene)
    ob, twin = adaptive_twin(pattern="SCALES", amplitude=0.02, shading=shading)
    plan = ab.adaptive.stored_plan(twin.data)
    triangles = len(evaluated_mesh(twin)[1])
    assert triangles == plan.triangles
    assert len(twin.data.polygons) == plan.faces
    assert len(twin.data.vertices) == plan.topology().vertex_count <= plan.vertices  # welded cells

    control_points = {(name, "FLOAT_COLOR", "FACE") for name in ab.build.CONTROL_POINTS}
    assert control_points <= attributes(ob.data)
    expected = attributes(ob.data) - (set() if shading == "ANALYTIC" else control_points)
    assert attributes(twin.data) == expected
    clean_scene.camera.location.x += 3.0
    bpy.context.view_layer.update()
    ab.twin_plan.replan(twin, clean_scene)
    assert attributes(twin.data) == expected
    assert not [m for m in bpy.data.meshes if m.users == 0]


def _read(mesh, name, width):
    out = np.empty(len(mesh.vertices) * width, np.float32)
    mesh.attributes[name].data.foreach_get("vector", out)
    return out.reshape(-1, width).astype(np.float64)


def test_the_twins_vertices_carry_the_patches_own_values(clean_scene, ab):
    """Every vertex's position, p_u, p_v, n, n_u and n_v are the patch's at the vertex's (u, v)
    (a float64 evaluation point by point, ``evaluate_points``): on cells large enough to be
    evaluated as tensor-product grids (24 x 24) and on the others (6 x 6, point by point), with
    the boundary loops welded between them, on a teapot of size 2.5 (positions and tangents
    scaled, the normal and its derivatives not).  Measured: within 5.9e-8 of the values' size,
    the float32 storage's rounding."""
    rates = np.where(np.arange(32 * 4) % 3 == 0, 24, 6)  # 2 x 2 cells a patch
    plan = ab.planner.from_cell_rates(rates, 2)
    ids = np.asarray(plan.patches)
    topo = plan.topology()
    assert len(list(ab.build._grid_blocks(topo.inner_grids(ids)))) > 0  # both paths are taken
    size = 2.5
    mesh = ab.adaptive.adaptive_mesh(plan, ab.build.part_names(), size, control_points=False)
    try:
        uv = topo.vertex_uv  # the vertices' (u, v) and patches as the mesh was built (float64) ...
        patch = ids[topo.vertex_patch]
        assert np.abs(_read(mesh, "patch_uv", 2) - uv).max() <= 6e-8  # ... and as stored (float32)
        cv, starts = faces(mesh)
        face_patch = np.empty(len(mesh.polygons), np.int32)
        mesh.attributes["patch_index"].data.foreach_get("value", face_patch)
        sizes = np.diff(np.append(starts, len(cv)))
        assert (face_patch[np.repeat(np.arange(len(starts)), sizes)] == patch[cv]).all()
        ref = ab.teapot.evaluate_points(patch, uv[:, 0], uv[:, 1])
        ref["dn_du"], ref["dn_dv"] = ab.shape.teapot_point_derivatives(patch, uv[:, 0], uv[:, 1], ref)
        for key in ("position", "dp_du", "dp_dv"):
            ref[key] = ref[key] * size
        position = np.empty(len(mesh.vertices) * 3, np.float32)
        mesh.vertices.foreach_get("co", position)
        got = {"position": position.reshape(-1, 3).astype(np.float64)}
        for name in ("dp_du", "dp_dv", "patch_normal", "dn_du", "dn_dv"):
            got[name] = _read(mesh, name, 3)
        for name, key in (("position", "position"), ("dp_du", "dp_du"), ("dp_dv", "dp_dv"),
                          ("patch_normal", "normal"), ("dn_du", "dn_du"), ("dn_dv", "dn_dv")):
            err = np.abs(got[name] - ref[key]).max(axis=1) / np.maximum(np.abs(ref[key]).max(axis=1), 1.0)
            print("[measured]", name, err.max())
            assert err.max() <= 1.2e-7, (name, err.max())
    finally:
        bpy.data.meshes.remove(mesh)


def faces(mesh):
    """Every corner's vertex and every face's first corner (int32 arrays)."""
    cv = np.empty(len(mesh.loops), np.int32)
    starts = np.empty(len(mesh.polygons), np.int32)
    mesh.loops.foreach_get("vertex_index", cv)
    mesh.polygons.foreach_get("loop_start", starts)
    return cv, starts


def edge_sets(mesh):
    """The mesh's edges as a set of sorted vertex pairs, and whether every face corner's edge is
    the pair of the corner's vertex and the next corner's."""
    cv, starts = faces(mesh)
    c = len(cv)
    ev, ce = np.empty(2 * len(mesh.edges), np.int32), np.empty(c, np.int32)
    mesh.edges.foreach_get("vertices", ev)
    mesh.loops.foreach_get("edge_index", ce)
    nxt = np.arange(c) + 1
    nxt[np.append(starts[1:], c) - 1] = starts
    ev = np.sort(ev.reshape(-1, 2), axis=1)
    corner_pairs = np.sort(np.stack([cv, cv[nxt]], axis=1), axis=1)
    return {tuple(e) for e in ev.tolist()}, bool((ev[ce] == corner_pairs).all())


def test_written_edges_are_the_ones_blender_derives(clean_scene, ab):
    """The adaptive twin writes its edges (core.adaptive_topology, welded across its cells) instead
    of letting Blender derive them: the mesh must validate unchanged, every corner's edge must
    join its two vertices, and Blender's own edges of the same faces must be the same set."""
    add_camera(clean_scene)
    ob, twin = adaptive_twin(pattern="SCALES", amplitude=0.02)
    mesh = twin.data
    written, corners_ok = edge_sets(mesh)
    assert corners_ok and len(written) == len(mesh.edges)  # no edge twice
    cv, starts = faces(mesh)
    derived = bpy.data.meshes.new("derived")  # the same faces, no edges: Blender derives them
    try:
        derived.vertices.add(len(mesh.vertices))
        derived.loops.add(len(cv))
        derived.polygons.add(len(starts))
        derived.loops.foreach_set("vertex_index", cv)
        derived.polygons.foreach_set("loop_start", starts)
        derived.update(calc_edges=True)
        assert edge_sets(derived)[0] == written
    finally:
        bpy.data.meshes.remove(derived)
    assert mesh.validate(verbose=True) is False


@pytest.mark.slow
def test_blender_renders_the_planned_cuts(clean_scene, ab, addon):
    """The planner's choice of diagonal only helps if Blender (and so Cycles) cuts where the plan
    does.  The twin is all triangles, so its evaluated, displaced mesh has exactly the planned
    cuts.  As quads it would not: Blender cuts a quad whose displaced halves face opposite ways
    along 1-3, and on this steep pattern (Waves (4, 1) at L = 6 I: diagonal -1 cells) that would
    re-cut thousands of triangles (core.twin_error's fold rule, checked against Blender below)."""
    twin_error = importlib.import_module(f"{addon.__name__}.core.twin_error")
    add_camera(clean_scene)
    _, twin = adaptive_twin(pixel_size=1.0, pattern="WAVES", amplitude=0.02, matrix=(6.0, 0.0, 0.0, 6.0))
    plan = ab.adaptive.stored_plan(twin.data)
    assert (plan.diagonals == -1).any()
    topo = plan.topology()
    assert len(twin.data.polygons) == len(twin_error.triangles(topo)) == plan.triangles  # triangles only
    positions, got = evaluated_mesh(twin)
    got = as_sets(got)
    assert got == as_sets(twin_error.triangles(topo))
    as_quads = as_sets(twin_error.triangles(plan.topology(quads=True), positions))
    assert len(got - as_quads) > 10000  # measured 60,934 of 538,998


def test_the_error_measure_cuts_folded_quads_as_blender_does(clean_scene, ab, addon):
    """core.twin_error measures twins with quads (the uniform twins the adaptive one is compared
    with) as Blender tessellates them: from each face's first corner to its third, except where
    the displaced quad is folded, cut 1-3.  On a uniform twin of the same steep pattern."""
    twin_error = importlib.import_module(f"{addon.__name__}.core.twin_error")
    mesh_topology = importlib.import_module(f"{addon.__name__}.core.mesh_topology")
    add_camera(clean_scene)
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=4) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", amplitude=0.02,
                                                   matrix=(6.0, 0.0, 0.0, 6.0)) == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution_mode="UNIFORM", resolution=48,
                                                    spacing=0.0) == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    collapsed = tuple(mesh_topology.single_edge(e) for e in ab.teapot.collapsed_edges())
    topo = mesh_topology.build(48, collapsed)
    positions, got = evaluated_mesh(twin)
    got = as_sets(got)
    plain = as_sets(twin_error.triangles(topo))
    ruled = as_sets(twin_error.triangles(topo, positions))
    assert len(got - plain) > 10000  # this steep pattern folds quads: measured 25,372 of 147,072 re-cut
    # Blender tests the fold in float32, this in float64 on the same float32 positions: measured
    # 0 triangles apart
    assert len(got - ruled) <= 10, len(got - ruled)


def test_memory_is_checked_from_the_rates_before_anything_is_built(clean_scene, ab, addon, monkeypatch):
    """The estimate counts the twin as it is built (all triangles), even for a plan whose stored
    counts say otherwise (an older version's, which counted quads); too little memory refuses the
    build before any mesh exists."""
    memory = importlib.import_module(f"{addon.__name__}.mesh.memory")
    add_camera(clean_scene)
    _, twin = adaptive_twin(pixel_size=2.0)
    plan = ab.adaptive.stored_plan(twin.data)
    topo = plan.topology()
    built = memory.estimate_bytes(topo.vertex_count, topo.edge_count, topo.corner_count, topo.face_count)
    old = ab.planner.Plan.from_dict({**plan.to_dict(), "faces": plan.faces // 2})  # as an older version stored it
    assert ab.adaptive.check_memory(old) == ab.adaptive.check_memory(plan) >= built
    meshes = len(bpy.data.meshes)
    monkeypatch.setenv(memory.LIMIT_ENV, str(built // 2))
    with pytest.raises(memory.MeshTooLarge, match="adaptive twin"):
        ab.adaptive.adaptive_mesh(plan, ["BODY"])
    assert len(bpy.data.meshes) == meshes


def test_building_a_twin_reports_its_progress(clean_scene, ab):
    """make_twin (Add Displaced Twin shows it on the cursor): planning over frames first, then
    the mesh build's steps and blocks, then the sync; non-decreasing to exactly 1."""
    add_camera(clean_scene)
    # 0.1 px: the plan to the tolerance needs two blocks of vertices there (6,826 vertices at 0.5
    # px, 16,150 at 0.15 on 5.2).
    ob, twin = adaptive_twin(pattern="WAVES", amplitude=0.02, pixel_size=0.1)
    for kw in (dict(resolution_mode="UNIFORM", resolution=40), dict(resolution_mode="ADAPTIVE", frames=range(1, 4))):
        reported = []
        ab.twin.make_twin(ob, shading="MESH", scene=clean_scene, pixel_size=0.1, progress=reported.append, **kw)
        assert reported[-1] == 1.0 and len(reported) > 6, reported
        assert all(0.0 < a <= b <= 1.0 for a, b in zip(reported, reported[1:])), reported
        assert any(0.0 < f < 0.95 * ab.build.UNIFORM_STEP_ENDS[0] for f in reported), reported  # during the evaluation
        if "frames" in kw:
            assert reported[:3] == pytest.approx([0.5 / 3, 1.0 / 3, 0.5]), reported  # one report per frame planned
    assert twin.get(ab.twin_plan.PIXEL_SIZE_KEY) is not None  # the last build was adaptive
    # The adaptive mesh's own steps: its topology arrays, its evaluation block by block, the writes.
    plan = ab.adaptive.stored_plan(twin.data)
    vertices = plan.topology().vertex_count
    assert vertices > ab.build.BLOCK_POINTS, vertices  # two blocks
    reported = []
    parts = ab.twin.teapot_parameters(ob.data)["parts"]
    bpy.data.meshes.remove(ab.adaptive.adaptive_mesh(plan, parts, progress=reported.append))
    ends = ab.build.ADAPTIVE_STEP_ENDS
    assert reported[-1] == 1.0 and reported[0] == ends[0], reported
    assert all(a <= b for a, b in zip(reported, reported[1:])), reported
    assert any(ends[0] < f < ends[1] for f in reported), reported


def test_camera_move_and_replan_change_the_rates(clean_scene, ab):
    cam = add_camera(clean_scene)
    ob, twin = adaptive_twin(pixel_size=1.0, pattern="WAVES", amplitude=0.02)
    before = ab.adaptive.stored_plan(twin.data)
    lines = ab.twin_panel.summary_lines(ab.twin_plan.summary(twin))
    assert any("Triangles" in line for line in lines)
    cam.location = (0.0, -12.0, 4.5)  # twice as close
    bpy.context.view_layer.update()
    bpy.context.view_layer.objects.active = twin
    assert bpy.ops.analytic_bump.replan_twin() == {"FINISHED"}
    after = ab.adaptive.stored_plan(twin.data)
    assert after.triangles > 1.5 * before.triangles, (before.summary(), after.summary())
    assert len(evaluated_mesh(twin)[1]) == after.triangles
    assert len([o for o in bpy.data.objects if o.analytic_bump.source == ob]) == 1
    cam.location = (0.0, -24.0, 9.0)  # back: the second re-plan builds a mesh again
    bpy.context.view_layer.update()
    assert bpy.ops.analytic_bump.replan_twin() == {"FINISHED"}
    assert ab.adaptive.stored_plan(twin.data).same_mesh(before)
    assert twin.data.name == ob.data.name + " · Displaced"  # not ".002" after two re-plans
    assert not [m for m in bpy.data.meshes if m.users == 0]


def test_replan_keeps_the_mesh_where_the_plan_builds_the_same_one(clean_scene, ab):
    """A camera that did not move (each frame of a still shot): Re-plan keeps the twin's mesh
    instead of building it again; a mesh that is not what the plan builds is rebuilt."""
    add_camera(clean_scene)
    ob, twin = adaptive_twin(pixel_size=2.0, pattern="WAVES", amplitude=0.02, shading="ANALYTIC")
    kept = twin.data
    kept["marker"] = 1
    bpy.context.view_layer.update()
    updated = []

    def seen(scene, depsgraph):
        updated.extend(u.id.name for u in depsgraph.updates if u.is_updated_geometry)

    bpy.app.handlers.depsgraph_update_post.append(seen)
    try:
        plan = ab.twin_plan.replan(twin, clean_scene)
        bpy.context.view_layer.update()
    finally:
        bpy.app.handlers.depsgraph_update_post.remove(seen)
    assert twin.data == kept and "marker" in twin.data
    assert twin.name not in updated, updated  # not evaluated again (nothing pushed into its modifier)
    assert ab.twin_plan.out_of_date(twin, clean_scene) == []
    # Vertices moved by hand (left Edit Mode): rebuilt as planned.
    twin.data.vertices[0].co.x += 0.1
    ab.twin_plan.replan(twin, clean_scene)
    assert "marker" not in twin.data and len(evaluated_mesh(twin)[1]) == plan.triangles
    # The analytic shading's attributes missing: rebuilt with them.
    twin.data["marker"] = 1
    twin.data.attributes.remove(twin.data.attributes[ab.build.CONTROL_POINTS[0]])
    ab.twin_plan.replan(twin, clean_scene)
    assert "marker" not in twin.data and twin.data.attributes.get(ab.build.CONTROL_POINTS[0]) is not None
    # Built for another teapot (its size, or its parts): rebuilt.
    for key, value in (("size", 2.0), ("parts", ["BODY"])):
        twin.data["marker"] = 1
        params = dict(twin.data[ab.build.PARAMETERS_KEY].to_dict(), **{key: value})
        twin.data[ab.build.PARAMETERS_KEY] = params
        ab.twin_plan.replan(twin, clean_scene)
        assert "marker" not in twin.data, key
    # Another plan: rebuilt.
    twin.data["marker"] = 1
    twin[ab.twin_plan.PIXEL_SIZE_KEY] = 1.0
    assert not ab.twin_plan.replan(twin, clean_scene).same_mesh(plan)
    assert "marker" not in twin.data


def test_the_panel_says_what_changed_since_the_plan(clean_scene, ab):
    """Each input of the plan, changed, is named (camera, render size, the twin's place, the
    height settings); nothing is while they are as planned; Re-plan clears it."""
    cam = add_camera(clean_scene)
    ob, twin = adaptive_twin(pattern="WAVES", amplitude=0.02)
    bpy.context.view_layer.update()  # recomputed, not changed
    assert ab.twin_plan.out_of_date(twin, clean_scene) == []
    cam.location.x += 0.5  # as a script moves it: matrix_world is stale until the scene is evaluated
    assert ab.twin_plan.out_of_date(twin, clean_scene) == ["the camera moved or changed"]
    clean_scene.render.resolution_percentage = 50
    twin.location.z += 0.25
    ob.analytic_bump.amplitude = 0.03
    changes = ab.twin_plan.out_of_date(twin, clean_scene)
    assert changes == ["the camera moved or changed", "the render size changed", "the twin moved",
                       "the height settings changed"]
    lines = ab.twin_panel.summary_lines(ab.twin_plan.summary(twin), changes)
    assert lines[-5:] == [ab.twin_panel.OUT_OF_DATE, *changes]
    bpy.context.view_layer.objects.active = twin
    assert bpy.ops.analytic_bump.replan_twin() == {"FINISHED"}
    assert ab.twin_plan.out_of_date(twin, clean_scene) == []
    # Its vertices moved by hand (Apply Scale, Edit Mode): named, and Re-plan builds it again.
    twin.data.vertices[0].co.z += 0.1
    now = time.monotonic() + 10.0  # past the checksum's cached answer (up to a second old)
    assert ab.twin_plan.out_of_date(twin, clean_scene, now=now) == [ab.plan_inputs.EDITED]
    assert bpy.ops.analytic_bump.replan_twin() == {"FINISHED"}
    assert ab.twin_plan.out_of_date(twin, clean_scene, now=now + 10.0) == []
    clean_scene.camera = None
    assert ab.twin_plan.out_of_date(twin, clean_scene) == ["the scene has no camera now"]
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution_mode="UNIFORM", resolution=4) == {"FINISHED"}
    assert ab.twin_plan.out_of_date(twin, clean_scene) == []  # a uniform twin has no plan to date


def test_the_operator_starts_from_the_twins_own_settings(clean_scene, ab):
    """What Add Displaced Twin starts from (a click, its redo panel, a script) for a teapot with a
    twin: the twin's shading, mode and pixel size or resolution, so that it does not turn an
    adaptive twin into a uniform one at the default resolution.  A resolution alone asks for a
    uniform twin; the shading stays the twin's."""
    add_camera(clean_scene)
    ob, twin = adaptive_twin(pixel_size=3.5, shading="ANALYTIC", pattern="WAVES")
    assert ab.twin.build_settings(twin) == {"shading": "ANALYTIC", "resolution_mode": "ADAPTIVE", "pixel_size": 3.5}
    bpy.context.view_layer.objects.active = ob
    assert bpy.ops.analytic_bump.add_displaced_twin() == {"FINISHED"}
    assert ab.twin.build_settings(twin) == {"shading": "ANALYTIC", "resolution_mode": "ADAPTIVE", "pixel_size": 3.5}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=5) == {"FINISHED"}
    assert ab.twin.build_settings(twin) == {"shading": "ANALYTIC", "resolution_mode": "UNIFORM", "resolution": 5}
    assert bpy.ops.analytic_bump.add_displaced_twin(pixel_size=2.0) == {"FINISHED"}
    assert ab.twin.build_settings(twin) == {"shading": "ANALYTIC", "resolution_mode": "ADAPTIVE", "pixel_size": 2.0}


def test_frame_range_plans_the_union(clean_scene, ab):
    """A camera going round the pot: frame 1 sees its front, frame 3 its back, so the plan for
    frames 1-3 is finer than either (per cell the larger rate of each frame's plan)."""
    cam = add_camera(clean_scene)
    cam.keyframe_insert("location", frame=1)
    cam.keyframe_insert("rotation_euler", frame=1)
    cam.location = (0.0, 24.0, 9.0)
    from mathutils import Vector

    cam.rotation_euler = (Vector((0.0, 0.0, 1.5)) - cam.location).to_track_quat("-Z", "Y").to_euler()
    cam.keyframe_insert("location", frame=3)
    cam.keyframe_insert("rotation_euler", frame=3)
    ob, twin = adaptive_twin(pattern="WAVES", amplitude=0.02)
    plans = []
    for f in (1, 3):
        clean_scene.frame_set(f)
        plans.append(ab.twin_plan.replan(twin, clean_scene))
    reported = []
    union = ab.twin_plan.replan(twin, clean_scene, frames=range(1, 4), progress=reported.append)
    assert reported == [1 / 3, 2 / 3, 1.0]  # the Re-plan button shows it on the cursor
    assert (union.rates >= np.maximum(plans[0].rates, plans[1].rates)).all()
    assert union.triangles > 1.2 * max(p.triangles for p in plans), [p.triangles for p in (*plans, union)]
    assert clean_scene.frame_current == 3  # restored
    assert len(evaluated_mesh(twin)[1]) == union.triangles
    # The panel's Re-plan re-plans over the same frames; moving the animated camera along them
    # does not make the plan out of date (it is not compared), another pattern does.
    assert "frames 1–3" in ab.twin_panel.summary_lines(ab.twin_plan.summary(twin))[0]
    bpy.context.view_layer.objects.active = twin
    assert bpy.ops.analytic_bump.replan_twin() == {"FINISHED"}
    assert (ab.adaptive.stored_plan(twin.data).rates == union.rates).all()
    clean_scene.frame_set(2)
    assert ab.twin_plan.out_of_date(twin, clean_scene) == []
    ob.analytic_bump.pattern = "SCALES"
    assert ab.twin_plan.out_of_date(twin, clean_scene) == ["the height settings changed"]


def test_frame_range_plans_each_frames_own_settings(clean_scene, ab):
    """An animated amplitude: the plan for frames 1-3 is at least as fine as frame 3's, where
    the amplitude is 30 times frame 1's (the union once used the settings of the frame it was
    asked at for every frame: 5,707 triangles, frame 1's plan, against 63,855 for frame 3)."""
    add_camera(clean_scene)
    ob, twin = adaptive_twin(pixel_size=1.0, pattern="WAVES", amplitude=0.002)
    s = ob.analytic_bump
    s.keyframe_insert("amplitude", frame=1)
    s.amplitude = 0.06
    s.keyframe_insert("amplitude", frame=3)
    clean_scene.frame_set(3)
    last = ab.twin_plan.replan(twin, clean_scene)
    clean_scene.frame_set(1)
    first = ab.twin_plan.replan(twin, clean_scene)
    union = ab.twin_plan.replan(twin, clean_scene, frames=range(1, 4))
    # Planned to the tolerance, frame 1 has the minimum rates (4,056 triangles on 5.2) and frame 3
    # 12,739 (the a-priori bound had 5,707 against 63,855).
    assert last.triangles > 2 * first.triangles, (first.triangles, last.triangles)
    assert (union.rates >= np.maximum(first.rates, last.rates)).all()
    assert clean_scene.frame_current == 1 and s.amplitude == pytest.approx(0.002)  # restored


def test_no_camera_gives_the_message(clean_scene, ab):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=4) == {"FINISHED"}
    with pytest.raises(RuntimeError, match="has no camera") as info:
        bpy.ops.analytic_bump.add_displaced_twin(resolution_mode="ADAPTIVE")
    assert "Traceback" not in str(info.value)  # the operator's report, not an uncaught error
    assert len(bpy.data.objects) == 1  # nothing half-made
    assert not [m for m in bpy.data.meshes if m.users == 0]


def test_the_comparison_shows_the_adaptive_twin(clean_scene, ab, addon, tmp_path):
    """``twin_adaptive`` in the comparison (--methods): planned for its camera, measured like
    the others (pixels seen, no NaN), its triangle count the plan's."""
    run = importlib.import_module(addon.__name__ + ".compare.run")
    height = importlib.import_module(addon.__name__ + ".core.height")
    hs = height.HeightSettings(pattern="SCALES", amplitude=0.01)
    metrics = run.run(run.Options(out_dir=str(tmp_path), settings=hs, resolution=8, width=320, height=120,
                                  samples=2, methods=("bump", "twin_adaptive")), progress=lambda f, m: None)
    entry = metrics["methods"]["twin_adaptive"]
    assert entry["pixels"] > 500 and entry["nan_pixels"] == 0
    twin = next(o for o in bpy.data.objects if o.get("analytic_bump_compare") == "twin_adaptive")
    assert entry["triangles"] == ab.adaptive.stored_plan(twin.data).triangles
