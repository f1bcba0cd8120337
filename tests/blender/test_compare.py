"""The side-by-side comparison: files, metrics, and renders free of NaN and black pixels."""

from __future__ import annotations

import importlib
import json
import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, height="core.height", run="compare.run", views="compare.views", scene="compare.scene")


@pytest.fixture(scope="module")
def comparison(addon, ab, tmp_path_factory):
    bpy.ops.wm.read_homefile(use_empty=True)
    out = str(tmp_path_factory.mktemp("compare"))
    # The README's pattern and amplitude (Scales, 0.01, L = I): no flat areas, creases.
    hs = ab.height.HeightSettings(pattern="SCALES", amplitude=0.01)
    metrics = ab.run.run(ab.run.Options(out_dir=out, settings=hs, resolution=16, twin_resolution=64,
                                        width=480, height=180, samples=4), progress=lambda f, m: None)
    return out, metrics


def test_files_and_metric_keys(comparison):
    out, metrics = comparison
    for name in ("compare.png", "error.png", "metrics.json"):
        assert os.path.getsize(os.path.join(out, name)) > 1000, name
    with open(os.path.join(out, "metrics.json")) as fh:
        saved = json.load(fh)
    assert set(saved["methods"]) == {"bump", "bump_exact", "displacement", "displacement_analytic", "bump_node",
                                     "twin_adaptive"}
    for method, entry in saved["methods"].items():
        assert set(entry) >= {"angle_deg", "render_s", "triangles", "nan_pixels"}
        assert set(entry["angle_deg"]) == {"median", "p95", "max"}
        assert entry["nan_pixels"] == 0, method
        assert entry["pixels"] > 1000, method
        assert entry["render_s"] > 0
        assert 0 <= entry["angle_deg"]["median"] <= entry["angle_deg"]["p95"] <= entry["angle_deg"]["max"]
    assert saved["methods"]["displacement"]["triangles"] > saved["methods"]["bump"]["triangles"]
    assert saved["methods"]["bump"]["triangles"] == saved["methods"]["bump_node"]["triangles"]
    assert "summary" in saved["seams"]
    # The adaptive twin's plan as it measured the twin on screen (bump.twin_plan.measured).
    plan = saved["methods"]["twin_adaptive"]["plan"]
    assert set(plan) == {"tolerance_px", "p99_px", "max_px", "samples"}
    assert plan["samples"] > 100 and 0 <= plan["p99_px"] <= plan["max_px"]


def test_the_readmes_ordering_on_scales(comparison):
    """The README's table (Scales): the analytic bump is the closest to the exact normal of
    p + d n, in median and p95, ahead of the Bump node and of the twin's mesh normals."""
    _, metrics = comparison
    m = {k: v["angle_deg"] for k, v in metrics["methods"].items()}
    print("[measured]", {k: {s: round(x, 3) for s, x in v.items()} for k, v in m.items()})
    for stat in ("median", "p95"):
        assert m["bump"][stat] < m["bump_node"][stat], (stat, m)
        assert m["bump"][stat] < m["displacement"][stat], (stat, m)
    # and by a wide margin in the median (README: 0.019 deg against 0.50 and 1.13)
    assert 5 * m["bump"]["median"] < min(m["bump_node"]["median"], m["displacement"]["median"]), m


def test_cycles_terminator_corrections_are_off_on_every_teapot(comparison, ab, addon):
    """compare/scene.py switches off Cycles' shadow-terminator offsets and the bump-map
    correction; a renamed property must not make that a silent no-op on any version.  Read
    back independently: every RNA property named shadow_terminator* on the object and on its
    Cycles settings is 0, and every material of a bumped teapot has the correction off."""
    engines = importlib.import_module(f"{addon.__name__}.studio.engines")
    scene = bpy.data.scenes[ab.run.SCENE_NAME]
    objects = [ob for ob in scene.objects if ob.get(ab.scene.COMPARE_TAG) in ab.scene.METHODS]
    assert {"bump", "displacement", "bump_node"} <= {ob[ab.scene.COMPARE_TAG] for ob in objects}
    for ob in objects:
        found = {}
        for label, owner in (("object", ob), ("cycles", ob.cycles)):
            for prop in owner.bl_rna.properties:
                if prop.identifier.startswith("shadow_terminator"):
                    found[f"{label}.{prop.identifier}"] = getattr(owner, prop.identifier)
        # geometry and shading offsets at least (4.2: on ob.cycles; 4.5+: on the object)
        assert len(found) >= 2 and any(k.endswith(".shadow_terminator_geometry_offset") for k in found), found
        assert all(v == 0.0 for v in found.values()), (ob.name, found)
        assert len(engines.shadow_terminator_offsets(ob)) == len(found)
        for slot in ob.material_slots:
            if slot.material is not None and slot.material.node_tree is not None:
                assert slot.material.cycles.use_bump_map_correction is False, (ob.name, slot.material.name)
    bumped = [ob for ob in objects if ob[ab.scene.COMPARE_TAG] in ("bump", "bump_node")]
    assert len(bumped) == 2 and all(ob.material_slots and ob.material_slots[0].material for ob in bumped)


def test_renders_have_no_black_or_nan_pixels_on_the_teapots(comparison, ab):
    out, _ = comparison
    scene = bpy.data.scenes[ab.run.SCENE_NAME]
    objects = {ob[ab.scene.COMPARE_TAG]: ob for ob in scene.objects
               if ob.get(ab.scene.COMPARE_TAG) in ab.scene.METHODS}
    labels = [ob for ob in scene.objects if ob.get(ab.scene.COMPARE_TAG) == "label"]
    ids = ab.views.render_view(scene, objects, "id", hidden=labels)
    normals = ab.views.render_view(scene, objects, "normal", hidden=labels)
    on_teapot = ids[..., 3] > 0.5
    assert on_teapot.mean() > 0.05  # measured: 0.088 with the six default methods at 480x180
    assert np.isfinite(normals[on_teapot]).all()
    # The pot's inside, seen through the gap under the lid, is back-facing and rightly dark:
    # judge the outside.
    code = np.rint(ids[..., 2]).astype(int) - 1
    outside = on_teapot & ((code // 32) % 2 == 0)
    picture = ab.views.read_image(os.path.join(out, "compare.png"))
    lum = picture[..., :3].max(axis=-1)
    # erode the mask by a pixel: edge pixels blend with the background
    inner = outside & np.roll(on_teapot, 1, 0) & np.roll(on_teapot, -1, 0) & np.roll(on_teapot, 1, 1) & np.roll(on_teapot, -1, 1)
    assert lum[inner].min() > 0.02, "black pixels on a teapot"
    assert np.isfinite(picture).all()


def test_compare_operator_uses_the_active_teapots_settings(clean_scene, ab, addon, tmp_path):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=4) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="TILES", amplitude=0.015) == {"FINISHED"}
    # With the teapot's twin active: the teapot's settings (which the panel shows for the twin).
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=2) == {"FINISHED"}
    bpy.context.view_layer.objects.active = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    assert bpy.ops.analytic_bump.compare(out_dir=str(tmp_path), resolution=4, twin_resolution=8,
                                         width=128, height=48, samples=1) == {"FINISHED"}
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["settings"]["pattern"] == "TILES"
    assert saved["settings"]["amplitude"] == pytest.approx(0.015)
    assert bpy.context.window.scene.name == "Scene"  # the user's scene is given back
    # running it again replaces the comparison scene instead of piling up copies
    bpy.context.view_layer.objects.active = ob
    assert bpy.ops.analytic_bump.compare(out_dir=str(tmp_path), resolution=4, twin_resolution=8,
                                         width=128, height=48, samples=1) == {"FINISHED"}
    assert [s.name for s in bpy.data.scenes].count(ab.run.SCENE_NAME) == 1
    assert not [s.name for s in bpy.data.scenes if s.name.startswith(ab.run.SCENE_NAME + ".")]


def test_panel_seam_report_for_the_active_teapot(clean_scene, addon):
    report_cache = importlib.import_module(f"{addon.__name__}.ui.report_cache")
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=4) == {"FINISHED"}
    ob = bpy.context.active_object
    # sin(2 pi 4 x), odd in x: the bottom meets the body reversed (core test)
    assert bpy.ops.analytic_bump.add_bump_material(pattern="EXPRESSION", expression="sin(2*pi*4*x)") == {"FINISHED"}
    report = report_cache.seam_report_for(ob)
    assert report.open_seams(1e-6) == 4
    assert report_cache.seam_report_for(ob) is report  # cached
    ob.analytic_bump.pattern = "DIMPLES"
    assert report_cache.seam_report_for(ob).open_seams(1e-6) == 0


def test_error_poster_shows_the_angles_on_its_scale(clean_scene, addon, tmp_path):
    """compare/poster.py with a synthetic angle image whose colours are known: the left half
    at the scale's bottom (0.01 deg), the right half at its top (10 deg), a masked-out block
    in the background colour, upside up; the legend bar below runs from dark to light; and
    nothing the poster made is left in the file."""
    poster = importlib.import_module(f"{addon.__name__}.compare.poster")
    heatmap = importlib.import_module(f"{addon.__name__}.core.heatmap")
    views = importlib.import_module(f"{addon.__name__}.compare.views")
    h, w = 60, 120
    angles = np.full((h, w), 0.01)
    angles[:, w // 2:] = 10.0
    mask = np.ones((h, w), bool)
    mask[: h // 4, : w // 4] = False  # top-left corner: no teapot there
    kinds = ("objects", "meshes", "materials", "images", "scenes", "curves", "cameras")

    def blocks():  # Blender's own "Render Result" image appears with any render
        return {k: sorted(b.name for b in getattr(bpy.data, k) if b.name != "Render Result") for k in kinds}

    before = blocks()
    path = str(tmp_path / "error.png")
    poster.write(path, angles, mask, [(0.25, "A"), (0.75, "B")], lo=0.01, hi=10.0, title="t")
    assert blocks() == before
    img = views.read_image(path)[..., :3]
    top = int(round(0.16 * h))  # the title band above the heat map (poster.write's layout)
    assert img.shape[:2] == (int(round(h + 0.16 * h + 0.28 * h)), w)
    heat = img[top:top + h]

    def at(rows, cols):
        return np.median(heat[rows, cols].reshape(-1, 3), axis=0)

    # 8-bit PNG and the render's filter at edges: compare block centres, 0.02 of full scale
    # (measured: <= 0.004, one 8-bit step)
    np.testing.assert_allclose(at(slice(h // 2, h - 4), slice(4, w // 2 - 4)), heatmap.ANCHORS[0], atol=0.02)
    np.testing.assert_allclose(at(slice(4, h - 4), slice(w // 2 + 4, w - 4)), heatmap.ANCHORS[-1], atol=0.02)
    np.testing.assert_allclose(at(slice(2, h // 4 - 2), slice(2, w // 4 - 2)), heatmap.BACKGROUND, atol=0.02)
    # the legend: a bar centred 0.35 of the way down the band below the map, spanning 0.6 of
    # the width, the scale's colours from left to right
    bar = img[top + h + int(round(0.28 * h * 0.35))]
    np.testing.assert_allclose(bar[int(0.21 * w)], heatmap.ANCHORS[0], atol=0.06)
    np.testing.assert_allclose(bar[int(0.79 * w)], heatmap.ANCHORS[-1], atol=0.06)


def test_the_comparison_defaults_are_read_from_one_place(addon, ab):
    """The operator's numbers, compare.run.Options and scripts/compare.py's flags: each default
    and range from core.options.COMPARISON."""
    import runpy
    import sys

    from .conftest import REPO

    table = importlib.import_module(f"{addon.__name__}.core.options").COMPARISON
    rna = bpy.ops.analytic_bump.compare.get_rna_type().properties
    defaults = ab.run.Options(out_dir="x")
    sys.path.insert(0, str(REPO / "scripts"))
    try:
        script = runpy.run_path(str(REPO / "scripts" / "compare.py"))  # not __main__: defines only
    finally:
        sys.path.remove(str(REPO / "scripts"))
    flags = script["parser"]().parse_args(["--out", "x"])
    for name, option in table.items():
        assert (rna[name].default, rna[name].hard_min, rna[name].hard_max) == (option.default, option.min, option.max)
        assert getattr(defaults, name) == option.default
        if name != "twin_resolution":  # the script's 0: 128, or 8 for a mesh of the user's
            assert getattr(flags, name) == option.default
