"""Animated settings reach the render: drivers with the add-on, baked keys in a saved file
rendered without it (the portable-file promise)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, stage="studio.stage", engines="studio.engines", sync="bump.sync",
                         material="bump.material", mapping="core.mapping")


def _scene_with_animated_amplitude(ab, twin=True):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=4) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", amplitude=0.0) == {"FINISHED"}
    tw = None
    if twin:
        bpy.context.view_layer.objects.active = ob
        assert bpy.ops.analytic_bump.add_displaced_twin(resolution=4, spacing=0.0) == {"FINISHED"}
        tw = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
        tw.hide_render = True
    s = ob.analytic_bump
    s.amplitude = 0.02
    s.keyframe_insert("amplitude", frame=1)
    s.amplitude = 0.08
    s.keyframe_insert("amplitude", frame=2)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 2
    ab.stage.set_output(scene, 48, 36)
    ab.engines.use_cycles_cpu(scene, samples=1)
    ab.stage.add_camera(scene, [ob])
    ab.stage.add_lights(scene)
    return ob, tw


def _amplitude_inputs(ab, ob, twin):
    node = ab.material.height_node(ob.analytic_bump.material)
    values = [node.inputs["Amplitude"].default_value]
    if twin is not None:
        from importlib import import_module

        hg = import_module(ab.sync.__name__.rsplit(".", 2)[0] + ".nodes.height_group")
        struct, path = hg.modifier_input_target(twin.modifiers["AB Displace"], "Amplitude")
        values.append(getattr(struct, path) if not path.startswith("[") else struct[path[2:-2]])
    return values


def test_keyframed_amplitude_reaches_the_material_and_the_twin(clean_scene, ab):
    ob, twin = _scene_with_animated_amplitude(ab)
    scene = bpy.context.scene
    for frame, want in ((1, 0.02), (2, 0.08), (1, 0.02)):
        scene.frame_set(frame)
        np.testing.assert_allclose(_amplitude_inputs(ab, ob, twin), want, atol=1e-8)  # float32; measured 4.5e-10


def test_animated_scale_reaches_the_matrix_inputs(clean_scene, ab):
    ob, _ = _scene_with_animated_amplitude(ab, twin=False)
    s = ob.analytic_bump
    drivers = list(s.material.node_tree.animation_data.drivers)
    scripted = [fc.driver for fc in drivers if fc.driver.type == "SCRIPTED"]
    assert len(scripted) == 6  # four entries of L, two of t
    # no Python: they evaluate in files whose scripts are not trusted (Auto Run off)
    assert all(d.is_simple_expression and d.is_valid for d in scripted), [d.expression for d in scripted]
    s.scale = (2.0, 3.0)
    s.rotation = 0.5
    s.keyframe_insert("rotation", frame=1)
    s.rotation = 1.25
    s.keyframe_insert("rotation", frame=2)
    s.rotation = 0.5  # pushed by the edit path; only the driver can bring 1.25 back at frame 2
    node = ab.material.height_node(s.material)
    bpy.context.scene.frame_set(1)
    bpy.context.scene.frame_set(2)
    L = ab.mapping.compose(2.0, 3.0, 1.25, 0.0)
    rows = (node.inputs["Pattern Matrix Row 1"].default_value, node.inputs["Pattern Matrix Row 2"].default_value)
    got = (*rows[0][:2], *rows[1][:2])
    np.testing.assert_allclose(got, L, atol=1e-6)  # float32 driver output; measured 7e-8


def _evaluated_positions(ob):
    ev = ob.evaluated_get(bpy.context.evaluated_depsgraph_get())
    mesh = ev.to_mesh()
    pos = np.empty(3 * len(mesh.vertices))
    mesh.vertices.foreach_get("co", pos)
    ev.to_mesh_clear()
    return pos.reshape(-1, 3)


def test_deleting_the_teapot_keeps_its_twin_as_it_was(clean_scene, ab, addon):
    """The twin's inputs are driven by its teapot's settings; with the teapot deleted those
    drivers cannot resolve and would write 0 (the twin flattened: measured, 0.0 displacement
    left, and an error on every frame).  They are muted before the next evaluation, so the
    twin keeps its displacement and its exact material keeps its pattern, frame after frame."""
    from importlib import import_module

    animation = import_module(f"{addon.__name__}.bump.animation")
    twin_module = import_module(f"{addon.__name__}.bump.twin")
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=4) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="SCALES", amplitude=0.05) == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=8, shading="ANALYTIC") == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    shading = twin.analytic_bump.material
    rest = np.empty(3 * len(twin.data.vertices))
    twin.data.vertices.foreach_get("co", rest)
    before = _evaluated_positions(twin)
    moved = np.abs(before - rest.reshape(-1, 3)).max()
    assert moved > 0.01  # measured 0.015
    amplitude = ab.material.height_node(shading).inputs["Amplitude"].default_value
    assert amplitude == pytest.approx(0.05)
    bpy.data.objects.remove(ob)
    for frame in (1, 3):
        bpy.context.scene.frame_set(frame)
        np.testing.assert_allclose(_evaluated_positions(twin), before, atol=1e-6)  # the same floats: 0 measured
        assert ab.material.height_node(shading).inputs["Amplitude"].default_value == amplitude
    lost = [fc for fc in twin.animation_data.drivers if animation._lost_source(fc.driver)]
    assert lost and all(fc.mute for fc in lost)
    assert twin_module.is_orphan(twin)
    with pytest.raises(ValueError, match="twin of a deleted teapot"):
        twin_module.replan(twin, bpy.context.scene)
    # Nor does it become a teapot of its own (its settings are the defaults): the operators say so.
    bpy.context.view_layer.objects.active = twin
    materials = len(bpy.data.materials)
    for op in (bpy.ops.analytic_bump.add_bump_material, bpy.ops.analytic_bump.add_displaced_twin):
        with pytest.raises(RuntimeError, match="twin of a deleted teapot"):
            op()
    assert len(bpy.data.materials) == materials and len(bpy.data.objects) == 1


def _render(path):
    bpy.ops.render.render(write_still=False)
    img = bpy.data.images["Render Result"]
    img.save_render(path)
    return path


def _pixels(path):
    img = bpy.data.images.load(path, check_existing=False)
    px = np.array(img.pixels[:], dtype=np.float32)
    bpy.data.images.remove(img)
    return px


_NO_ADDON = textwrap.dedent("""
    import sys, os, tempfile
    os.environ["HOME"] = tempfile.mkdtemp()  # a fresh user folder: the add-on is not installed
    import bpy, addon_utils
    assert not any("analytic_bump" in m for m in bpy.context.preferences.addons.keys())
    blend, out = sys.argv[1], sys.argv[2]
    bpy.ops.wm.open_mainfile(filepath=blend)
    assert not hasattr(bpy.types.Object, "analytic_bump")
    scene = bpy.context.scene
    for frame in (1, 2):
        scene.frame_set(frame)
        scene.render.filepath = os.path.join(out, f"frame{frame}.png")
        bpy.ops.render.render(write_still=True)
    node = next(m for m in bpy.data.materials if m.node_tree and "AB Height" in m.node_tree.nodes)
    node = node.node_tree.nodes["AB Height"]
    for frame in (1, 2, 3, 5):
        scene.frame_set(frame)
        print("amplitude", frame, node.inputs["Amplitude"].default_value)
    print("rendered")
""")


def test_keyframed_amplitude_renders_with_and_without_the_add_on(clean_scene, ab, tmp_path):
    _scene_with_animated_amplitude(ab)
    scene = bpy.context.scene
    with_addon = []
    for frame in (1, 2):
        scene.frame_set(frame)
        with_addon.append(_pixels(_render(str(tmp_path / f"with{frame}.png"))))
    assert np.abs(with_addon[0] - with_addon[1]).max() > 0.05  # measured 0.67 (48x36, 1 sample)
    ob = next(o for o in bpy.data.objects if o.analytic_bump.material is not None)
    ob.analytic_bump.amplitude = 0.0
    ob.analytic_bump.keyframe_insert("amplitude", frame=5)  # a Bézier segment 2..5: frames 3, 4 in between
    scene.frame_end = 5  # the bake covers the scene's range
    node = ab.material.height_node(ob.analytic_bump.material)
    live = {}
    for frame in (1, 2, 3, 5):
        scene.frame_set(frame)
        live[frame] = node.inputs["Amplitude"].default_value
    assert 0.0 < live[3] < 0.08
    blend = str(tmp_path / "animated.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    r = subprocess.run([sys.executable, "-c", _NO_ADDON, blend, str(tmp_path)], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0 and "rendered" in r.stdout, r.stdout[-2000:] + r.stderr[-2000:]
    amplitudes = {int(w[1]): float(w[2]) for w in (ln.split() for ln in r.stdout.splitlines())
                  if len(w) == 3 and w[0] == "amplitude"}
    assert amplitudes == pytest.approx(live, abs=1e-7)  # baked keys = the live curve at every frame
    without = [_pixels(str(tmp_path / f"frame{f}.png")) for f in (1, 2)]
    assert np.abs(without[0] - without[1]).max() > 0.05
    for a, b in zip(with_addon, without):  # the same pictures either way (same seed, same scene)
        assert np.abs(a - b).max() < 1e-3, np.abs(a - b).max()  # measured 0.0
