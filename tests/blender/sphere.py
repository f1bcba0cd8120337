"""The UV sphere measurement (tests/blender/test_any_mesh.py, bench/sphere_table.py): a prepared
Blender UV sphere's baked bump normal -- the analytic bump's and the Bump node's, fed by the same
height -- against the first-order bump of the TRUE sphere, in float64 and closed form
(``core.mesh_frames.uv_sphere_frame``: the sphere in its own UV map's parametrisation).

The sphere's UV map covers [0, 1]^2 once, so a bake over it gives the normal at every texel's
(u, v) with no atlas.  Only texels in the band ``BAND`` of v count ("away from the poles":
there dp/du shrinks to 0 and the pole fans' UVs are not the sphere's).
"""

from __future__ import annotations

import bpy
import numpy as np

from . import bake

# The pattern: crossed sine waves, 8 x 4 across the UV square (whole numbers: they join across
# the u seam), amplitude 0.016 on the unit sphere.  Its first-order tilt of the true sphere's
# normal in the band, measured (float64, 800 x 300 points): 5th percentile 2.4 deg, median 6.4,
# 95th 10.3, max 11.3.
PATTERN = {"pattern": "WAVES", "amplitude": 0.016,
           "params": {"waves_x": 8.0, "waves_y": 4.0, "sharpness": 0.0, "cross": 1.0}}
BAND = (0.2, 0.8)  # v: latitudes within 54 degrees of the equator
BAKE_SIZE = (256, 128)
METHODS = ("ANALYTIC", "BUMP_NODE")


def add_sphere(segments: int, rings: int | None = None):
    """Blender's UV sphere (radius 1, smooth shaded), the active object."""
    rings = rings or segments // 2
    bpy.ops.mesh.primitive_uv_sphere_add(segments=segments, ring_count=rings, radius=1.0)
    ob = bpy.context.active_object
    ob.data.polygons.foreach_set("use_smooth", [True] * len(ob.data.polygons))
    ob.data.update()
    return ob


def shade(ab, ob, settings=None):
    """Prepare ``ob``, give it the height settings and the analytic material, and a Bump-node
    material of the same height (kept aside, as the comparison does); returns the settings."""
    assert bpy.ops.analytic_bump.prepare_mesh() == {"FINISHED"}
    hs = ab.height.HeightSettings(**(settings or PATTERN))
    assert bpy.ops.analytic_bump.add_bump_material() == {"FINISHED"}
    with ab.sync.suspended():
        ab.properties.set_from_height_settings(ob.analytic_bump, hs)
    mat = ab.material.new_material("AB Sphere · Bump node", ab.material.BUMP_NODE)
    ob.analytic_bump.bump_node_material = mat
    assert ab.sync.sync(ob) == ""
    return ab.sync.height_settings(ob)


def bake_normal(ab, ob, method: str, size=BAKE_SIZE):
    """(rgb, covered) of the managed "AB Bump" node's Normal (the analytic group or Blender's
    Bump node) of ``method``'s material, put in slot 0 for the bake."""
    s = ob.analytic_bump
    mat = s.material if method == "ANALYTIC" else s.bump_node_material
    mats = ob.data.materials
    kept = mats[0]
    mats[0] = mat
    try:
        return bake.bake_emission(ob, mat.node_tree.nodes["AB Bump"].outputs["Normal"], size)
    finally:
        mats[0] = kept


def reference(ab, hs, u, v):
    """The true sphere's first-order bump normal at (u, v), float64."""
    fr = ab.mesh_frames.uv_sphere_frame(u, v)
    _, gu, gv = ab.height.evaluate(hs, np.stack([u, v], -1))
    return ab.bump.first_order_normal(fr["dp_du"], fr["dp_dv"], fr["normal"], gu, gv), fr["normal"]


def angles(ab, ob, hs, method: str, size=BAKE_SIZE):
    """Degrees between the baked normal and the reference at the band's covered texels; also
    the reference's tilt from the sphere's normal there."""
    rgb, covered = bake_normal(ab, ob, method, size)
    u, v = bake.texel_uv(size)
    inside = covered & (v >= BAND[0]) & (v <= BAND[1])
    got = rgb[inside]
    if not np.isfinite(got).all():
        raise AssertionError(f"{method}: non-finite normals baked")
    ref, normal = reference(ab, hs, u[inside], v[inside])
    got = got / np.linalg.norm(got, axis=-1, keepdims=True)
    return ab.bump.angle_deg(got, ref), ab.bump.angle_deg(ref, normal)


def stats(a) -> dict:
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)), "max": float(a.max()),
            "texels": int(a.size)}
