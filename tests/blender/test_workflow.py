"""The artist's workflow: cheap value edits, Scale/Rotation/Shear <-> L in the
settings, clamping, the offset wrap, presets, menus, preferences, the panels' draw code."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, groups="nodes.groups", sync="bump.sync", material="bump.material",
                         mapping="core.mapping", panel="ui.panel", presets="ui.presets", jobs="ui.jobs",
                         group_builds="ui.group_builds", prefs="ui.preferences", memory="mesh.memory",
                         twin_panel="ui.twin_panel", twin="bump.twin")


def _teapot(pattern="WAVES", twin=False, **kw):
    kw.setdefault("pole_fade", 0.0)  # the groups without the fade stage, named by the pattern alone
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern=pattern, **kw) == {"FINISHED"}
    if twin:
        assert bpy.ops.analytic_bump.add_displaced_twin(resolution=2) == {"FINISHED"}
        bpy.context.view_layer.objects.active = ob
    return ob


class _Counter:
    def __init__(self, module, name):
        self.module, self.name, self.calls = module, name, 0
        self.original = getattr(module, name)

    def __enter__(self):
        def counting(*a, **k):
            self.calls += 1
            return self.original(*a, **k)

        setattr(self.module, self.name, counting)
        return self

    def __exit__(self, *exc):
        setattr(self.module, self.name, self.original)


def test_value_edits_push_values_only(clean_scene, ab):
    """A slider step neither re-fingerprints nor rebuilds a group nor re-creates a link."""
    ob = _teapot("WAVES", twin=True)
    s = ob.analytic_bump
    tree = s.material.node_tree
    links = {link.as_pointer() for link in tree.links}
    groups = {g.as_pointer() for g in bpy.data.node_groups}
    node = ab.material.height_node(s.material)
    with _Counter(ab.groups, "fingerprint") as fp, _Counter(ab.material, "build") as build:
        for i in range(10):
            s.amplitude = 0.001 * (i + 1)
            s.waves_sharpness = 0.05 * i
            s.scale = (1.0 + i, 2.0)
            s.rotation = 0.1 * i
            s.offset = (0.1 * i, 0.0)
    assert fp.calls == 0 and build.calls == 0
    assert {link.as_pointer() for link in tree.links} == links
    assert {g.as_pointer() for g in bpy.data.node_groups} == groups
    assert node.inputs["Amplitude"].default_value == pytest.approx(0.010, abs=1e-7)  # float32 of 0.01
    L = ab.mapping.compose(10.0, 2.0, 0.9, 0.0)
    row = node.inputs["Pattern Matrix Row 1"].default_value
    np.testing.assert_allclose(row[:2], L[:2], atol=1e-6)  # float32 socket; measured 6e-8


def test_pattern_change_checks_groups_again(clean_scene, ab):
    ob = _teapot("WAVES")
    s = ob.analytic_bump
    with _Counter(ab.groups, "fingerprint") as fp:
        s.pattern = "DIMPLES"
    assert fp.calls > 0
    assert ab.material.height_node(s.material).node_tree.name.endswith("Dimples")


def _fingerprints_of_a_sync(ab, ob) -> int:
    with _Counter(ab.groups, "fingerprint") as fp:
        assert ab.sync.sync(ob) == ""
    return fp.calls


def test_a_sync_checks_each_group_once_however_many_twins(clean_scene, ab):
    """Every material and twin of a teapot asks for the same few groups; a sync fingerprints
    each once (``groups.batch``), so its checks do not grow with the twins.  Measured (5.2.4,
    the comparison's teapot with three twins): 119 ms a sync before, 22 ms after."""
    ob = _teapot("WAVES", twin=True)
    one = _fingerprints_of_a_sync(ab, ob)
    for shading in ("ANALYTIC", "MESH"):
        assert bpy.ops.analytic_bump.add_displaced_twin(resolution=2, shading=shading) == {"FINISHED"}
        bpy.context.view_layer.objects.active = ob
    assert len(ab.sync.twins_of(ob)) == 1  # the operator rebuilds the one twin ...
    ab.twin.make_twin(ob, 2, new=True)  # ... a script adds more (the comparison has three)
    ab.twin.make_twin(ob, 2, new=True, shading="ANALYTIC")
    assert len(ab.sync.twins_of(ob)) == 3
    three = _fingerprints_of_a_sync(ab, ob)
    # One twin: AB Bump (1: AB Height and AB Displace, the groups in use, are kept by their
    # content hash, with no fingerprint, so that the user's edit of them stays).  Three: the
    # analytic twins' AB Patch Frame and AB Bump · Exact (2 more); without the batch, more.
    assert (one, three) == (1, 3)


def test_an_edit_between_two_syncs_is_seen(clean_scene, ab):
    """``batch`` keeps its answers for one sync only: a group edited after it is not handed to
    a new twin by the next one (a fresh group is built for it), while the twin the user edited
    it on keeps the edit."""
    ob = _teapot("WAVES", twin=True)
    twin = ab.sync.twins_of(ob)[0]
    group = twin.modifiers[ab.sync.MODIFIER_NAME].node_group
    assert ab.sync.sync(ob) == "" and twin.modifiers[ab.sync.MODIFIER_NAME].node_group == group
    group.nodes.new("ShaderNodeMath").name = "the user's node"  # an edit
    other = ab.twin.make_twin(ob, 2, new=True)  # syncs
    fresh = other.modifiers[ab.sync.MODIFIER_NAME].node_group
    assert fresh != group and ab.groups.is_unedited(fresh) and "the user's node" in group.nodes
    assert twin.modifiers[ab.sync.MODIFIER_NAME].node_group == group


def test_a_group_removed_inside_a_batch_is_not_returned(clean_scene, ab):
    ob = _teapot("WAVES")
    group = ab.material.height_node(ob.analytic_bump.material).node_tree
    key = group[ab.groups.HASH_KEY]
    with ab.groups.batch():
        assert ab.sync.sync(ob) == ""  # its answers kept, the Height group's among them
        bpy.data.node_groups.remove(group)
        assert ab.sync.sync(ob) == ""  # a new group, not the removed one (no ReferenceError)
    rebuilt = ab.material.height_node(ob.analytic_bump.material).node_tree
    assert rebuilt[ab.groups.HASH_KEY] == key and ab.groups.is_unedited(rebuilt)


def test_scale_rotation_shear_and_matrix_stay_in_step(clean_scene, ab):
    ob = _teapot("WAVES")
    s = ob.analytic_bump
    s.scale = (3.0, -2.0)
    s.rotation = math.radians(30)
    s.shear = 0.5
    np.testing.assert_allclose(s.matrix, ab.mapping.compose(3.0, -2.0, math.radians(30), 0.5), atol=1e-6)
    s.matrix = (0.0, -1.0, 2.0, 0.0)  # a script (or the Advanced rows) sets L
    np.testing.assert_allclose((*s.scale, s.rotation, s.shear), (2.0, 1.0, math.pi / 2, 0.0), atol=1e-6)
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", matrix=(1.0, 0.5, 0.0, 2.0)) == {"FINISHED"}
    np.testing.assert_allclose((*s.scale, s.rotation, s.shear), (1.0, 2.0, 0.0, 0.25), atol=1e-6)


def test_out_of_range_values_are_refused_and_offset_wraps(clean_scene, ab):
    ob = _teapot("WAVES")
    s = ob.analytic_bump
    amplitude = s.amplitude
    s.amplitude = 1e6
    assert s.amplitude == amplitude and "refused" in s.error  # outside core.height.AMPLITUDE_LIMIT
    s.pole_fade = 7.0
    assert s.pole_fade == 0.0 and "Pole Fade = 7 is outside" in s.error
    s.period_max = (2.0, 1.0)
    s.offset = (12.25, -0.25)
    np.testing.assert_allclose(s.offset, (0.25, 0.75), atol=1e-6)
    # the operator sets t and B together: t is not wrapped against the old B on the way in
    s.period_max = (1.0, 1.0)
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", offset=(1.5, 0.0), period_max=(2.0, 1.0),
                                                   period_min=(0.0, 0.0)) == {"FINISHED"}
    np.testing.assert_allclose(s.offset, (1.5, 0.0))
    rna = s.bl_rna.properties
    assert rna["amplitude"].subtype == "DISTANCE" and rna["pole_fade"].subtype == "FACTOR"
    assert rna["rotation"].subtype == "ANGLE"


def test_presets_apply_and_save(clean_scene, ab, tmp_path):
    ob = _teapot("WAVES")
    s = ob.analytic_bump
    shipped = sorted(os.listdir(ab.presets.SHIPPED_DIR))
    assert shipped == ["Dimples.py", "Rough.py", "Scales.py", "Scratches.py", "Tiles.py", "Waves.py"]
    r = bpy.ops.script.execute_preset(filepath=os.path.join(ab.presets.SHIPPED_DIR, "Scales.py"),
                                      menu_idname=ab.presets.AB_MT_height_presets.bl_idname)
    assert r == {"FINISHED"}
    assert s.pattern == "SCALES" and s.amplitude == pytest.approx(0.008)
    assert ab.material.height_node(s.material).node_tree.name.endswith("Scales")
    s.amplitude, s.scales_rows, s.rotation = 0.0123, 20, 0.5
    assert bpy.ops.analytic_bump.height_preset_add(name="My Scales") == {"FINISHED"}
    path = os.path.join(ab.presets.user_dir(), "My_Scales.py")
    assert os.path.exists(path), os.listdir(ab.presets.user_dir())
    s.amplitude, s.scales_rows, s.rotation = 0.05, 4, 0.0
    menu = ab.presets.AB_MT_height_presets.bl_idname
    assert bpy.ops.script.execute_preset(filepath=path, menu_idname=menu) == {"FINISHED"}
    assert (s.amplitude, s.scales_rows) == (pytest.approx(0.0123), 20) and s.rotation == pytest.approx(0.5)


def test_group_build_job_cancels_cleanly(clean_scene, ab):
    """The modal job's steps and its Esc path, run headless: nothing new left, pattern restored."""
    ob = _teapot("WAVES")
    s = ob.analytic_bump
    before = {g.name for g in bpy.data.node_groups}
    with ab.sync.suspended():
        s.pattern = "TILES"
    needed = ab.group_builds.missing_groups(ob)
    assert [label for label, _ in needed] == ["building AB Height · Tiles"]
    job = ab.group_builds.build_job(ob, needed)
    assert job.step() and job.stage.startswith("building")
    assert job.step()  # the group is built now
    assert {g.name for g in bpy.data.node_groups} - before
    job.abort()  # Esc
    assert {g.name for g in bpy.data.node_groups} == before
    assert s.pattern == "WAVES"
    assert ab.material.height_node(s.material).node_tree.name.endswith("Waves")


def test_group_build_job_runs_to_the_end(clean_scene, ab):
    ob = _teapot("WAVES")
    s = ob.analytic_bump
    with ab.sync.suspended():
        s.pattern = "DIMPLES"
    job = ab.group_builds.build_job(ob, ab.group_builds.missing_groups(ob))
    stages = []
    ab.jobs.run_now(job, log=stages.append)
    assert stages[-1].endswith("updating the material and twins") and job.finished
    assert ab.material.height_node(s.material).node_tree.name.endswith("Dimples")


def test_menus_preferences_and_modifier_groups(clean_scene, ab, addon):
    from importlib import import_module

    menus = import_module(f"{addon.__name__}.operators.menus")
    log = []
    menus.AB_MT_object.draw(type("M", (), {"layout": _Layout(log)})(), bpy.context)
    assert [x for kind, x in log if kind == "operator"] == [
        "mesh.primitive_bezier_teapot_add", "analytic_bump.add_bump_material", "analytic_bump.add_displaced_twin",
        "analytic_bump.compare"]
    for menu in (bpy.types.VIEW3D_MT_object, bpy.types.VIEW3D_MT_object_context_menu, bpy.types.NODE_MT_add):
        assert any(getattr(f, "__module__", "").startswith(addon.__name__) for f in menu._dyn_ui_initialize()), menu
    assert ab.prefs.get() is not None
    prefs = ab.prefs.get()
    prefs.memory_budget_gib = 0.001  # ~1 MiB: a 64-segment teapot no longer fits
    try:
        with pytest.raises(RuntimeError, match=r"your memory budget \(Preferences › Add-ons › Analytic Bump\) is 1 MiB; lower the resolution or raise the budget"):
            bpy.ops.mesh.primitive_bezier_teapot_add(resolution=64)
    finally:
        prefs.memory_budget_gib = 0.0
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=64) == {"FINISHED"}
    ob = _teapot("WAVES", twin=True)
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    assert twin.modifiers["AB Displace"].node_group.is_modifier


# -- the panels' draw code against a real context ---------------------------------------------

class _Layout:
    """Stands in for UILayout (headless Blender has no region to draw into): every call returns
    a layout again; ``prop`` checks the property exists on the real owner, ``operator`` the
    operator, ``menu`` the menu -- the mistakes a draw function makes at run time."""

    def __init__(self, log):
        self.log = log

    def __getattr__(self, name):
        def call(*args, **kw):
            if name == "prop":
                owner, prop = args[0], args[1]
                assert prop in owner.bl_rna.properties, f"{type(owner).__name__} has no {prop!r}"
            elif name == "operator":
                category, op = args[0].split(".")
                assert hasattr(getattr(bpy.ops, category), op), args[0]
            elif name == "menu":
                assert hasattr(bpy.types, args[0]), args[0]
            self.log.append((name, args[1] if name == "prop" else (args[0] if args else kw.get("text"))))
            return _Layout(self.log)

        return call

    def __setattr__(self, name, value):
        if name == "log":
            object.__setattr__(self, name, value)


def _draw_all(ab, context):
    drawn = {}
    for cls in (*ab.panel.CLASSES, *ab.twin_panel.CLASSES):
        if hasattr(cls, "poll") and not cls.poll(context):
            continue
        log = []
        panel = type("P", (), {"layout": _Layout(log)})()
        if hasattr(cls, "draw_header_preset"):
            cls.draw_header_preset(panel, context)
        cls.draw(panel, context)
        drawn[cls.__name__] = log
    return drawn


@pytest.mark.parametrize("what", ["teapot", "twin", "plain", "none", "orphan"])
def test_every_panel_draws(clean_scene, ab, what):
    if what in ("teapot", "twin", "orphan"):
        ob = _teapot("SCALES", twin=True)
        if what in ("twin", "orphan"):
            bpy.context.view_layer.objects.active = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
        if what == "orphan":
            bpy.data.objects.remove(ob)
    elif what == "plain":
        bpy.ops.mesh.primitive_cube_add()
    drawn = _draw_all(ab, bpy.context)
    assert "AB_PT_main" in drawn
    if what == "none":
        assert set(drawn) == {"AB_PT_main"}
        return
    if what == "plain":  # a mesh the add-on cannot shade: one line saying what to do, no settings
        assert set(drawn) == {"AB_PT_main"}
        log = drawn["AB_PT_main"]
        assert [kind for kind, _ in log] == ["operator", "label"], log
        assert log[0][1] == "mesh.primitive_bezier_teapot_add"
        assert log[1][1] == "Cube is not a Bézier teapot: add one (Add › Mesh › Bézier Teapot)"
        return
    if what == "orphan":  # a twin whose teapot was deleted: nothing to edit, and why
        assert set(drawn) <= {"AB_PT_main", "AB_PT_adaptive_twin"}
        assert not [p for log in drawn.values() for kind, p in log if kind == "prop"]
        assert any("deleted teapot" in str(text) for kind, text in drawn["AB_PT_main"] if kind == "label")
        return
    props = {p for log in drawn.values() for kind, p in log if kind == "prop"}
    assert {"pattern", "amplitude", "scale", "rotation", "shear", "offset", "use_raw_matrix"} <= props
    assert "scales_rows" in props
    ob = bpy.context.active_object
    s = (ob.analytic_bump.source or ob).analytic_bump
    s.use_raw_matrix = True
    props = {p for log in _draw_all(ab, bpy.context).values() for kind, p in log if kind == "prop"}
    assert "matrix" in props and "scale" not in props


def test_the_adaptive_twin_panel_says_its_plan_is_out_of_date(clean_scene, ab):
    """Drawn as the sidebar draws it: the plan's lines, then, once the camera has moved, what
    changed (marked) and Re-plan."""
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    clean_scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (0.0, -24.0, 9.0), (1.2, 0.0, 0.0)
    clean_scene.camera = cam
    clean_scene.render.resolution_x, clean_scene.render.resolution_y = 320, 180
    ob = _teapot("WAVES")
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution_mode="ADAPTIVE", pixel_size=8.0) == {"FINISHED"}
    bpy.context.view_layer.objects.active = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    labels = [t for kind, t in _draw_all(ab, bpy.context)["AB_PT_adaptive_twin"] if kind == "label"]
    assert labels[0].startswith("Planned for 8 px") and not any("Out of date" in t for t in labels)
    cam.location.z += 1.0
    bpy.context.view_layer.update()
    log = _draw_all(ab, bpy.context)["AB_PT_adaptive_twin"]
    labels = [t for kind, t in log if kind == "label"]
    assert labels[-2:] == ["Out of date since it was planned:", "the camera moved or changed"]
    assert ("operator", "analytic_bump.replan_twin") in log


@pytest.mark.parametrize("linked", [False, True])
def test_a_duplicated_teapot_gets_its_own_materials(clean_scene, ab, linked):
    """Shift+D (and Alt+D, sharing the mesh) share the teapot's materials, and a teapot and its
    twin duplicated together share the twin's analytic material; the settings stay per object.
    Editing the copy gives it its own materials (on the object where the mesh is shared), and
    the original keeps its pattern, values and drivers."""
    ob = _teapot("SCALES", amplitude=0.05)
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=2, shading="ANALYTIC") == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    originals = {o: o.analytic_bump.material for o in (ob, twin)}
    bpy.ops.object.select_all(action="DESELECT")
    for o in (ob, twin):
        o.select_set(True)
    bpy.context.view_layer.objects.active = ob
    assert bpy.ops.object.duplicate(linked=linked) == {"FINISHED"}
    copy = bpy.context.active_object
    copy_twin = next(o for o in bpy.context.selected_objects if o != copy)
    assert copy_twin.analytic_bump.source == copy  # Blender remaps the pointer to the copy
    assert copy.analytic_bump.material == originals[ob]  # shared, as Blender duplicates
    copy.analytic_bump.amplitude = 0.01  # a value edit: the push path
    copy.analytic_bump.pattern = "DIMPLES"  # a structural one: the full sync
    for o, c in ((ob, copy), (twin, copy_twin)):
        mat = o.analytic_bump.material
        assert mat == originals[o] and o.material_slots[0].material == mat
        assert c.analytic_bump.material not in (None, mat) and c.material_slots[0].material == c.analytic_bump.material
        node = ab.material.height_node(mat)
        assert node.node_tree.name.endswith("Scales") and node.inputs["Amplitude"].default_value == pytest.approx(0.05)
        assert {v.targets[0].id for fc in mat.node_tree.animation_data.drivers for v in fc.driver.variables} == {ob}
        node = ab.material.height_node(c.analytic_bump.material)
        assert node.node_tree.name.endswith("Dimples") and node.inputs["Amplitude"].default_value == pytest.approx(0.01)
    assert (copy.material_slots[0].link == "OBJECT") == linked


def test_comparison_stopped_between_stages_leaves_nothing(clean_scene, ab, addon, tmp_path):
    """What Esc does to the comparison job: close the stage generator, clean up."""
    from importlib import import_module

    run = import_module(f"{addon.__name__}.compare.run")
    core_height = import_module(f"{addon.__name__}.core.height")
    objects, scenes = set(bpy.data.objects.keys()), set(bpy.data.scenes.keys())
    meshes, cameras = set(bpy.data.meshes.keys()), set(bpy.data.cameras.keys())
    opts = run.Options(out_dir=str(tmp_path), settings=core_height.HeightSettings(pattern="WAVES"), resolution=2,
                       twin_resolution=2, width=64, height=32, samples=1, methods=("bump", "displacement"))
    steps = run.stages(opts)
    assert next(steps)[1] == "building the scene"
    assert next(steps)[1].startswith("timing")  # the scene is built now
    assert run.SCENE_NAME in bpy.data.scenes
    steps.close()
    run.cleanup(str(tmp_path))
    assert set(bpy.data.scenes.keys()) == scenes and set(bpy.data.objects.keys()) == objects
    assert set(bpy.data.meshes.keys()) == meshes and set(bpy.data.cameras.keys()) == cameras
    assert not list(tmp_path.iterdir())


def test_comparison_summary_for_the_sidebar(ab, addon):
    from importlib import import_module

    compare_op = import_module(f"{addon.__name__}.operators.compare")
    metrics = {"methods": {"bump": {"angle_deg": {"median": 0.0191, "p95": 0.797, "max": 11.5}, "render_s": 1.98},
                           "bump_node": {"angle_deg": {"median": None, "p95": None, "max": None}}}}
    assert compare_op.summary_lines(metrics).splitlines() == [
        "Analytic bump: 0.019° median, 0.80° p95, 1.98 s", "Bump node: no pixels"]
    props = bpy.ops.analytic_bump.compare.get_rna_type().properties
    for name in ("out_dir", "resolution", "twin_resolution", "width", "height", "samples", "methods"):
        assert props[name].description, name  # every dialog property says what it does


def test_manifest_permissions_and_tags():
    import tomllib

    from ..conftest import REPO

    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text())
    assert "files" in manifest["permissions"] and manifest["permissions"]["files"]
    # no website until the project has a public page; if one is given it must be a real URL
    assert manifest.get("website", "https://").startswith("https://")
    assert {"Add Mesh", "Material", "Node"} <= set(manifest["tags"])
