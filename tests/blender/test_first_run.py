"""A newcomer's first minutes (docs/first_run.md): what the defaults give, what the sidebar says
on a teapot, a twin, a cube and nothing, and the sidebar's Strength, Distance and Invert."""

from __future__ import annotations

import pytest

bpy = pytest.importorskip("bpy")

import bmesh  # noqa: E402

from .conftest import addon_modules  # noqa: E402


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, panel="ui.panel", twin_panel="ui.twin_panel", material="bump.material",
                         bump_inputs="bump.bump_inputs", fold="core.fold")


def _open_edges_after_merge(ob, distance: float) -> int:
    """Boundary edges of ``ob``'s evaluated mesh once coincident points are welded (Merge by
    Distance): a crack of the displaced twin stays open, the teapot's own openings too."""
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ob.evaluated_get(dg)
    mesh = ev.to_mesh()
    bm = bmesh.new()
    bm.from_mesh(mesh)
    ev.to_mesh_clear()
    bmesh.ops.remove_doubles(bm, verts=bm.verts, dist=distance)
    count = sum(1 for e in bm.edges if e.is_boundary)
    bm.free()
    return count


def test_the_default_twin_is_as_closed_as_the_teapot(clean_scene, ab):
    """Teapot, Add Bump Material, Add Displaced Twin, every default, then Merge by Distance:
    the twin has no open edge the teapot has not (the teapot's own openings, at the twin's 64
    segments: 1,024).  Measured on the twin: 1,024; with sin-waves and no pole fade (the old
    defaults) 2,048, with no pole fade alone 2,048, with sin-waves alone 1,536."""
    assert bpy.ops.mesh.primitive_bezier_teapot_add() == {"FINISHED"}
    teapot = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin() == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == teapot)
    resolution = bpy.ops.analytic_bump.add_displaced_twin.get_rna_type().properties["resolution"].default
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=resolution) == {"FINISHED"}
    reference = bpy.context.active_object  # the teapot itself at the twin's segments
    # welds what coincides up to float32 rounding (1e-7 of the size), far below a segment
    distance = 1e-5 * max(teapot.dimensions)
    own = _open_edges_after_merge(reference, distance)
    assert own > 0  # the teapot has its own openings (where the lid sits in the body)
    assert _open_edges_after_merge(twin, distance) <= own


def _labels(log) -> list[str]:
    return [str(text) for kind, text in log if kind == "label"]


def test_a_fresh_material_does_not_warn_and_a_visible_fold_does(clean_scene, ab):
    """The sidebar's red box: not on a fresh default material (Waves folds on 0.003% of the
    teapot there, measured), but at amplitude 0.05 (folds on 0.6%)."""
    from .test_workflow import _draw_all

    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    labels = _labels(_draw_all(ab, bpy.context)["AB_PT_main"])
    assert not [t for t in labels if t.startswith("Folds")], labels
    ob.analytic_bump.amplitude = 0.05
    labels = _labels(_draw_all(ab, bpy.context)["AB_PT_main"])
    assert [t for t in labels if t.startswith("Folds")], labels
    # the same d on a teapot four times the size bends nothing that far (as 0.0125 on this one)
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2, size=4.0) == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_bump_material(amplitude=0.05) == {"FINISHED"}
    labels = _labels(_draw_all(ab, bpy.context)["AB_PT_main"])
    assert not [t for t in labels if t.startswith("Folds")], labels


@pytest.mark.parametrize("what", ["teapot", "twin"])
def test_the_sidebar_shows_the_bump_nodes_settings_and_the_matrix_toggle(clean_scene, ab, what):
    """Strength, Distance and Invert in the main panel; "Advanced: Matrix L" in Height Pattern,
    whose content it switches (not in the closed Mapping sub-panel)."""
    from .test_workflow import _draw_all

    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=2) == {"FINISHED"}
    bpy.context.view_layer.objects.active = ob if what == "teapot" else next(
        o for o in bpy.data.objects if o.analytic_bump.source == ob)
    drawn = _draw_all(ab, bpy.context)
    main = {p for kind, p in drawn["AB_PT_main"] if kind == "prop"}
    assert {"bump_strength", "bump_distance", "bump_invert"} <= main
    assert ("prop", "use_raw_matrix") in drawn["AB_PT_height"]
    assert ("prop", "use_raw_matrix") not in drawn["AB_PT_mapping"]


def test_strength_distance_and_invert_reach_the_node(clean_scene, ab):
    """Edited in the sidebar, they are the AB Bump node's inputs, also after the bump model
    swaps its group; a value set by hand on the node stays until the sidebar's is edited."""
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    s = ob.analytic_bump
    node = ab.bump_inputs.bump_node(s.material)
    assert [node.inputs[n].default_value for n in ("Strength", "Distance", "Invert")] == [1.0, 1.0, 0.0]
    node.inputs["Distance"].default_value = 2.5  # by hand, in the shader editor
    s.bump_strength, s.bump_invert = 0.25, True
    assert node.inputs["Strength"].default_value == pytest.approx(0.25)
    assert node.inputs["Invert"].default_value == 1.0
    s.pattern = "DIMPLES"  # a full sync
    assert node.inputs["Distance"].default_value == pytest.approx(2.5)
    s.bump_distance = 0.5
    s.bump_model = "EXACT"  # another AB Bump group on the node
    node = ab.bump_inputs.bump_node(s.material)
    assert node.node_tree.name != "" and "xact" in node.node_tree.name
    assert [node.inputs[n].default_value for n in ("Strength", "Distance", "Invert")] == pytest.approx([0.25, 0.5, 1.0])
    s.material.node_tree.nodes.remove(node)  # deleted by hand: the next sync makes it again
    s.pattern = "SCALES"
    node = ab.bump_inputs.bump_node(s.material)
    assert [node.inputs[n].default_value for n in ("Strength", "Distance", "Invert")] == pytest.approx([0.25, 0.5, 1.0])


def test_the_adaptive_twin_panel_and_replan_from_the_teapot(clean_scene, ab):
    from .test_workflow import _draw_all

    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    clean_scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (0.0, -24.0, 9.0), (1.2, 0.0, 0.0)
    clean_scene.camera = cam
    clean_scene.render.resolution_x, clean_scene.render.resolution_y = 160, 90
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution_mode="ADAPTIVE", pixel_size=8.0) == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    bpy.context.view_layer.objects.active = ob
    log = _draw_all(ab, bpy.context)["AB_PT_adaptive_twin"]
    assert _labels(log)[0] == f"Of {twin.name}" and _labels(log)[1].startswith("Planned for 8 px")
    assert ("operator", "analytic_bump.replan_twin") in log
    cam.location.z += 1.0
    assert bpy.ops.analytic_bump.replan_twin() == {"FINISHED"}
    assert bpy.context.active_object == ob


@pytest.mark.slow
def test_the_quickstart_picture_script_renders(tmp_path):
    """bench/quickstart_shot.py (docs/images/quickstart.png) runs the quick start with every
    default and renders the teapot and its twin."""
    from .test_scripts import run_bench

    out = tmp_path / "quickstart.png"
    r = run_bench("quickstart_shot.py", "--out", str(out), "--size", "64x32", "--samples", "1")
    assert r.returncode == 0, r.stderr
    image = bpy.data.images.load(str(out))
    assert tuple(image.size) == (64, 32)
