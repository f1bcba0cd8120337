"""frame='PATCH': the AB Patch Frame group against numpy, and the bump it feeds against the
float64 first-order formula at a coarse mesh -- by baking (Cycles EMIT) a 32-tile atlas, as
test_bump_material.py does (each texel gives (patch, u, v))."""

from __future__ import annotations

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402

from . import bake  # noqa: E402
from .test_bump_material import COLS, POLES, ROWS, add_atlas, add_teapot  # noqa: E402

TILE = 32  # texels per atlas tile side: 32 x 1024 points, enough for medians and p99s
MARGIN = 0.02
L = (3.0, 1.0, -1.0, 2.0)  # sheared and anisotropic, as in docs/comparison.md's baked errors
WAVES = dict(pattern="WAVES", amplitude=0.01, matrix=L, waves_cross=0.6, waves_sharpness=0.3)


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, height="core.height", bump="core.bump", teapot="core.teapot",
                         bezier="core.bezier", material="bump.material", sync="bump.sync",
                         pfg="nodes.patch_frame_group", checksum="mesh.checksum", panel="ui.panel")


def atlas_texels(tile=TILE):
    tu, tv = bake.texel_uv((COLS * tile, ROWS * tile))
    col, row = np.floor(tu * COLS).astype(int), np.floor(tv * ROWS).astype(int)
    s = 1 - 2 * MARGIN
    return row * COLS + col, (tu * COLS - col - MARGIN) / s, (tv * ROWS - row - MARGIN) / s


def bake_atlas(ob, source, tile=TILE):
    rgb, covered = bake.bake_emission(ob, source, (COLS * tile, ROWS * tile))
    patch, u, v = atlas_texels(tile)
    inside = covered & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    return rgb[inside], patch[inside], u[inside], v[inside]


def set_frame(ob, ab, frame):
    """frame='PATCH' or 'MESH' through the object's setting (live, like the panel)."""
    ob.analytic_bump.frame = frame
    assert ob.analytic_bump.error == ""
    tree = ob.data.materials[0].node_tree
    linked = tree.nodes["AB Bump"].inputs["Tangent U"].links[0].from_node
    assert (linked.bl_idname == "ShaderNodeGroup") == (frame == "PATCH")


def first_order_reference(ab, hs, patch, u, v):
    d = ab.teapot.evaluate_points(patch, u, v)
    pole = np.array([ab.teapot.pole_axis(k) for k in range(32)])[patch]
    _, gu, gv = ab.height.evaluate(hs, np.stack([u, v], -1), pole)
    return ab.bump.first_order_normal(d["dp_du"], d["dp_dv"], d["normal"], gu, gv), d["normal"]


def test_group_agrees_with_numpy_on_every_patch(clean_scene, ab):
    """p_u, p_v, p_uu, p_uv, p_vv, n, n_u, n_v baked from the control-point face attributes on a
    2-segment teapot (the mesh's own interpolation would be far off) against core.bezier's
    einsum evaluation and core.bump.normal_derivatives (another code path), in float64."""
    ob = add_teapot(2)
    add_atlas(ob)

    def via_group(name):
        def build(tree):
            uv = tree.nodes.new("ShaderNodeUVMap")
            uv.uv_map = "UVMap"
            node = tree.nodes.new("ShaderNodeGroup")
            node.node_tree = ab.pfg.patch_frame_group(exact=True)
            tree.links.new(uv.outputs["UV"], node.inputs["UV"])
            return node.outputs[name]
        return build

    def via_emission(name):  # the same emitter, for the derivatives the group keeps inside
        def build(tree):
            uv = tree.nodes.new("ShaderNodeUVMap")
            uv.uv_map = "UVMap"
            return ab.pfg.emit_frame(tree, uv.outputs["UV"], exact=True)[name]
        return build

    got = {}
    for name in ("Tangent U", "Tangent V", "Normal", "Normal U", "Normal V"):
        got[name], patch, u, v = bake_atlas(ob, via_group(name))
    for name in ("d2p_du2", "d2p_dudv", "d2p_dv2"):
        got[name], *_ = bake_atlas(ob, via_emission(name))
    assert set(np.unique(patch)) == set(range(32))
    d = ab.bezier.evaluate(ab.teapot.patches()[patch], u, v)
    ref = {"Tangent U": d["dp_du"], "Tangent V": d["dp_dv"], "d2p_du2": d["d2p_du2"],
           "d2p_dudv": d["d2p_dudv"], "d2p_dv2": d["d2p_dv2"]}
    d["normal"] = ab.teapot.evaluate_points(patch, u, v)["normal"]
    ref["Normal"] = d["normal"]
    ref["Normal U"], ref["Normal V"] = ab.bump.normal_derivatives(d)
    scale = {name: np.abs(r).max() for name, r in ref.items()}
    pole_band = np.isin(patch, POLES) & (v < 2e-3)
    assert not pole_band.any()  # texel centres stay 1/(2 TILE) clear of the edge
    for name, r in ref.items():
        assert np.isfinite(got[name]).all(), name
        err = np.abs(got[name] - r).max() / scale[name]
        # measured (5.2.4), relative to the largest value: <= 1.5e-6 for p's derivatives, 1.2e-5
        # for n and 1.7e-5 for n_u, n_v (float32 rounding, amplified by 1/|m| near the poles)
        assert err <= (1e-4 if name.startswith("Normal") else 1e-5), (name, err)


def test_patch_frame_bump_at_8_segments_meets_the_targets(clean_scene, ab):
    """The patch frame's target: at 8 segments, median <= 0.02 deg and p99 <= 0.2 deg on every patch
    away from collapsed edges, against the float64 first-order formula; no NaN, no flip."""
    ob = add_teapot(8)
    add_atlas(ob)
    assert bpy.ops.analytic_bump.add_bump_material(**WAVES) == {"FINISHED"}
    hs = ab.sync.height_settings(ob)
    set_frame(ob, ab, "PATCH")
    node = ob.data.materials[0].node_tree.nodes["AB Bump"]
    got, patch, u, v = bake_atlas(ob, node.outputs["Normal"], tile=64)
    assert np.isfinite(got).all()
    got = got / np.linalg.norm(got, axis=-1, keepdims=True)
    ref, n = first_order_reference(ab, hs, patch, u, v)
    angles = ab.bump.angle_deg(got, ref)
    assert (np.einsum("ij,ij->i", got, n) > 0).all()  # never into the surface, poles included
    away = ~(np.isin(patch, POLES) & (v < 0.02))
    worst = []
    for k in range(32):
        a = angles[(patch == k) & away]
        assert a.size > 1000
        worst.append((np.median(a), np.percentile(a, 99), k))
    # measured (5.2.4): the worst patch's median 0.0005 deg, p99 0.0095 deg (float32 only; the
    # targets are 0.02 and 0.2); within 0.02 of a pole 0.0038 deg at most
    assert max(w[0] for w in worst) <= 0.005, max(worst)
    assert max(w[1] for w in worst) <= 0.05, max(worst, key=lambda w: w[1])
    assert angles[~away].max() <= 0.05, angles[~away].max()


@pytest.mark.slow
def test_patch_and_mesh_frames_agree_at_64_segments(clean_scene, ab):
    """At 64 segments the mesh's interpolated frame is within today's tolerance of the exact one
    (test_bump_material: median <= 0.05 deg), so the two frames must agree to that."""
    ob = add_teapot(64)
    add_atlas(ob)
    assert bpy.ops.analytic_bump.add_bump_material(**WAVES) == {"FINISHED"}
    node = ob.data.materials[0].node_tree.nodes["AB Bump"]
    mesh_normal, patch, _, v = bake_atlas(ob, node.outputs["Normal"])
    set_frame(ob, ab, "PATCH")
    patch_normal, *_ = bake_atlas(ob, node.outputs["Normal"])
    angles = ab.bump.angle_deg(mesh_normal / np.linalg.norm(mesh_normal, axis=-1, keepdims=True),
                               patch_normal / np.linalg.norm(patch_normal, axis=-1, keepdims=True))
    away = ~(np.isin(patch, POLES) & (v < 1 / 64))
    # measured (5.2.4): median 0.0064 deg, p99 0.11 deg, max 0.50 deg (the spout's tightest bend)
    assert np.median(angles) <= 0.02
    assert np.percentile(angles[away], 99) <= 0.25
    assert angles[away].max() <= 1.0


def test_edited_mesh_keeps_rendering_with_mesh_and_patch_says_so(clean_scene, ab):
    ob = add_teapot(8)
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", amplitude=0.01) == {"FINISHED"}
    mesh = ob.data
    assert ab.checksum.is_edited(mesh) is False
    assert ab.panel.frame_note(ob, "PATCH") == ""
    co = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    co[2::3] *= 1.2  # the user stretches the teapot in Edit Mode
    mesh.vertices.foreach_set("co", co)
    mesh.update()
    assert ab.checksum.is_edited(mesh, now=1e9) is True
    assert "patches" in ab.panel.frame_note(ob, "PATCH")
    assert "tangents" in ab.panel.frame_note(ob, "MESH")  # said for every frame
    node = mesh.materials[0].node_tree.nodes["AB Bump"]
    normal, covered = bake.bake_emission(ob, node.outputs["Normal"], (64, 64))
    assert covered.sum() > 500 and np.isfinite(normal[covered]).all()
    assert np.allclose(np.linalg.norm(normal[covered], axis=-1), 1.0, atol=1e-4)


def test_control_points_survive_the_twins_modifier(clean_scene, ab):
    """The analytic twin's shading (frame='PATCH') reads the same face attributes after its AB
    Displace modifier, unchanged: so it depends on neither the twin's resolution nor its
    interpolation."""
    ob = add_teapot(4)
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES") == {"FINISHED"}
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=6, shading="ANALYTIC") == {"FINISHED"}
    twin = bpy.context.active_object if bpy.context.active_object != ob else ab.sync.twins_of(ob)[0]
    evaluated = twin.evaluated_get(bpy.context.evaluated_depsgraph_get()).to_mesh()
    try:
        faces = len(evaluated.polygons)
        patch = np.empty(faces, np.int32)
        evaluated.attributes["patch_index"].data.foreach_get("value", patch)
        pf = ab.pfg.patch_frame
        ref = pf.pack_control_points(ab.teapot.patches()[patch] * twin.data["analytic_bump_teapot"]["size"])
        for k, name in enumerate(pf.CONTROL_POINT_NAMES):
            attr = evaluated.attributes[name]
            assert (attr.domain, attr.data_type) == ("FACE", "FLOAT_COLOR")
            got = np.empty(faces * 4, np.float32)
            attr.data.foreach_get("color", got)
            assert np.abs(got.reshape(-1, 4) - ref[:, k]).max() <= 1e-6, name
    finally:
        twin.evaluated_get(bpy.context.evaluated_depsgraph_get()).to_mesh_clear()


def test_exact_model_with_the_patch_frame_at_8_segments(clean_scene, ab):
    """bump_model='EXACT' fed by the exact variant of the group (n_u, n_v at the shading point)
    against the float64 exact normal of p + h n: at 8 segments as good as float32 allows."""
    ob = add_teapot(8)
    add_atlas(ob)
    assert bpy.ops.analytic_bump.add_bump_material(bump_model="EXACT", frame="PATCH", **WAVES) == {"FINISHED"}
    hs = ab.sync.height_settings(ob)
    frame_node = ob.data.materials[0].node_tree.nodes["AB Patch Frame"]
    assert frame_node.node_tree.name == ab.pfg.NAME  # the exact variant, with Normal U/V
    node = ob.data.materials[0].node_tree.nodes["AB Bump"]
    got, patch, u, v = bake_atlas(ob, node.outputs["Normal"], tile=48)
    assert np.isfinite(got).all()
    got = got / np.linalg.norm(got, axis=-1, keepdims=True)
    d = ab.teapot.evaluate_points(patch, u, v)
    pole = np.array([ab.teapot.pole_axis(k) for k in range(32)])[patch]
    h, gu, gv = ab.height.evaluate(hs, np.stack([u, v], -1), pole)
    ref = ab.bump.displaced_normal(d, h, gu, gv)
    angles = ab.bump.angle_deg(got, ref)
    # the exact bump's measure (test_exact_bump.py): away from collapsed edges and where the
    # exact surface is not grazing (tilt < 60 deg; at the spout's tightest bend 1 + h kappa < 0
    # at this amplitude: p + h n folds there and its normal turns over, which the bump's 85 deg
    # tilt cap does not follow)
    tilt = ab.bump.angle_deg(ref, d["normal"])
    ok = ~(np.isin(patch, POLES) & (v < 0.02)) & (tilt < 60.0)
    assert ok.mean() > 0.9  # measured 0.946 (Waves at L = (3, 1; -1, 2) tilts the small patches far)
    # measured (5.2.4): median 0.00017 deg, p99 0.0036 deg, max 0.015 deg (the exact bump's
    # targets at 64 segments with the mesh's frame: 0.05 and 0.5)
    assert np.median(angles[ok]) <= 0.002
    assert np.percentile(angles[ok], 99) <= 0.02
    assert angles[ok].max() <= 0.1
