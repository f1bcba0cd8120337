"""What the user made stays theirs and what they set is what renders: the user's material kept,
a twin recognised by its tag, Apply Scale followed, drift from the teapot refused or followed,
state reset when a file loads, and a comparison that leaves the user's scene and screen alone."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, sync="bump.sync", twin="bump.twin", material="bump.material",
                         animation="bump.animation", session="bump.session", build="mesh.build",
                         checksum="mesh.checksum", compat="studio.compat", run="compare.run", jobs="ui.jobs",
                         topology="core.adaptive_topology", groups="nodes.groups")


def _teapot(resolution=4, size=1.0, **settings):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=resolution, size=size) == {"FINISHED"}
    ob = bpy.context.active_object
    if settings:
        assert bpy.ops.analytic_bump.add_bump_material(**settings) == {"FINISHED"}
    return ob


def _twin(ob, **kw):
    bpy.context.view_layer.objects.active = ob
    before = set(bpy.data.objects)
    assert bpy.ops.analytic_bump.add_displaced_twin(**{"resolution": 4, **kw}) == {"FINISHED"}
    new = set(bpy.data.objects) - before
    return new.pop() if new else None


def _select(*obs, active):
    for o in bpy.context.view_layer.objects:
        o.select_set(o in obs)
    bpy.context.view_layer.objects.active = active


def _gold(ab):
    gold = bpy.data.materials.new("MyGold")
    tree = ab.compat.node_tree(gold)
    bsdf = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = (1.0, 0.7, 0.2, 1.0)
    bsdf.inputs["Metallic"].default_value = 1.0
    return gold, bsdf.name


def _reload(tmp_path):
    path = str(tmp_path / "kept.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)


# -- item 4: the user's material ------------------------------------------------------------------

def test_add_bump_material_bumps_the_users_material_and_keeps_it(clean_scene, ab, tmp_path):
    ob = _teapot()
    gold, bsdf_name = _gold(ab)
    ob.data.materials.append(gold)
    assert bpy.ops.analytic_bump.add_bump_material(pattern="SCALES", amplitude=0.02) == {"FINISHED"}
    assert ob.material_slots[0].material == gold
    tree = gold.node_tree
    bsdf = tree.nodes[bsdf_name]
    assert tuple(bsdf.inputs["Base Color"].default_value) == pytest.approx((1.0, 0.7, 0.2, 1.0))
    assert bsdf.inputs["Metallic"].default_value == 1.0
    normal = bsdf.inputs["Normal"]
    assert normal.is_linked and normal.links[0].from_node.name == ab.material.BUMP_NODE_NAME
    # Re-applying (another pattern, then the same again) adds no nodes and no groups.
    assert bpy.ops.analytic_bump.add_bump_material(pattern="TILES") == {"FINISHED"}
    counts = len(tree.nodes), len(tree.links), len(bpy.data.node_groups), len(bpy.data.materials)
    assert bpy.ops.analytic_bump.add_bump_material(pattern="TILES") == {"FINISHED"}
    assert (len(tree.nodes), len(tree.links), len(bpy.data.node_groups), len(bpy.data.materials)) == counts
    name = ob.name
    _reload(tmp_path)
    gold = bpy.data.materials["MyGold"]
    ob = bpy.data.objects[name]
    assert ob.material_slots[0].material == gold and gold.users >= 1
    color = gold.node_tree.nodes[bsdf_name].inputs["Base Color"].default_value
    assert tuple(color) == pytest.approx((1.0, 0.7, 0.2, 1.0))


def test_a_material_shared_with_another_object_is_left_as_it_was(clean_scene, ab):
    """Bumping a material that another object also wears would bump (and, without the
    teapot's attributes, break) that object too: the teapot gets a copy, the original stays."""
    ob = _teapot()
    gold, bsdf_name = _gold(ab)
    ob.data.materials.append(gold)
    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    cube.data.materials.append(gold)
    nodes = len(gold.node_tree.nodes)
    bpy.context.view_layer.objects.active = ob
    assert bpy.ops.analytic_bump.add_bump_material(pattern="SCALES") == {"FINISHED"}
    assert cube.material_slots[0].material == gold and len(gold.node_tree.nodes) == nodes
    mine = ob.material_slots[0].material
    assert mine != gold and mine.name.startswith("MyGold")
    assert mine.node_tree.nodes[bsdf_name].inputs["Normal"].is_linked


# -- item 7: a twin is recognised by its tag --------------------------------------------------------

def test_copy_modifiers_from_a_twin_does_not_lock_its_teapot_out(clean_scene, ab):
    ob = _teapot(pattern="SCALES")
    twin = _twin(ob)
    _select(ob, twin, active=twin)
    assert bpy.ops.object.make_links_data(type="MODIFIERS") == {"FINISHED"}
    assert ob.modifiers.get(ab.sync.MODIFIER_NAME) is not None
    assert not ab.twin.is_orphan(ob)
    _select(ob, active=ob)
    assert bpy.ops.analytic_bump.add_bump_material(pattern="TILES") == {"FINISHED"}
    assert ob.analytic_bump.pattern == "TILES"
    # the twin itself is still one, and still an orphan once its teapot goes
    assert ab.twin.is_twin(twin) and not ab.twin.is_twin(ob)
    assert "displaces by its group's own values" in ab.sync.stray_displace(ob)  # the panel's note
    bpy.data.objects.remove(ob)
    assert ab.twin.is_orphan(twin)


# -- item 11: state that belongs to the file --------------------------------------------------------

def test_module_state_is_reset_when_a_file_loads(clean_scene, ab, addon, tmp_path):
    _teapot(pattern="SCALES")
    assert ab.sync.last_structure and ab.sync._fade_variant
    ab.sync._suspended = 3  # as left by a script that loaded a file inside ``suspended()``
    ab.animation._object_count[0] = 1000
    ab.topology._pieces.put(("stale",), object(), 8)
    ab.jobs._current = ab.jobs.Job(title="a job of the file before", steps=iter(()))  # its modal gone with it
    bpy.ops.wm.read_homefile(use_empty=True)
    assert ab.jobs.current() is None
    assert ab.sync._suspended == 0
    assert not ab.sync.last_structure and not ab.sync._fade_variant
    assert ab.animation._object_count[0] <= len(bpy.data.objects)
    assert ab.topology._pieces.get(("stale",)) is None
    # the handler is there once, and a second register does not add another
    ab.session.register()
    assert list(bpy.app.handlers.load_post).count(ab.session.on_load_post) == 1


def test_module_state_is_reset_on_unregister(clean_scene, ab, addon):
    _teapot(pattern="SCALES")
    ab.topology._pieces.put(("stale",), object(), 8)
    addon.unregister()
    try:
        assert not ab.sync.last_structure and not ab.sync._fade_variant
        assert ab.topology._pieces.get(("stale",)) is None
        assert not [h for h in bpy.app.handlers.load_post
                    if getattr(h, "__module__", "").startswith(addon.__name__)]
    finally:
        addon.register()


def test_module_state_of_other_modules_is_reset(clean_scene, ab, addon):
    """The caches keyed by mesh or object name go on a file load; what registration installs
    (the UI's long-work handler, the Preferences' memory budget) goes on unregister."""
    more = addon_modules(addon, group_builds="ui.group_builds", memory="mesh.memory",
                         applied_scale="bump.applied_scale")
    ob = _teapot(pattern="SCALES")
    more.applied_scale._verdicts[(0, "stale")] = "a mesh of the file before"
    ab.checksum.is_edited(ob.data)
    assert ab.checksum._cache and more.applied_scale._verdicts
    bpy.ops.wm.read_homefile(use_empty=True)
    assert not ab.checksum._cache and not more.applied_scale._verdicts
    assert ab.sync._long_work is more.group_builds.long_work  # sync's one handler, set through its API
    more.memory.set_budget(1 << 20)
    addon.unregister()
    try:
        assert ab.sync._long_work is None
        assert more.memory._budget_bytes is None
    finally:
        addon.register()
    assert ab.sync._long_work is more.group_builds.long_work


def test_a_file_with_an_orphan_twin_loads_without_driver_errors(clean_scene, ab, tmp_path, capfd):
    """An analytic twin's material holds drivers too; with its teapot deleted they are muted,
    and stay muted through a save and a load (an unmuted one divides 0 by 0 and says so)."""
    ob = _teapot(pattern="SCALES", amplitude=0.02)
    name = _twin(ob, shading="ANALYTIC").name
    bpy.data.objects.remove(ob)
    path = str(tmp_path / "orphan.blend")
    capfd.readouterr()
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    bpy.context.scene.frame_set(2)
    out, err = capfd.readouterr()
    assert "Error in Driver" not in out + err
    assert ab.twin.is_orphan(bpy.data.objects[name])


# -- item 6: the comparison leaves the user's scene, data and screen as they were --------------------

_COMPARE = dict(resolution=4, twin_resolution=6, width=96, height=40, samples=1,
                methods={"bump", "bump_exact", "displacement"})
_COUNTED = ("meshes", "materials", "objects", "images", "node_groups", "curves", "cameras", "lights",
            "worlds", "scenes")


def _counts():
    return {name: len(getattr(bpy.data, name)) for name in _COUNTED}


def test_comparison_leaves_the_users_scene_screen_and_data_as_they_were(clean_scene, ab, tmp_path):
    ob = _teapot(size=2.0, pattern="SCALES", amplitude=0.02, bump_model="EXACT", frame="PATCH")
    users_scene = bpy.context.window.scene
    areas = [(a.type, getattr(a, "ui_type", "")) for a in bpy.context.screen.areas]
    assert areas  # the default screen, a Timeline among its areas
    assert bpy.ops.analytic_bump.compare(out_dir=str(tmp_path), **_COMPARE) == {"FINISHED"}
    assert bpy.context.window.scene == users_scene and bpy.context.scene == users_scene
    assert [(a.type, getattr(a, "ui_type", "")) for a in bpy.context.screen.areas] == areas
    first = _counts()
    bpy.context.view_layer.objects.active = ob
    assert bpy.ops.analytic_bump.compare(out_dir=str(tmp_path), **_COMPARE) == {"FINISHED"}
    assert _counts() == first
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["mesh"]["size"] == pytest.approx(2.0)
    assert metrics["bump"] == {"bump_model": "EXACT", "frame": "PATCH"}
    bump = next(o for o in bpy.data.scenes[ab.run.SCENE_NAME].objects if o.get("analytic_bump_compare") == "bump")
    assert (bump.analytic_bump.bump_model, bump.analytic_bump.frame) == ("EXACT", "PATCH")
    assert bump.dimensions.x == pytest.approx(ob.dimensions.x, rel=1e-3)


def test_comparison_refuses_an_orphan_twin_and_says_file_errors_in_words(clean_scene, ab, tmp_path):
    ob = _teapot(pattern="SCALES")
    twin = _twin(ob)
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")
    bpy.context.view_layer.objects.active = ob
    with pytest.raises(RuntimeError) as caught:
        bpy.ops.analytic_bump.compare(out_dir=str(blocker), **_COMPARE)
    assert "Errno" not in str(caught.value) and "is a file, not a folder" in str(caught.value)
    bpy.data.objects.remove(ob)
    bpy.context.view_layer.objects.active = twin
    scenes = len(bpy.data.scenes)
    with pytest.raises(RuntimeError, match="twin of a deleted teapot"):
        bpy.ops.analytic_bump.compare(out_dir=str(tmp_path), **_COMPARE)
    assert len(bpy.data.scenes) == scenes and not os.path.exists(tmp_path / "metrics.json")


# -- item 8: Apply Scale on the teapot ---------------------------------------------------------------

def _vectors(mesh, name):
    """A vector attribute's values (N, 3), or a colour attribute's (N, 4: the packed control points)."""
    attr = mesh.attributes[name]
    key, width = ("color", 4) if attr.data_type == "FLOAT_COLOR" else ("vector", 3)
    out = np.empty(width * len(attr.data), np.float32)
    attr.data.foreach_get(key, out)
    return out.reshape(-1, width)


def _apply_scale(ob, scale):
    _select(ob, active=ob)
    ob.scale = scale
    assert bpy.ops.object.transform_apply(location=False, rotation=False, scale=True) == {"FINISHED"}


def test_apply_scale_on_the_teapot_is_followed_by_its_attributes_and_its_twin(clean_scene, ab):
    ob = _teapot(size=1.0, pattern="SCALES", amplitude=0.01, frame="PATCH")
    twin = _twin(ob)
    _apply_scale(ob, (2.0, 2.0, 2.0))
    bpy.context.view_layer.update()  # what a redraw does: the depsgraph handler follows the scale
    truth = ab.build.teapot_mesh(4, size=2.0, name="truth")
    try:
        for name in ("dp_du", "dp_dv", ab.build.CONTROL_POINTS[5]):
            # float32 of the same products: measured equal to 2.4e-7 relative
            np.testing.assert_allclose(_vectors(ob.data, name), _vectors(truth, name), rtol=0, atol=2e-6)
    finally:
        bpy.data.meshes.remove(truth)
    assert ab.twin.teapot_parameters(ob.data)["size"] == pytest.approx(2.0)
    assert not ab.checksum.is_edited(ob.data, now=1e9)
    bpy.context.view_layer.objects.active = twin
    assert bpy.ops.analytic_bump.add_displaced_twin() == {"FINISHED"}
    assert ab.twin.teapot_parameters(twin.data)["size"] == pytest.approx(2.0)
    rest = np.empty(3 * len(twin.data.vertices), np.float32)
    twin.data.vertices.foreach_get("co", rest)
    truth = ab.build.teapot_mesh(int(twin.data[ab.build.PARAMETERS_KEY]["resolution"]), size=2.0, name="truth")
    built = np.empty(3 * len(truth.vertices), np.float32)
    truth.vertices.foreach_get("co", built)
    bpy.data.meshes.remove(truth)
    # the size found from float32 vertices is 2 to about 1e-7: measured 4.8e-7 apart at most
    np.testing.assert_allclose(rest, built, rtol=0, atol=2e-6)


def test_an_unequal_apply_scale_is_said_for_every_frame(clean_scene, ab, addon):
    panel = addon_modules(addon, panel="ui.panel").panel
    ob = _teapot(pattern="SCALES", amplitude=0.01)
    _twin(ob)
    _apply_scale(ob, (1.0, 1.0, 1.5))
    for frame in ("MESH", "PATCH"):
        assert panel.frame_note(ob, frame)
    _select(ob, active=ob)
    with pytest.raises(RuntimeError, match="scaled unequally"):
        bpy.ops.analytic_bump.add_displaced_twin()


# -- item 10: what drifts from the teapot -----------------------------------------------------------

def _evaluated(ob):
    dg = bpy.context.evaluated_depsgraph_get()
    mesh = ob.evaluated_get(dg).to_mesh()
    out = np.empty(3 * len(mesh.vertices), np.float32)
    mesh.vertices.foreach_get("co", out)
    ob.evaluated_get(dg).to_mesh_clear()
    return out


def test_an_ab_displace_modifier_added_by_hand_gets_the_teapots_settings(clean_scene, ab):
    ob = _teapot(pattern="SCALES", amplitude=0.03)
    twin = _twin(ob)
    displaced = _evaluated(twin)
    group = twin.modifiers[ab.sync.MODIFIER_NAME].node_group
    twin.modifiers.remove(twin.modifiers[ab.sync.MODIFIER_NAME])
    mod = twin.modifiers.new("GeometryNodes", "NODES")  # Add Modifier › Geometry Nodes, its group picked
    mod.node_group = group
    bpy.context.view_layer.update()
    np.testing.assert_allclose(_evaluated(twin), displaced, rtol=0, atol=1e-6)  # the same floats: 0 measured
    ob.analytic_bump.amplitude = 0.0
    bpy.context.view_layer.update()
    rest = np.empty(3 * len(twin.data.vertices), np.float32)
    twin.data.vertices.foreach_get("co", rest)
    np.testing.assert_allclose(_evaluated(twin), rest, rtol=0, atol=1e-6)  # and follows them


def test_a_users_edit_inside_a_generated_group_is_kept_on_the_next_sync(clean_scene, ab, tmp_path):
    ob = _teapot(pattern="SCALES", amplitude=0.02)
    node = ab.material.height_node(ob.analytic_bump.material)
    group = node.node_tree
    edited = next(n for n in group.nodes if n.bl_idname == "ShaderNodeMath"
                  and any(not i.is_linked for i in n.inputs if hasattr(i, "default_value")))
    sock = next(i for i in edited.inputs if not i.is_linked and hasattr(i, "default_value"))
    sock.default_value += 0.125  # the user's edit
    groups = len(bpy.data.node_groups)
    ob.analytic_bump.pattern = "SCALES"  # a full sync, as any structural change makes
    assert bpy.ops.analytic_bump.add_bump_material(pattern="SCALES", amplitude=0.02) == {"FINISHED"}
    assert node.node_tree == group and len(bpy.data.node_groups) == groups
    assert not ab.groups.is_unedited(group)
    # Another pattern needs another group: the edited one is kept in the file, not lost on save.
    ob.analytic_bump.pattern = "TILES"
    assert node.node_tree != group and group.use_fake_user


def test_a_twins_own_settings_set_by_a_script_do_not_reach_its_material(clean_scene, ab):
    ob = _teapot(pattern="SCALES", amplitude=0.02)
    twin = _twin(ob, shading="ANALYTIC")
    teapot_group = ab.material.height_node(ob.analytic_bump.material).node_tree
    twin.analytic_bump.pattern = "TILES"
    twin.analytic_bump.amplitude = 0.05
    shading = twin.analytic_bump.material
    assert ab.material.height_node(shading).node_tree.name == teapot_group.name
    assert ab.material.height_node(shading).inputs["Amplitude"].default_value == pytest.approx(0.02)
    assert ob.name in twin.analytic_bump.error


def test_with_two_twins_add_displaced_twin_rebuilds_the_active_one(clean_scene, ab):
    ob = _teapot(pattern="SCALES", amplitude=0.02)
    first = _twin(ob, resolution=4)
    second = first.copy()  # Shift+D
    second.data = first.data.copy()
    bpy.context.scene.collection.objects.link(second)
    second.location.x += 5.0
    _select(second, active=second)
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=6) == {"FINISHED"}
    res = ab.build.PARAMETERS_KEY
    assert (first.data[res]["resolution"], second.data[res]["resolution"]) == (4, 6)
    assert second.location.x == pytest.approx(first.location.x + 5.0)


def test_twins_of_a_file_from_before_the_tag_are_tagged_on_load(clean_scene, ab, tmp_path):
    ob = _teapot(pattern="SCALES")
    twin = _twin(ob)
    orphan = ab.twin.make_twin(ob, 2, new=True)
    for o in (twin, orphan):
        del o[ab.twin.TWIN_KEY]  # as saved before twins were tagged
    names = twin.name, orphan.name, ob.name
    orphan.analytic_bump.source = None  # its teapot deleted then
    _reload(tmp_path)
    twin, orphan, ob = (bpy.data.objects[n] for n in names)
    assert ab.twin.is_twin(twin) and ab.twin.is_orphan(orphan) and not ab.twin.is_twin(ob)
