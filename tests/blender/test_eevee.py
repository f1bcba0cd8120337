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


def test_bump_material_renders_in_eevee(clean_scene, addon, tmp_path):
    studio = importlib.import_module(f"{addon.__name__}.studio")
    views = importlib.import_module(f"{addon.__name__}.compare.views")
    scene = clean_scene
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=6) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="DIMPLES", amplitude=0.03) == {"FINISHED"}
    studio.stage.set_output(scene, 96, 64)
    studio.engines.use_eevee(scene, samples=1)
    studio.engines.use_standard_view(scene)
    scene.render.film_transparent = True
    studio.stage.add_camera(scene, [ob])
    studio.stage.add_lights(scene)
    path = str(tmp_path / "eevee.png")
    try:
        studio.stage.render_still(scene, path)
    except RuntimeError as exc:
        # Only a machine without any GPU context (no EGL display, no GPU backend) may skip;
        # every other render error is a failure.  The allow-list in tests/conftest.py expects
        # exactly this reason.
        if not NO_GPU.search(str(exc)):
            raise
        pytest.skip(f"EEVEE cannot render here: no GPU/EGL ({exc})")
    assert scene.render.engine == studio.engines.eevee_id()
    img = views.read_image(path)
    teapot = img[..., 3] > 0.99
    assert teapot.mean() > 0.1
    lum = img[..., :3].max(axis=-1)
    assert np.isfinite(img).all()
    assert np.median(lum[teapot]) > 0.1 and lum[teapot].min() > 0.0
    assert os.path.getsize(path) > 500
