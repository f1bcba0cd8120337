"""The AB Bump material against the float64 first-order formula, by baking its normal.

Each of the 32 patches gets its own tile of a bake atlas (a second UV map, active for the
bake); the material itself reads the patch parameters from ``UVMap`` by name, so every texel
gives (patch, u, v) and the normal the shader computed there.
"""

from __future__ import annotations


import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402

from . import bake  # noqa: E402

COLS, ROWS = 8, 4  # atlas tiles: patch k at column k % 8, row k // 8
TILE = 64  # texels per tile side
MARGIN = 0.02  # tile-relative gap so neighbouring tiles never share texels


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, height="core.height", bump="core.bump", teapot="core.teapot", material="bump.material", sync="bump.sync", properties="bump.properties")


def add_teapot(resolution=64, **kw):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=resolution, **kw) == {"FINISHED"}
    return bpy.context.active_object


def add_atlas(ob):
    """A second UV map placing each patch in its own tile; made active (the bake uses it)."""
    mesh = ob.data
    uv = np.empty(len(mesh.loops) * 2, np.float32)
    mesh.uv_layers["UVMap"].data.foreach_get("uv", uv)
    uv = uv.reshape(-1, 2).astype(np.float64)
    patch = np.empty(len(mesh.polygons), np.int32)
    mesh.attributes["patch_index"].data.foreach_get("value", patch)
    starts = np.empty(len(mesh.polygons), np.int32)
    mesh.polygons.foreach_get("loop_start", starts)
    totals = np.empty(len(mesh.polygons), np.int32)
    mesh.polygons.foreach_get("loop_total", totals)
    corner_patch = np.repeat(patch, totals)
    col, row = corner_patch % COLS, corner_patch // COLS
    s = 1 - 2 * MARGIN
    atlas = np.stack([(col + MARGIN + s * uv[:, 0]) / COLS, (row + MARGIN + s * uv[:, 1]) / ROWS], axis=1)
    layer = mesh.uv_layers.new(name="AB Atlas")
    layer.data.foreach_set("uv", atlas.astype(np.float32).ravel())
    mesh.uv_layers.active = layer
    return layer


def atlas_texels():
    """(patch, u, v) at every atlas texel (NaN-free; outside tiles u, v fall outside [0, 1])."""
    tu, tv = bake.texel_uv((COLS * TILE, ROWS * TILE))
    col, row = np.floor(tu * COLS).astype(int), np.floor(tv * ROWS).astype(int)
    s = 1 - 2 * MARGIN
    u = (tu * COLS - col - MARGIN) / s
    v = (tv * ROWS - row - MARGIN) / s
    return row * COLS + col, u, v


def bake_bump_normal(ob):
    node = ob.data.materials[0].node_tree.nodes["AB Bump"]
    rgb, covered = bake.bake_emission(ob, node.outputs["Normal"], (COLS * TILE, ROWS * TILE))
    return rgb, covered


def shade(ob, ab, **settings):
    """Run the operator with these settings (its properties define the result, as in the redo
    panel); returns the object's settings as core HeightSettings."""
    assert bpy.context.active_object == ob
    assert bpy.ops.analytic_bump.add_bump_material(**settings) == {"FINISHED"}
    hs = ab.sync.height_settings(ob)
    for k, v in settings.items():
        assert getattr(hs, k) == pytest.approx(v), k
    return hs


def reference(ab, hs, patch, u, v, matrix=np.eye(4)):
    d = ab.teapot.evaluate_points(patch, u, v)
    pole = np.array([ab.teapot.pole_axis(k) for k in range(32)])[patch]
    _, gu, gv = ab.height.evaluate(hs, np.stack([u, v], -1), pole)
    nb = ab.bump.first_order_normal(d["dp_du"], d["dp_dv"], d["normal"], gu, gv)
    return ab.bump.transform_normal(matrix, nb)


def measured_angles(ab, ob, hs, matrix=np.eye(4)):
    rgb, covered = bake_bump_normal(ob)
    patch, u, v = atlas_texels()
    inside = covered & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    got = rgb[inside]
    assert np.isfinite(got).all()
    ref = reference(ab, hs, patch[inside], u[inside], v[inside], matrix)
    got = got / np.linalg.norm(got, axis=-1, keepdims=True)
    return ab.bump.angle_deg(got, ref), patch[inside], v[inside]


POLES = [20, 21, 22, 23, 28, 29, 30, 31]  # lid-top and bottom patches: v = 0 collapses


@pytest.mark.slow
@pytest.mark.parametrize("pattern,amplitude", [("WAVES", 0.02), ("SCALES", 0.01), ("DIMPLES", 0.02)])
def test_bump_group_equals_first_order_formula(clean_scene, ab, pattern, amplitude):
    """The shader interpolates dp_du, dp_dv and n linearly over each triangle; the formula uses
    their exact values at (u, v).  That O(1/N^2) difference is the whole error: at 64 segments
    the median is ~0.008 deg but the spout's tightest bend reaches 0.75 deg; at 96 it is below
    0.45 deg everywhere, poles included (with the pole fade: see the next test)."""
    ob = add_teapot(96)
    add_atlas(ob)
    hs = shade(ob, ab, pattern=pattern, amplitude=amplitude, matrix=(6.0, 0.0, 0.0, 6.0), pole_fade=0.05)
    angles, patch, _ = measured_angles(ab, ob, hs)
    assert angles.size > 0.8 * 32 * TILE * TILE * (1 - 2 * MARGIN) ** 2
    poles = np.isin(patch, POLES)
    assert np.median(angles) <= 0.05, np.median(angles)
    assert angles.max() <= 0.5, (angles.max(), patch[np.argmax(angles)])
    assert np.median(angles[poles]) <= 0.05
    assert angles[poles].max() <= 0.5


POLE_ROW_96_BOUND = 0.3  # deg; measured 0.22 (bpy 5.2.4); the README says 0.25


@pytest.mark.slow
def test_without_the_fade_the_pole_row_is_the_only_exception(clean_scene, ab):
    """Without the fade, d varies along the collapsed edge, |m| -> 0 there and the first-order
    normal tilts towards 90 deg; in the first row of triangles at a pole a single pole vertex
    stands for a whole range of u, so the interpolated frame's error is amplified and does not
    shrink with N (measured: 4.2 deg at 64, 0.25 at 96, 1.8 at 128 segments).  Elsewhere the
    usual bounds hold; the pole row stays finite and well below the 85 deg tilt cap."""
    N = 96
    ob = add_teapot(N)
    add_atlas(ob)
    hs = shade(ob, ab, pattern="DIMPLES", amplitude=0.02, matrix=(6.0, 0.0, 0.0, 6.0), pole_fade=0.0)
    angles, patch, v = measured_angles(ab, ob, hs)
    first_row = np.isin(patch, POLES) & (v < 1.0 / N)
    print(f"[measured] no fade, N={N}: median {np.median(angles):.4f}, max off the pole row "
          f"{angles[~first_row].max():.4f}, pole row max {angles[first_row].max():.4f}")
    assert np.median(angles) <= 0.05
    assert angles[~first_row].max() <= 0.5
    # README: "0.25 deg at 96" in the first row of triangles at a pole
    assert angles[first_row].max() <= POLE_ROW_96_BOUND, angles[first_row].max()


def test_zero_amplitude_gives_the_unperturbed_normal(clean_scene, ab):
    ob = add_teapot(32)
    add_atlas(ob)
    hs = shade(ob, ab, pattern="SCALES", amplitude=0.0)
    rgb, covered = bake_bump_normal(ob)
    patch, u, v = atlas_texels()
    inside = covered & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    # the interpolated exact-normal attribute, normalised, is what amplitude 0 must return
    node = ob.data.materials[0].node_tree.nodes["AB Bump"]
    nrm, _ = bake.bake_emission(ob, node.inputs["Normal"].links[0].from_socket, (COLS * TILE, ROWS * TILE))
    nrm = nrm[inside] / np.linalg.norm(nrm[inside], axis=-1, keepdims=True)
    got = rgb[inside]
    assert np.abs(got - nrm).max() < 2e-6
    del hs


@pytest.mark.slow
@pytest.mark.parametrize("scale", [(1.0, 1.0, 1.0), (2.0, -0.5, 1.3), (1e-4, 1e-4, 1e-4), (1e4, 1e4, 1e4)])
def test_bump_normal_is_right_under_object_transforms(clean_scene, ab, scale):
    ob = add_teapot(96)
    ob.scale = scale
    ob.rotation_euler = (0.3, -0.2, 0.9)
    bpy.context.view_layer.update()
    add_atlas(ob)
    hs = shade(ob, ab, pattern="DIMPLES", amplitude=0.02, matrix=(6.0, 0.0, 0.0, 6.0), pole_fade=0.05)
    M = np.array(ob.matrix_world)
    angles, _, _ = measured_angles(ab, ob, hs, M)
    # A linear map changes small angles between vectors by at most its condition number: the
    # object-space interpolation error (<= 0.45 deg) may grow that much under a non-uniform scale.
    cond = np.linalg.cond(M[:3, :3])
    assert np.median(angles) <= 0.05
    assert angles.max() <= 0.5 * cond, (angles.max(), cond)


TILT_CAP_MARGIN_DEG = 0.5  # deg over the 85 deg cap: the shader's interpolated n vs the exact n


def test_pole_stays_finite_and_outward_at_any_amplitude(clean_scene, ab):
    """Knob top and bottom centre: no NaN, no normal into the surface, even for a huge bump."""
    ob = add_teapot(32, parts={"LID", "BOTTOM"})
    add_atlas(ob)
    for amplitude in (1e-6, 0.04, 5.0):
        hs = shade(ob, ab, pattern="ROUGH", amplitude=amplitude)
        rgb, covered = bake_bump_normal(ob)
        patch, u, v = atlas_texels()
        inside = covered & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 0.05)
        got = rgb[inside]
        assert np.isfinite(got).all()
        n = ab.teapot.evaluate_points(patch[inside], u[inside], np.clip(v[inside], 0, 1))["normal"]
        # README: the tilt from n is capped at 85 deg (core.bump.MAX_TILT_DEG), float32 included.
        # The baked normal is compared with the exact n, not the interpolated attribute the
        # shader saw: measured worst tilt 85.01 deg at amplitude 0.04, 85.23 at 5 (bpy 5.2.4).
        tilt = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", got, n) / np.linalg.norm(got, axis=-1), -1, 1)))
        print(f"[measured] amplitude {amplitude}: pole tilt max {tilt.max():.4f} deg")
        assert tilt.max() <= ab.bump.MAX_TILT_DEG + TILT_CAP_MARGIN_DEG, (amplitude, tilt.max())
        if amplitude == 5.0:
            assert tilt.max() >= ab.bump.MAX_TILT_DEG - 1.0  # the cap is what acts here
        assert np.allclose(np.linalg.norm(got, axis=-1), 1.0, atol=1e-4)
        del hs


def test_material_is_reused_not_duplicated(clean_scene, ab):
    ob = add_teapot(8)
    for _ in range(3):
        assert bpy.ops.analytic_bump.add_bump_material(pattern="TILES") == {"FINISHED"}
    ab_mats = [m for m in bpy.data.materials if m.name.startswith("AB Bump")]
    assert len(ab_mats) == 1
    groups = [g.name for g in bpy.data.node_groups]
    assert len(groups) == len(set(groups)) and not any(g.endswith(".001") for g in groups), groups
    assert ob.data.materials[0] == ab_mats[0]


def test_user_edits_to_the_material_survive_a_settings_change(clean_scene, ab):
    ob = add_teapot(8)
    assert bpy.ops.analytic_bump.add_bump_material(pole_fade=0.0) == {"FINISHED"}  # groups named by the pattern
    mat = ob.data.materials[0]
    bsdf = mat.node_tree.nodes[ab.material.BSDF_NODE]
    bsdf.inputs["Base Color"].default_value = (0.1, 0.5, 0.9, 1.0)
    ob.analytic_bump.amplitude = 0.03
    ob.analytic_bump.pattern = "SCALES"
    assert tuple(bsdf.inputs["Base Color"].default_value) == pytest.approx((0.1, 0.5, 0.9, 1.0))
    node = mat.node_tree.nodes[ab.material.HEIGHT_NODE]
    assert node.inputs["Amplitude"].default_value == pytest.approx(0.03)
    assert node.node_tree.name.endswith("Scales")


def test_mesh_without_the_attributes_is_refused_with_a_message(clean_scene, ab):
    bpy.ops.mesh.primitive_cube_add()
    with pytest.raises(RuntimeError, match="lacks"):
        bpy.ops.analytic_bump.add_bump_material()
    assert not [m for m in bpy.data.materials if m.name.startswith("AB Bump")]


def test_bad_expression_is_refused_and_nothing_changes(clean_scene, ab):
    ob = add_teapot(8)
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    before = ob.analytic_bump.pattern
    with pytest.raises(RuntimeError, match="unknown name|not allowed|expression"):
        bpy.ops.analytic_bump.add_bump_material(pattern="EXPRESSION", expression="sin(z)")
    assert ob.analytic_bump.pattern == before


def test_expression_pattern_in_the_material(clean_scene, ab):
    ob = add_teapot(32)
    add_atlas(ob)
    assert bpy.ops.analytic_bump.add_bump_material(
        pattern="EXPRESSION", expression="a*sin(2*pi*x)*cos(4*pi*y)", expression_params="a=0.5",
        amplitude=0.02) == {"FINISHED"}
    hs = ab.sync.height_settings(ob)
    angles, _, _ = measured_angles(ab, ob, hs)
    assert np.median(angles) <= 0.05


# Strength/Distance/Invert: the baked normal against core.bump, every texel (the pole row left
# out, see above), at 64 segments on Waves at L = 6 I (no flat areas: the gradient vanishes
# only on the crest lines).  Measured (bpy 5.2.4): p95 0.049-0.069 deg, max 0.72-0.96 deg (the
# interpolated frame at the spout); each setting moves the normal from the defaults' by a
# median of 18-74 deg, far above the bound.
SDI_P95_BOUND = 0.1  # deg
SDI_MAX_BOUND = 1.5  # deg


@pytest.mark.slow
def test_strength_distance_invert_follow_the_bump_node_conventions(clean_scene, ab):
    """AB Bump's Strength/Distance/Invert act as the Bump node's: invert = negated height,
    distance scales it, strength 0 gives the surface normal -- checked against core.bump at
    every texel, and each setting changes the result by far more than the tolerance."""
    ob = add_teapot(64)
    add_atlas(ob)
    hs = shade(ob, ab, pattern="WAVES", amplitude=0.01, matrix=(6.0, 0.0, 0.0, 6.0))
    node = ob.data.materials[0].node_tree.nodes["AB Bump"]
    patch, u, v = atlas_texels()
    default_ref = None
    for strength, distance, invert in ((1.0, 1.0, 0.0), (1.0, 1.0, 1.0), (1.0, 2.5, 0.0), (0.0, 1.0, 0.0), (0.4, 1.0, 0.0)):
        node.inputs["Strength"].default_value = strength
        node.inputs["Distance"].default_value = distance
        node.inputs["Invert"].default_value = invert
        rgb, covered = bake_bump_normal(ob)
        inside = covered & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
        got = rgb[inside] / np.linalg.norm(rgb[inside], axis=-1, keepdims=True)
        P, U, V = patch[inside], u[inside], v[inside]
        d = ab.teapot.evaluate_points(P, U, V)
        pole = np.array([ab.teapot.pole_axis(k) for k in range(32)])[P]
        _, gu, gv = ab.height.evaluate(hs, np.stack([U, V], -1), pole)
        ref = ab.bump.first_order_normal(d["dp_du"], d["dp_dv"], d["normal"], gu, gv,
                                         distance=distance, strength=strength, invert=bool(invert))
        away = ~(np.isin(P, POLES) & (V < 1.0 / 64))  # the pole row: see the test above
        err = ab.bump.angle_deg(got, ref)[away]
        if default_ref is None:
            default_ref = ref
            moved = None
        else:
            moved = np.median(ab.bump.angle_deg(ref, default_ref)[away])
        print(f"[measured] S={strength} D={distance} I={invert}: p95 {np.percentile(err, 95):.4f} "
              f"max {err.max():.4f} moved median {moved}")
        assert np.percentile(err, 95) <= SDI_P95_BOUND, (strength, distance, invert, np.percentile(err, 95))
        assert err.max() <= SDI_MAX_BOUND, (strength, distance, invert, err.max())
        if moved is not None:
            # the setting changes the normal by far more than the tolerance
            assert moved >= 20 * SDI_P95_BOUND, (strength, distance, invert, moved)
