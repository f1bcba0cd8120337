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
    hs = ab.height.HeightSettings(pattern="DIMPLES", amplitude=0.02)
    metrics = ab.run.run(ab.run.Options(out_dir=out, settings=hs, resolution=16, twin_resolution=64,
                                        width=480, height=180, samples=4), progress=lambda f, m: None)
    return out, metrics


def test_files_and_metric_keys(comparison):
    out, metrics = comparison
    for name in ("compare.png", "error.png", "metrics.json"):
        assert os.path.getsize(os.path.join(out, name)) > 1000, name
    with open(os.path.join(out, "metrics.json")) as fh:
        saved = json.load(fh)
    assert set(saved["methods"]) == {"bump", "displacement", "bump_node"}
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


def test_analytic_bump_beats_the_bump_node(comparison):
    _, metrics = comparison
    m = metrics["methods"]
    assert m["bump"]["angle_deg"]["median"] < m["bump_node"]["angle_deg"]["median"]


def test_renders_have_no_black_or_nan_pixels_on_the_teapots(comparison, ab):
    out, _ = comparison
    scene = bpy.data.scenes[ab.run.SCENE_NAME]
    objects = {ob[ab.scene.COMPARE_TAG]: ob for ob in scene.objects
               if ob.get(ab.scene.COMPARE_TAG) in ab.scene.METHODS}
    labels = [ob for ob in scene.objects if ob.get(ab.scene.COMPARE_TAG) == "label"]
    ids = ab.views.render_view(scene, objects, "id", hidden=labels)
    normals = ab.views.render_view(scene, objects, "normal", hidden=labels)
    on_teapot = ids[..., 3] > 0.5
    assert on_teapot.mean() > 0.1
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
    assert bpy.ops.analytic_bump.compare(out_dir=str(tmp_path), resolution=4, twin_resolution=8,
                                         width=128, height=48, samples=1) == {"FINISHED"}
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["settings"]["pattern"] == "TILES"
    assert saved["settings"]["amplitude"] == pytest.approx(0.015)
    assert bpy.context.window.scene.name == ab.run.SCENE_NAME
    # running it again replaces the comparison scene instead of piling up copies
    bpy.context.window.scene = bpy.data.scenes["Scene"]
    bpy.context.view_layer.objects.active = ob
    assert bpy.ops.analytic_bump.compare(out_dir=str(tmp_path), resolution=4, twin_resolution=8,
                                         width=128, height=48, samples=1) == {"FINISHED"}
    assert [s.name for s in bpy.data.scenes].count(ab.run.SCENE_NAME) == 1
    assert not [s.name for s in bpy.data.scenes if s.name.startswith(ab.run.SCENE_NAME + ".")]


def test_panel_seam_report_for_the_active_teapot(clean_scene, addon):
    seam_cache = importlib.import_module(f"{addon.__name__}.ui.seam_cache")
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=4) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES") == {"FINISHED"}
    report = seam_cache.report_for(ob)
    assert report.open_seams(1e-6) == 4  # the bottom meets the body reversed (core test)
    assert seam_cache.report_for(ob) is report  # cached
    ob.analytic_bump.pattern = "DIMPLES"
    assert seam_cache.report_for(ob).open_seams(1e-6) == 0
