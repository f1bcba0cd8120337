"""The bump material in EEVEE (headless through EGL; slow to compile shaders, so one small render)."""

from __future__ import annotations

import importlib
import os
import re

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

# What Blender says when it cannot create a GPU context headless (no EGL, no GPU backend).
NO_GPU = re.compile(r"GPU context|GPU backend|no GPU|EGL|OpenGL|unable to open (a )?display", re.IGNORECASE)


def _eevee_stage(studio, scene, objects, width, height):
    """An EEVEE studio around ``objects``: one sample, Standard view, transparent film."""
    studio.stage.set_output(scene, width, height)
    studio.engines.use_eevee(scene, samples=1)
    studio.engines.use_standard_view(scene)
    scene.render.film_transparent = True
    studio.stage.add_camera(scene, objects)
    studio.stage.add_lights(scene)


def _render_or_skip(studio, scene, path):
    """Render a still; only a machine without any GPU context (no EGL display, no GPU backend)
    may skip, every other render error is a failure.  The allow-list in tests/conftest.py
    expects exactly this reason."""
    try:
        studio.stage.render_still(scene, path)
    except RuntimeError as exc:
        if not NO_GPU.search(str(exc)):
            raise
        pytest.skip(f"EEVEE cannot render here: no GPU/EGL ({exc})")


def test_bump_material_renders_in_eevee(clean_scene, addon, tmp_path):
    studio = importlib.import_module(f"{addon.__name__}.studio")
    views = importlib.import_module(f"{addon.__name__}.compare.views")
    scene = clean_scene
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=6) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="DIMPLES", amplitude=0.03) == {"FINISHED"}
    _eevee_stage(studio, scene, [ob], 96, 64)
    path = str(tmp_path / "eevee.png")
    _render_or_skip(studio, scene, path)
    assert scene.render.engine == studio.engines.eevee_id()
    img = views.read_image(path)
    teapot = img[..., 3] > 0.99
    assert teapot.mean() > 0.1
    lum = img[..., :3].max(axis=-1)
    assert np.isfinite(img).all()
    assert np.median(lum[teapot]) > 0.1 and lum[teapot].min() > 0.0
    assert os.path.getsize(path) > 500


def _magenta(img):
    """Pixels EEVEE drew magenta (a material it cannot compile: over 15 attributes, for one)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 0.8) & (b > 0.8) & (g < 0.2)


@pytest.mark.slow
def test_patch_frame_and_analytic_twin_render_in_eevee(clean_scene, addon, tmp_path):
    """The PATCH-frame bump and the analytically shaded twin (16 control points each, packed in
    12 attributes) are not magenta in EEVEE.  Tiny: 32 x 24, one sample (a shader compile is
    what it costs)."""
    studio = importlib.import_module(f"{addon.__name__}.studio")
    views = importlib.import_module(f"{addon.__name__}.compare.views")
    scene = clean_scene
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=4) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="DIMPLES", amplitude=0.03, frame="PATCH",
                                                   bump_model="EXACT") == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=4, shading="ANALYTIC") == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    _eevee_stage(studio, scene, [ob, twin], 32, 24)
    path = str(tmp_path / "eevee_patch.png")
    _render_or_skip(studio, scene, path)
    img = views.read_image(path)
    covered = img[..., 3] > 0.99
    assert covered.sum() > 30
    assert np.isfinite(img).all()
    assert not _magenta(img)[covered].any()


@pytest.mark.slow
def test_patch_frame_in_eevee_matches_the_mesh_frame(clean_scene, addon, tmp_path):
    """EEVEE reads the packed control points right (the Alpha output carrying each attribute's
    fourth float): at 16 segments the PATCH-frame bump looks like the MESH-frame one (the
    interpolated frame is close there), where a wrong component bends the frame far off."""
    studio = importlib.import_module(f"{addon.__name__}.studio")
    views = importlib.import_module(f"{addon.__name__}.compare.views")
    scene = clean_scene
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=16) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", amplitude=0.01, frame="PATCH") == {"FINISHED"}
    _eevee_stage(studio, scene, [ob], 32, 24)
    images = {}
    for frame in ("PATCH", "MESH"):
        ob.analytic_bump.frame = frame
        path = str(tmp_path / f"eevee_{frame}.png")
        _render_or_skip(studio, scene, path)
        images[frame] = views.read_image(path)
    covered = (images["PATCH"][..., 3] > 0.99) & (images["MESH"][..., 3] > 0.99)
    assert covered.sum() > 100
    diff = np.abs(images["PATCH"][..., :3] - images["MESH"][..., :3]).max(axis=-1)[covered]
    print(f"PATCH against MESH frame in EEVEE: median {np.median(diff):.4f}, p95 {np.percentile(diff, 95):.4f}")
    # Measured (5.2.4, EGL): p95 0.0039, median 0; reading Fac for Alpha (a wrong fourth float): p95 0.49.
    assert np.percentile(diff, 95) <= 0.05
