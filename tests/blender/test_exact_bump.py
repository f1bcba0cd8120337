"""The exact bump model (AB Bump · Exact) and the analytic twin against the float64 exact
normal of p^ = p + h n (core.bump.exact_normal with core.shape's n_u, n_v), by baking the
shading normal into the 32-tile atlas of test_bump_material."""

from __future__ import annotations

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402
from .test_bump_material import (COLS, POLES, ROWS, TILE, add_atlas, add_teapot,  # noqa: E402
                                 atlas_texels)
from . import bake  # noqa: E402

MATRIX = (3.0, 1.0, -1.0, 2.0)  # sheared and anisotropic: docs/comparison.md's baked errors use it
GRAZING_DEG = 60.0  # the targets hold where the exact surface's tilt is below 60 degrees (core.fold's grazing)


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, height="core.height", bump="core.bump", teapot="core.teapot",
                         shape="core.shape", sync="bump.sync", material="bump.material")


def exact_reference(ab, hs, patch, u, v):
    """(exact unit normal, its tilt from n in degrees) in object space, float64."""
    d = ab.teapot.evaluate_points(patch, u, v)
    n_u, n_v = ab.shape.teapot_point_derivatives(patch, u, v, d)
    pole = np.array([ab.teapot.pole_axis(k) for k in range(32)])[patch]
    h, gu, gv = ab.height.evaluate(hs, np.stack([u, v], -1), pole)
    ref = ab.bump.exact_normal(d["dp_du"], d["dp_dv"], d["normal"], n_u, n_v, h, gu, gv)
    return ref, ab.bump.angle_deg(ref, d["normal"])


def front_facing(ob):
    """Texels the bake sees from the front: a coarse displaced mesh has triangles turned over
    (its geometry, not its shading), where Blender flips every normal."""
    tree = ob.data.materials[0].node_tree
    geo = tree.nodes.new("ShaderNodeNewGeometry")
    try:
        back, covered = bake.bake_emission(ob, geo.outputs["Backfacing"], (COLS * TILE, ROWS * TILE))
    finally:
        tree.nodes.remove(geo)
    return covered & (back[..., 0] < 0.5)


def baked_angles(ab, ob, hs, node_name="AB Bump", front=None):
    node = ob.data.materials[0].node_tree.nodes[node_name]
    rgb, covered = bake.bake_emission(ob, node.outputs["Normal"], (COLS * TILE, ROWS * TILE))
    patch, u, v = atlas_texels()
    inside = covered & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    if front is not None:
        inside &= front
    got = rgb[inside]
    assert np.isfinite(got).all()
    got = got / np.linalg.norm(got, axis=-1, keepdims=True)
    P, U, V = patch[inside], u[inside], v[inside]
    ref, tilt = exact_reference(ab, hs, P, U, V)
    return ab.bump.angle_deg(got, ref), P, V, tilt


def per_patch(angles, patch, keep):
    """{patch: (median, p99)} over the kept texels."""
    out = {}
    for k in range(32):
        a = angles[keep & (patch == k)]
        if a.size:
            out[k] = (float(np.median(a)), float(np.percentile(a, 99)))
    return out


def shade(ob, ab, **settings):
    assert bpy.context.active_object == ob
    assert bpy.ops.analytic_bump.add_bump_material(**settings) == {"FINISHED"}
    return ab.sync.height_settings(ob)


@pytest.mark.slow
@pytest.mark.parametrize("amplitude", [0.02, 0.04])
def test_exact_bump_equals_the_exact_normal(clean_scene, ab, amplitude):
    """At 64 segments what is left is the interpolation of the mesh's frame and float32."""
    N = 64
    ob = add_teapot(N)
    add_atlas(ob)
    hs = shade(ob, ab, pattern="WAVES", amplitude=amplitude, matrix=MATRIX, bump_model="EXACT")
    assert ob.data.materials[0].node_tree.nodes["AB Bump"].node_tree.name.startswith("AB Bump · Exact")
    angles, patch, v, tilt = baked_angles(ab, ob, hs)
    keep = ~(np.isin(patch, POLES) & (v < 1.0 / N)) & (tilt < GRAZING_DEG)
    assert keep.mean() > 0.4  # Waves at L = (3, 1; -1, 2) is steep: measured 68% / 44% under 60 degrees
    stats = per_patch(angles, patch, keep)
    assert len(stats) == 32
    for k, (median, p99) in sorted(stats.items()):
        print(f"exact bump, amplitude {amplitude}, patch {k}: median {median:.4f}, p99 {p99:.4f}")
    for k, (median, p99) in stats.items():
        # the targets (docs/comparison.md); measured (5.2.4), worst patch: median 0.035 / 0.038, p99 0.215 / 0.243
        # (amplitude 0.02 / 0.04) -- the interpolated mesh frame at 64 segments
        assert median <= 0.05, (k, median)
        assert p99 <= 0.5, (k, p99)


def test_analytic_twin_is_exact_at_16_segments(clean_scene, ab):
    """The twin at 16 segments, shaded ANALYTIC: the exact normal of p + h n from its own
    attributes, on the patch's own frame (the mesh frame's interpolation alone was measured at
    medians up to 0.40 degrees and p99 3.5 degrees here); the displacement moves P only."""
    N = 16
    ob = add_teapot(32)
    hs = shade(ob, ab, pattern="WAVES", amplitude=0.02, matrix=MATRIX)  # the source's frame: MESH
    assert bpy.ops.analytic_bump.add_displaced_twin(resolution=N, shading="ANALYTIC") == {"FINISHED"}
    twin = next(o for o in bpy.data.objects if o.analytic_bump.source == ob)
    mat = twin.data.materials[0]
    assert mat.node_tree.nodes["AB Bump"].node_tree.name.startswith("AB Bump · Exact")
    assert mat.node_tree.nodes["AB Bump"].inputs["Tangent U"].links[0].from_node.name == ab.material.PATCH_FRAME_NODE
    bpy.context.view_layer.objects.active = twin
    add_atlas(twin)
    front = front_facing(twin)
    angles, patch, v, tilt = baked_angles(ab, twin, hs, front=front)
    keep = ~(np.isin(patch, POLES) & (v < 1.0 / N)) & (tilt < GRAZING_DEG)
    stats = per_patch(angles, patch, keep)
    assert len(stats) == 32
    for k, (median, p99) in sorted(stats.items()):
        print(f"analytic twin at {N}, patch {k}: median {median:.4f}, p99 {p99:.4f}")
    for k, (median, p99) in stats.items():
        # the target is 0.1 / 1 degree (docs/comparison.md); measured (5.2.4): medians <= 0.0015, p99 <= 0.030
        assert median <= 0.01, (k, median)
        assert p99 <= 0.1, (k, p99)
    # live: a settings change reaches the twin's material
    ob.analytic_bump.amplitude = 0.03
    node = mat.node_tree.nodes[ab.material.HEIGHT_NODE]
    assert node.inputs["Amplitude"].default_value == pytest.approx(0.03)


@pytest.mark.parametrize("model", ["FIRST_ORDER", "EXACT"])
def test_zero_amplitude_gives_the_unperturbed_normal(clean_scene, ab, model):
    ob = add_teapot(16)
    add_atlas(ob)
    shade(ob, ab, pattern="WAVES", amplitude=0.0, matrix=MATRIX, bump_model=model)
    node = ob.data.materials[0].node_tree.nodes["AB Bump"]
    size = (COLS * TILE // 2, ROWS * TILE // 2)
    rgb, covered = bake.bake_emission(ob, node.outputs["Normal"], size)
    nrm, _ = bake.bake_emission(ob, node.inputs["Normal"].links[0].from_socket, size)
    nrm = nrm[covered] / np.linalg.norm(nrm[covered], axis=-1, keepdims=True)
    # measured: 6e-8 (float32 rounding of normalize and the identity transform)
    assert np.abs(rgb[covered] - nrm).max() < 2e-6


def test_bump_model_is_live_and_reuses_its_groups(clean_scene, ab):
    ob = add_teapot(8)
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES") == {"FINISHED"}
    tree = ob.data.materials[0].node_tree
    assert tree.nodes["AB Bump"].node_tree.name == "AB Bump"
    for model, name in (("EXACT", "AB Bump · Exact"), ("FIRST_ORDER", "AB Bump"), ("EXACT", "AB Bump · Exact")):
        ob.analytic_bump.bump_model = model
        assert tree.nodes["AB Bump"].node_tree.name == name
    assert tree.nodes["AB Bump"].inputs["Height"].is_linked
    assert {"AB Attribute dn_du", "AB Attribute dn_dv"} <= set(tree.nodes.keys())
    ob.analytic_bump.bump_model = "FIRST_ORDER"
    assert "AB Attribute dn_du" not in tree.nodes  # no unused attribute reads left behind
    groups = [g.name for g in bpy.data.node_groups if g.name.startswith("AB Bump")]
    assert sorted(groups) == ["AB Bump", "AB Bump · Exact"], groups


def test_exact_model_refused_on_a_mesh_without_dn(clean_scene, ab):
    ob = add_teapot(8)
    ob.data.attributes.remove(ob.data.attributes["dn_du"])
    with pytest.raises(RuntimeError, match="dn_du"):
        bpy.ops.analytic_bump.add_bump_material(bump_model="EXACT")


@pytest.mark.parametrize("n,size", [(7, 1.0), (4, 2.5)])
def test_mesh_carries_dn_du_dn_dv_at_every_vertex(clean_scene, addon, ab, n, size):
    """The point attributes against core.shape's scattered-point path (poles included), which
    do not change with the size."""
    build = addon_modules(addon, build="mesh.build").build
    mesh = build.teapot_mesh(n, size=size)
    nv = len(mesh.vertices)
    uv = np.empty(nv * 2, np.float32)
    mesh.attributes["patch_uv"].data.foreach_get("vector", uv)
    uv = uv.reshape(-1, 2).astype(np.float64)
    patch = np.repeat(np.arange(32), (n + 1) ** 2)
    ref = ab.shape.teapot_point_derivatives(patch, uv[:, 0], uv[:, 1])
    for name, want in zip(("dn_du", "dn_dv"), ref):
        got = np.empty(nv * 3, np.float32)
        mesh.attributes[name].data.foreach_get("vector", got)
        # measured: 4.6e-7 (float32 of values up to ~6)
        np.testing.assert_allclose(got.reshape(-1, 3), want, rtol=0, atol=2e-6 * np.abs(want).max(), err_msg=name)
    assert np.abs(ref[1][np.isin(patch, POLES) & (uv[:, 1] == 0)]).max() > 0.1  # pole rows not zero


@pytest.mark.slow
def test_exact_model_follows_the_bump_node_conventions(clean_scene, ab):
    """Distance scales h as well as its gradient (the shaded surface is p + Distance h n),
    Invert negates both, Strength mixes with n -- against core.bump.exact_normal."""
    N = 32
    ob = add_teapot(N)
    add_atlas(ob)
    hs = shade(ob, ab, pattern="WAVES", amplitude=0.01, matrix=MATRIX, bump_model="EXACT")
    node = ob.data.materials[0].node_tree.nodes["AB Bump"]
    patch, u, v = atlas_texels()
    for strength, distance, invert in ((1.0, 2.5, 0.0), (1.0, 1.0, 1.0), (0.4, 1.0, 0.0)):
        node.inputs["Strength"].default_value = strength
        node.inputs["Distance"].default_value = distance
        node.inputs["Invert"].default_value = invert
        rgb, covered = bake.bake_emission(ob, node.outputs["Normal"], (COLS * TILE, ROWS * TILE))
        inside = covered & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
        got = rgb[inside] / np.linalg.norm(rgb[inside], axis=-1, keepdims=True)
        P, U, V = patch[inside], u[inside], v[inside]
        d = ab.teapot.evaluate_points(P, U, V)
        n_u, n_v = ab.shape.teapot_point_derivatives(P, U, V, d)
        pole = np.array([ab.teapot.pole_axis(k) for k in range(32)])[P]
        h, gu, gv = ab.height.evaluate(hs, np.stack([U, V], -1), pole)
        ref = ab.bump.exact_normal(d["dp_du"], d["dp_dv"], d["normal"], n_u, n_v, h, gu, gv,
                                   distance=distance, strength=strength, invert=bool(invert))
        plain = ab.bump.exact_normal(d["dp_du"], d["dp_dv"], d["normal"], n_u, n_v, h, gu, gv)
        away = ~(np.isin(P, POLES) & (V < 1.0 / N))
        err = ab.bump.angle_deg(got, ref)[away]
        # each setting moves the normal by far more than the tolerance
        assert np.median(ab.bump.angle_deg(ref, plain)[away]) > 1.0, (strength, distance, invert)
        assert np.median(err) <= 0.05, (strength, distance, invert, np.median(err))
