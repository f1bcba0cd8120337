"""analytic_bump.bake: the normal map, read back as another renderer reads it (Blender's Normal
Map node, tangent space of the atlas UV map: MikkTSpace), against the material's own normal and
the float64 first-order formula; the height map against the float64 height."""

from __future__ import annotations

import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402

from . import bake  # noqa: E402

WIDTH = 256  # 32-texel tiles


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, height="core.height", bump="core.bump", teapot="core.teapot", atlas="core.atlas",
                         sync="bump.sync", bump_bake="bump.bake")


def _texels(ab, w, h):
    """(patch, u, v, inside) at every texel centre, from the atlas layout: patch k in column
    k % 8, row k // 8, inset by the margin (written out here, not the add-on's inverse)."""
    cols, rows, margin = ab.atlas.COLUMNS, ab.atlas.ROWS, ab.atlas.MARGIN
    tu, tv = bake.texel_uv((w, h))
    col, row = np.floor(tu * cols).astype(int), np.floor(tv * rows).astype(int)
    u = (tu * cols - col - margin) / (1 - 2 * margin)
    v = (tv * rows - row - margin) / (1 - 2 * margin)
    # half a texel inside the tile's square: wholly covered by the patch's faces
    pad = 0.5 * cols / w / (1 - 2 * margin)
    inside = (u > pad) & (u < 1 - pad) & (v > pad) & (v < 1 - pad)
    return row * cols + col, np.clip(u, 0, 1), np.clip(v, 0, 1), inside


def _load(path):
    image = bpy.data.images.load(path)
    image.colorspace_settings.name = "Non-Color"
    w, h = image.size
    px = np.empty(w * h * 4, np.float32)
    image.pixels.foreach_get(px)
    return image, px.reshape(h, w, 4).astype(np.float64)


def _unit(x):
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


@pytest.mark.slow
def test_the_baked_maps_are_the_materials_normal_and_height(clean_scene, ab, tmp_path):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=48) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", amplitude=0.02, matrix=(2.0, 0.0, 0.0, 2.0)) \
        == {"FINISHED"}
    assert bpy.ops.analytic_bump.bake(size=WIDTH, directory=str(tmp_path)) == {"FINISHED"}
    assert sorted(os.listdir(tmp_path)) == ["Teapot_height.exr", "Teapot_normal.png"]
    hs = ab.sync.height_settings(ob)
    w, h = ab.atlas.image_size(WIDTH)
    patch, u, v, inside = _texels(ab, w, h)
    pole = np.array([ab.teapot.pole_axis(k) for k in range(32)])[patch]
    expect, gu, gv = ab.height.evaluate(hs, np.stack([u, v], -1), pole)

    # the normal map, decoded by Blender's Normal Map node in the atlas' tangent space
    image, _ = _load(str(tmp_path / "Teapot_normal.png"))
    ob.data.uv_layers.active = ob.data.uv_layers[ab.bump_bake.ATLAS_UV]

    def decoded(tree):
        uvmap = tree.nodes.new("ShaderNodeUVMap")
        uvmap.uv_map = ab.bump_bake.ATLAS_UV
        tex = tree.nodes.new("ShaderNodeTexImage")
        tex.image, tex.interpolation = image, "Closest"
        tree.links.new(uvmap.outputs["UV"], tex.inputs["Vector"])
        nmap = tree.nodes.new("ShaderNodeNormalMap")
        nmap.space, nmap.uv_map = "TANGENT", ab.bump_bake.ATLAS_UV
        tree.links.new(tex.outputs["Color"], nmap.inputs["Color"])
        return nmap.outputs["Normal"]

    got, covered = bake.bake_emission(ob, decoded, (w, h))
    own, covered_own = bake.bake_emission(ob, ob.analytic_bump.material.node_tree.nodes["AB Bump"].outputs["Normal"],
                                          (w, h))
    keep = inside & covered & covered_own
    assert keep.mean() > 0.8
    # the height, in object units, against float64, where a face covers the texel (the pole
    # row's triangles leave gaps in their tile)
    _, height = _load(str(tmp_path / "Teapot_height.exr"))
    assert height.shape[:2] == (h, w)
    err = np.abs(height[..., 0] - expect)[keep]
    print(f"[measured] height: max error {err.max():.3g} (amplitude {hs.amplitude:g})")
    assert err.max() <= 1e-3 * hs.amplitude  # float32 graph: measured 1.7e-6 (8e-5 of the amplitude)
    assert np.abs(expect[keep]).max() > 0.5 * hs.amplitude  # it is the pattern, not zeros
    d = ab.teapot.evaluate_points(patch[keep], u[keep], v[keep])
    formula = ab.bump.first_order_normal(d["dp_du"], d["dp_dv"], d["normal"], gu[keep], gv[keep])
    vs_own = ab.bump.angle_deg(_unit(got[keep]), _unit(own[keep]))
    vs_formula = ab.bump.angle_deg(_unit(got[keep]), formula)
    print(f"[measured] decoded vs the material's normal: median {np.median(vs_own):.4f} "
          f"p99 {np.percentile(vs_own, 99):.4f} max {vs_own.max():.4f} deg; vs float64: median "
          f"{np.median(vs_formula):.4f} max {vs_formula.max():.4f} deg")
    # measured (bpy 5.2.4): the material's own normal, read back through the file and the
    # Normal Map node: median 0.0032, p99 0.094, max 0.43 deg (16-bit steps, the frame's
    # interpolation); the float64 formula at 48 segments: median 0.012, max 1.28 deg.  Baked
    # through the Principled BSDF (Cycles adjusts its normal) it was p99 19 deg.
    assert np.median(vs_own) <= 0.02 and np.percentile(vs_own, 99) <= 0.3 and vs_own.max() <= 1.5
    assert np.median(vs_formula) <= 0.05 and vs_formula.max() <= 3.0


def test_bake_refuses_what_it_cannot_bake_and_makes_no_copies(clean_scene, ab, tmp_path):
    bpy.ops.mesh.primitive_cube_add()
    with pytest.raises(RuntimeError, match="not a Bézier teapot"):
        bpy.ops.analytic_bump.bake(directory=str(tmp_path))
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    with pytest.raises(RuntimeError, match="Add Bump Material first"):
        bpy.ops.analytic_bump.bake(directory=str(tmp_path))
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    with pytest.raises(RuntimeError, match="Save the .blend file first"):
        bpy.ops.analytic_bump.bake()  # the default folder is next to the (unsaved) file
    with pytest.raises(RuntimeError, match="at least one map"):
        bpy.ops.analytic_bump.bake(directory=str(tmp_path), maps=set())
    assert not os.listdir(tmp_path)
    images = len(bpy.data.images)
    for _ in range(2):
        assert bpy.ops.analytic_bump.bake(size=64, directory=str(tmp_path), maps={"HEIGHT"}) == {"FINISHED"}
    assert os.listdir(tmp_path) == ["Teapot_height.exr"]
    assert len(bpy.data.images) == images + 1  # the bake's image, reused the second time
    assert len(bpy.context.active_object.data.uv_layers) == 2  # UVMap and the atlas, once
    assert bpy.context.active_object.data.uv_layers.active.name == "UVMap"


@pytest.mark.slow
def test_render_script_bakes(tmp_path):
    from .test_scripts import run_script

    r = run_script("render.py", "--mode", "bake", "--pattern", "DIMPLES", "--width", "64", "--resolution", "4",
                   "--samples", "1", "--out", str(tmp_path / "maps"))
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(tmp_path / "maps")) == ["Teapot_height.exr", "Teapot_normal.png"]
    assert "wrote" in r.stdout and "Teapot_normal.png" in r.stdout
    image = bpy.data.images.load(str(tmp_path / "maps" / "Teapot_normal.png"))
    assert tuple(image.size) == (64, 32)
