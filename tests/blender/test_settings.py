"""What the user set is what renders: operators called with no arguments keep the object's
settings, every L reaches the node groups as set, bad values are refused (docs/settings.md)."""

from __future__ import annotations

import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, mapping="core.mapping", material="bump.material", sync="bump.sync",
                         twin="bump.twin")


def add_teapot(resolution=8):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=resolution) == {"FINISHED"}
    return bpy.context.active_object


# -- operators keep the object's settings ------------------------------------------------------

def test_add_bump_material_without_arguments_keeps_the_settings(clean_scene, ab):
    ob = add_teapot()
    s = ob.analytic_bump
    assert bpy.ops.analytic_bump.add_bump_material(pattern="SCALES", amplitude=0.02, bump_model="EXACT",
                                                   frame="PATCH") == {"FINISHED"}
    s.scale = (2.0, 3.0)
    s.scales_rows = 5
    before = tuple(s.matrix)
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    assert (s.pattern, s.bump_model, s.frame, s.scales_rows) == ("SCALES", "EXACT", "PATCH", 5)
    assert s.amplitude == pytest.approx(0.02)
    assert tuple(s.matrix) == before and tuple(s.scale) == (2.0, 3.0)
    # one argument overrides that setting only
    assert bpy.ops.analytic_bump.add_bump_material(amplitude=0.03) == {"FINISHED"}
    assert (s.pattern, s.bump_model, s.frame, s.scales_rows) == ("SCALES", "EXACT", "PATCH", 5)
    assert s.amplitude == pytest.approx(0.03) and tuple(s.matrix) == before
    # invoked (the button, whose redo panel starts from the object's settings): the same
    assert bpy.ops.analytic_bump.add_bump_material("INVOKE_DEFAULT") == {"FINISHED"}
    assert (s.pattern, s.bump_model, s.frame, s.scales_rows) == ("SCALES", "EXACT", "PATCH", 5)
    assert tuple(s.matrix) == before and tuple(s.scale) == (2.0, 3.0)


def test_add_bump_material_takes_scale_rotation_shear(clean_scene, ab):
    ob = add_teapot()
    s = ob.analytic_bump
    assert bpy.ops.analytic_bump.add_bump_material(scale=(2.0, 4.0), rotation=0.5, shear=0.25) == {"FINISHED"}
    want = ab.mapping.compose(2.0, 4.0, 0.5, 0.25)
    np.testing.assert_allclose(tuple(s.matrix), want, rtol=0, atol=1e-6 * 4)  # float32 storage
    assert tuple(s.scale) == (2.0, 4.0) and s.rotation == pytest.approx(0.5) and s.shear == pytest.approx(0.25)
    # only the rotation given: Scale and Shear are the object's
    assert bpy.ops.analytic_bump.add_bump_material(rotation=0.0) == {"FINISHED"}
    np.testing.assert_allclose(tuple(s.matrix), ab.mapping.compose(2.0, 4.0, 0.0, 0.25), rtol=0, atol=1e-5)
    # the raw matrix still works, and both at once is refused
    assert bpy.ops.analytic_bump.add_bump_material(matrix=(3.0, 0.0, 0.0, 2.0)) == {"FINISHED"}
    assert tuple(s.matrix) == (3.0, 0.0, 0.0, 2.0)
    with pytest.raises(RuntimeError, match="not both"):
        bpy.ops.analytic_bump.add_bump_material(matrix=(1.0, 0.0, 0.0, 1.0), scale=(2.0, 2.0))
    assert tuple(s.matrix) == (3.0, 0.0, 0.0, 2.0)


def test_add_displaced_twin_without_arguments_keeps_the_twin(clean_scene, ab):
    ob = add_teapot()
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=4, shading="ANALYTIC") == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    bpy.context.view_layer.objects.active = ob
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution_mode="UNIFORM") == {"FINISHED"}
    assert ab.twin.build_settings(twin) == {"shading": "ANALYTIC", "resolution_mode": "UNIFORM", "resolution": 4}
    assert bpy.ops.analytic_bump.add_displaced_twin() == {"FINISHED"}
    assert ab.twin.build_settings(twin) == {"shading": "ANALYTIC", "resolution_mode": "UNIFORM", "resolution": 4}


# -- every L reaches the node groups as set -----------------------------------------------------

def _driven_matrices(ab, ob, twin):
    """L as the AB Height node and the twin's AB Displace modifier hold it after the drivers ran."""
    from importlib import import_module

    hg = import_module(ab.sync.__name__.rsplit(".", 2)[0] + ".nodes.height_group")
    bpy.context.scene.frame_set(bpy.context.scene.frame_current)  # evaluates the drivers
    node = ab.material.height_node(ob.analytic_bump.material)
    out = [[*node.inputs["Pattern Matrix Row 1"].default_value[:2], *node.inputs["Pattern Matrix Row 2"].default_value[:2]]]
    row = []
    for name in ("Pattern Matrix Row 1", "Pattern Matrix Row 2"):
        struct, path = hg.modifier_input_target(twin.modifiers["AB Displace"], name)
        value = getattr(struct, path) if not path.startswith("[") else struct[path[2:-2]]
        row += list(value)[:2]
    out.append(row)
    return np.array(out)


@pytest.mark.parametrize("matrix", [
    (1.0, 2.0, 2.0, 4.0),        # second column parallel to the first: stripes
    (3.0, -6.0, 1.0, -2.0),      # singular, mirrored
    (0.0, 0.0, 2.0, 5.0),        # singular, first column not zero
    (0.0, 1.5, 0.0, 2.0),        # first column zero
    (0.0, 0.0, 0.0, 0.0),
    (1.0, 2.0, 2.0, 4.001),      # near-singular: Shear would be 1e4
    (1.0, 2.0, 2.0, 4.0 + 1e-6),
    (8.0, 3.0, 0.0, 1e-3),       # Shear 3000
    (5000.0, 0.0, 0.0, 2.0),     # entries beyond the sockets' old ±1000
    (-1e4, 1e4, 1e4, -1e4),      # the corners of the range, singular
    (0.3, 0.7, -1.1, 2.9),       # an ordinary L: through Scale/Rotation/Shear
    (1.0, 2.0, 2.0, 4.1),        # Shear 100: still through Scale/Rotation/Shear
])
def test_every_matrix_reaches_the_nodes_as_set(clean_scene, ab, matrix):
    ob = add_teapot()
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=2) == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    for set_by in ("script", "operator"):
        ob.analytic_bump.matrix = (1.0, 0.0, 0.0, 1.0)
        bpy.context.view_layer.objects.active = ob
        if set_by == "script":
            ob.analytic_bump.matrix = matrix
        else:
            assert bpy.ops.analytic_bump.add_bump_material(matrix=matrix) == {"FINISHED"}
        want = np.array(matrix, dtype=np.float32).astype(np.float64)
        got = _driven_matrices(ab, ob, twin)
        print(f"[measured] {matrix} by {set_by}: {np.abs(got - want).max() / max(1.0, np.abs(want).max()):.3g} of max|L|")
        # measured: 0 where the drivers read L, worst 8.2e-8 of max|L| through Scale/Rotation/Shear
        # ((0.3, 0.7, -1.1, 2.9)); an L they hold within 1e-6 (bump.mapping._F32) stays with them
        np.testing.assert_allclose(got, [want, want], rtol=0, atol=2e-6 * max(1.0, np.abs(want).max()),
                                   err_msg=set_by)


# -- bad values are refused, not clamped --------------------------------------------------------

NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize("name, value", [
    ("rotation", NAN), ("shear", NAN), ("shear", INF), ("shear", 5000.0), ("rotation", -INF),
    ("scale", (NAN, 3.0)), ("scale", (2.0, INF)), ("scale", (2e4, 1.0)),
    ("matrix", (NAN, 0.0, 0.0, 1.0)), ("matrix", (1.0, 0.0, 0.0, 2e4)), ("matrix[1]", INF),
    ("amplitude", NAN), ("amplitude", 50.0), ("amplitude", -INF), ("pole_fade", 2.0),
    ("period_max", (NAN, 1.0)), ("offset", (INF, 0.0)), ("scales_rows", 0), ("waves_sharpness", NAN), ("waves_waves_x", 40),
])
def test_a_bad_value_from_python_is_refused_and_nothing_changes(clean_scene, ab, name, value):
    ob = add_teapot()
    s = ob.analytic_bump
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", scale=(2.0, 3.0)) == {"FINISHED"}
    prop = name.split("[")[0]
    before = {n: (tuple(getattr(s, n)) if hasattr(getattr(s, n), "__len__") else getattr(s, n))
              for n in ("matrix", "scale", "rotation", "shear", "amplitude", "pole_fade", "offset",
                        "period_max", "scales_rows", "waves_waves_x", "waves_sharpness")}
    node = ab.material.height_node(s.material)
    rows = [tuple(node.inputs[r].default_value) for r in ("Pattern Matrix Row 1", "Pattern Matrix Row 2")]
    if "[" in name:
        getattr(s, prop)[int(name[-2])] = value
    else:
        setattr(s, prop, value)
    after = {n: (tuple(getattr(s, n)) if hasattr(getattr(s, n), "__len__") else getattr(s, n)) for n in before}
    assert after == before, (name, value)
    assert "refused" in s.error and s.bl_rna.properties[prop].name in s.error, s.error
    assert [tuple(node.inputs[r].default_value) for r in ("Pattern Matrix Row 1", "Pattern Matrix Row 2")] == rows
    # the next good value is taken, and clears the message
    s.amplitude = 0.02
    assert s.error == "" and s.amplitude == pytest.approx(0.02)


@pytest.mark.parametrize("kw, match", [
    ({"amplitude": 50.0}, "Amplitude = 50 is outside"),
    ({"amplitude": NAN}, "Amplitude must be a finite number"),
    ({"rotation": NAN}, "Rotation must be a finite"),
    ({"shear": 5000.0}, "Shear = 5000 is outside"),
    ({"scale": (9e3, 9e3), "shear": 2.0}, "Scale, Rotation and Shear would make L"),
    ({"matrix": (1.0, 0.0, INF, 1.0)}, r"Matrix L\[2\] must be a finite"),
    ({"pole_fade": -0.5}, "Pole Fade = -0.5 is outside"),
    ({"pattern": "SCALES", "scales_rows": 0}, "Rows = 0 is outside"),
])
def test_the_operator_refuses_a_bad_argument(clean_scene, ab, kw, match):
    ob = add_teapot()
    s = ob.analytic_bump
    assert bpy.ops.analytic_bump.add_bump_material(amplitude=0.02, scale=(2.0, 3.0)) == {"FINISHED"}
    before = (tuple(s.matrix), s.amplitude, s.pole_fade, s.pattern)
    with pytest.raises(RuntimeError, match=match):
        bpy.ops.analytic_bump.add_bump_material(**kw)
    assert (tuple(s.matrix), s.amplitude, s.pole_fade, s.pattern) == before


@pytest.mark.parametrize("expression, match", [("x/0", "division by zero"), ("sqrt(-1)", "sqrt of a negative"),
                                               ("pow(x, -1)", "not finite on B")])
def test_a_non_finite_expression_is_refused_by_the_operator_and_the_settings(clean_scene, ab, expression, match):
    ob = add_teapot()
    s = ob.analytic_bump
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    with pytest.raises(RuntimeError, match=match):
        bpy.ops.analytic_bump.add_bump_material(pattern="EXPRESSION", expression=expression)
    assert s.pattern == "WAVES"
    s.expression = expression
    s.pattern = "EXPRESSION"  # from Python: the panel shows why, the material keeps Waves
    assert match in s.error
    # still Waves' group (its pole-fade variant: the default fade is on)
    assert ab.material.height_node(s.material).node_tree.name.startswith("AB Height · Waves")


# -- presets and the teapot's Size --------------------------------------------------------------

@pytest.fixture
def presets(addon):
    return addon_modules(addon, presets="ui.presets").presets


def test_removing_a_shipped_preset_says_why(clean_scene, ab, presets):
    add_teapot()
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    menu = presets.AB_MT_height_presets.bl_idname
    assert bpy.ops.script.execute_preset(filepath=presets.shipped_presets()["Scales"], menu_idname=menu) == {"FINISHED"}
    with pytest.raises(RuntimeError, match="'Scales' ships with Analytic Bump and cannot be removed"):
        bpy.ops.analytic_bump.height_preset_add(remove_active=True)
    assert os.path.exists(presets.shipped_presets()["Scales"])


def test_a_user_preset_named_like_a_shipped_one_is_one_menu_entry(clean_scene, ab, presets):
    add_teapot()
    assert bpy.ops.analytic_bump.add_bump_material(pattern="SCALES", amplitude=0.0123) == {"FINISHED"}
    assert bpy.ops.analytic_bump.height_preset_add(name="Scales") == {"FINISHED"}
    try:
        labels = [label for label, _path in presets.preset_entries()]
        assert labels.count("Scales") == 1 and len(labels) == len(set(labels)), labels
        assert dict(presets.preset_entries())["Scales"].startswith(presets.user_dir())
        # "−" now removes the user's, and the shipped one is back in the menu
        assert bpy.ops.analytic_bump.height_preset_add(remove_active=True) == {"FINISHED"}
        assert dict(presets.preset_entries())["Scales"] == presets.shipped_presets()["Scales"]
    finally:
        path = os.path.join(presets.user_dir(), "Scales.py")
        if os.path.exists(path):
            os.remove(path)


@pytest.mark.parametrize("size", [0.0, -1.0, NAN, INF])
def test_the_teapot_refuses_a_size_it_cannot_build(clean_scene, size):
    rna = bpy.ops.mesh.primitive_bezier_teapot_add.get_rna_type().properties["size"]
    assert rna.soft_min > 0.0  # what the panel offers is what it builds
    with pytest.raises(RuntimeError, match="Bézier Teapot not added: Size"):
        bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2, size=size)
    assert not bpy.data.objects


def test_a_preset_keeps_a_singular_matrix(clean_scene, ab, presets):
    ob = add_teapot()
    s = ob.analytic_bump
    assert bpy.ops.analytic_bump.add_bump_material(matrix=(1.0, 2.0, 2.0, 4.0)) == {"FINISHED"}
    assert bpy.ops.analytic_bump.height_preset_add(name="AB Test Stripes") == {"FINISHED"}
    path = os.path.join(presets.user_dir(), "AB_Test_Stripes.py")
    try:
        s.use_raw_matrix = False
        s.scale = (3.0, 3.0)
        menu = presets.AB_MT_height_presets.bl_idname
        assert bpy.ops.script.execute_preset(filepath=path, menu_idname=menu) == {"FINISHED"}
        assert tuple(s.matrix) == (1.0, 2.0, 2.0, 4.0)
    finally:
        os.remove(path)
