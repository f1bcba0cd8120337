"""Cycles' adaptive displacement of the height (bench/cycles_dicing.py + the DISPLACEMENT material):
it really dices at render time on this Blender version, so the silhouette follows the pattern
between the base mesh's vertices."""

from __future__ import annotations

import numpy as np
import pytest

from .conftest import addon_modules

bpy = pytest.importorskip("bpy")

from ...bench import cycles_dicing  # noqa: E402


def _alpha(scene, path):
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True, scene=scene.name)
    img = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = img.size
        buf = np.empty(w * h * 4, dtype=np.float32)
        img.pixels.foreach_get(buf)
    finally:
        bpy.data.images.remove(img)
    return buf.reshape(h, w, 4)[..., 3]


def _displaced_teapot(m, scene):
    """A coarse teapot (3 segments a patch edge) shaded by Cycles' displacement of fine waves
    (L = 12 I, amplitude 0.04: a wave spans a quarter of a base-mesh cell)."""
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=3) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", amplitude=0.04,
                                                   matrix=(12.0, 0.0, 0.0, 12.0)) == {"FINISHED"}
    mat = cycles_dicing.displacement_material(m.addon, ob, "AB Test Displacement")
    assert mat.displacement_method == "DISPLACEMENT"
    assert mat.node_tree.nodes[cycles_dicing.DISPLACEMENT_NODE].outputs["Displacement"].is_linked
    assert not mat.node_tree.nodes["AB BSDF"].inputs["Normal"].is_linked  # shaded by the diced surface
    # a re-sync rebuilds the add-on's nodes and leaves the benchmark's alone
    assert m.sync.sync(ob) == "" and mat.node_tree.nodes[cycles_dicing.DISPLACEMENT_NODE].inputs["Height"].is_linked
    m.stage.set_output(scene, 120, 90)
    m.engines.use_cycles_cpu(scene, samples=1)
    scene.render.film_transparent = True
    m.stage.add_camera(scene, [ob], azimuth_deg=0.0, elevation_deg=0.0)
    return ob


def test_adaptive_subdivision_dices_the_displacement(clean_scene, addon, tmp_path):
    m = addon_modules(addon, stage="studio.stage", engines="studio.engines", sync="bump.sync")
    m.addon = addon
    scene = clean_scene
    ob = _displaced_teapot(m, scene)
    base = _alpha(scene, str(tmp_path / "base.png"))  # displaced at the base vertices only
    ob.modifiers.new("after", "NODES")  # something already in the stack: the subdivision goes last
    mod = cycles_dicing.use_adaptive_subdivision(scene, ob, pixel_size=1.0)
    diced = _alpha(scene, str(tmp_path / "diced.png"))
    moved = int(np.count_nonzero(np.abs(diced - base) > 0.5))
    teapot = int(np.count_nonzero(base > 0.5))
    assert ob.modifiers[-1] == mod and cycles_dicing.is_adaptive(ob)
    # Measured (120x90, 1 sample): 104 of the 2,309 teapot pixels move on 5.2.4 and on 4.5.17;
    # without dicing (the modifier's adaptive flag off on 5.x, the feature set not EXPERIMENTAL
    # on 4.x) 0 move.
    assert moved > 50, (moved, teapot)


def test_adaptive_subdivision_refuses_a_bad_rate(clean_scene, addon):
    bpy.ops.mesh.primitive_plane_add()
    with pytest.raises(ValueError, match="positive"):
        cycles_dicing.use_adaptive_subdivision(clean_scene, bpy.context.active_object, pixel_size=0.0)
