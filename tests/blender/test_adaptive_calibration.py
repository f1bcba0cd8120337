"""The adaptive twin planned to the tolerance, built through the operator on real Blender: its
triangles' screen error against the exact p + h n (core.twin_error, which knows nothing of the
planner) is calibrated to the pixel size asked for, and on close, low cameras (a large depth
range, part of the pot out of frame) the twin has a third of the triangles of the smallest
uniform twin that meets the tolerance."""

from __future__ import annotations

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402
from .test_adaptive_twin import add_camera, adaptive_twin  # noqa: E402

# (camera location, target, lens mm); the teapot is the Add menu's, at the origin.
CAMERAS = {"whole": ((0.0, -11.4, 5.2), (0.0, 0.0, 1.2), 50.0),
           "close": ((4.2, -3.6, 3.4), (1.6, 0.0, 1.4), 35.0),
           "low": ((-3.2, -4.2, 0.9), (0.3, 0.0, 1.3), 35.0)}
UNIFORM = (16, 20, 24, 28, 32, 40, 48, 56, 64, 80, 96, 128)


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, planner="core.planner", twin_error="core.twin_error", twin_plan="bump.twin_plan",
                         adaptive="mesh.adaptive", sync="bump.sync")


def screen_p99_max(ab, settings, camera, plan, quads=False):
    e = ab.twin_error.screen_errors(settings, camera, plan.topology(quads=quads), plan.patches,
                                    max_triangles=6000, seed=1)
    return float(np.percentile(e, 99)), float(e.max())


def planned_twin(scene, ab, view, tol):
    """The operator's adaptive twin at ``tol`` px for ``view`` at 960 x 540 (Waves, one wave
    across x and y, L = 6 I, amplitude 0.02): (settings, planner camera, plan, twin)."""
    location, target, lens = CAMERAS[view]
    cam = add_camera(scene, location, target)
    cam.data.lens, cam.data.clip_start = lens, 0.05
    scene.render.resolution_x, scene.render.resolution_y = 960, 540
    ob, twin = adaptive_twin(pixel_size=tol, pattern="WAVES", amplitude=0.02, matrix=(6.0, 0.0, 0.0, 6.0),
                             waves_waves_x=1, waves_waves_y=1)
    settings = ab.sync.height_settings(ob)
    assert settings.param_values(settings.pattern_obj())["waves_x"] == 1.0
    return settings, ab.twin_plan.planner_camera(scene), ab.adaptive.stored_plan(twin.data), twin


def assert_calibrated(ab, settings, camera, plan, twin, view, tol):
    p99, worst = screen_p99_max(ab, settings, camera, plan)
    print(f"[measured] {view} at {tol} px: {plan.triangles:,} triangles, p99 {p99:.3f}, max {worst:.3f} px, "
          f"the plan's own {ab.twin_plan.measured(twin)}")
    # Measured (5.2.4): p99 0.79-0.94 tau, max 1.19-1.70 tau over these five twins.
    assert 0.4 * tol <= p99 <= tol, p99
    assert worst <= 2 * tol, worst
    assert ab.twin_plan.measured(twin)["samples"] > 1000


@pytest.mark.slow
@pytest.mark.parametrize("tol", [0.5, 1.0, 2.0])
def test_the_twin_is_calibrated_to_the_pixel_size(clean_scene, ab, tol):
    settings, camera, plan, twin = planned_twin(clean_scene, ab, "whole", tol)
    assert_calibrated(ab, settings, camera, plan, twin, "whole", tol)


@pytest.mark.slow
@pytest.mark.parametrize("view", ["close", "low"])
def test_the_twin_has_a_third_of_the_smallest_uniform_twin_within_the_tolerance(clean_scene, ab, view):
    tol = 1.0
    settings, camera, plan, twin = planned_twin(clean_scene, ab, view, tol)
    assert_calibrated(ab, settings, camera, plan, twin, view, tol)
    for n in UNIFORM:
        uniform = ab.planner.uniform(n)
        if screen_p99_max(ab, settings, camera, uniform, quads=True)[0] <= tol:
            break
    print(f"[measured] {view}: smallest uniform twin within {tol} px: {n} segments, {uniform.triangles:,} "
          f"triangles, {uniform.triangles / plan.triangles:.2f}x")
    assert uniform.triangles >= 3 * plan.triangles, (n, uniform.triangles, plan.triangles)  # measured 3.9-4.2x
