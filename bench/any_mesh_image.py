"""Suzanne with the analytic bump beside Blender's Bump node on the same height (docs/any_mesh.md's
picture): Add › Monkey, Prepare Mesh, Add Bump Material -- the steps a user takes.

    python bench/any_mesh_image.py --out docs/images/suzanne.png [--size 480x240] [--samples 16]
    blender -b --factory-startup --python-exit-code 1 -P bench/any_mesh_image.py -- --out suzanne.png
"""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(os.path.dirname(HERE), "scripts")]  # bench/, and scripts/ for _bootstrap

import _bootstrap  # noqa: E402
from gallery import photograph, picture_scene, size  # noqa: E402  (the pictures' scripts share these)

SETTINGS = {"pattern": "SCALES", "amplitude": 0.006, "matrix": (6.0, 0.0, 0.0, 6.0)}


def main(argv=None) -> int:
    p = _bootstrap.ArgumentParser(prog="any_mesh_image.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="the PNG to write")
    p.add_argument("--size", type=size, default=(480, 240))
    p.add_argument("--samples", type=_bootstrap.int_in(1, 4096), default=16)
    args = p.parse_args(_bootstrap.script_args() if argv is None else argv)
    out = _bootstrap.output_file(args.out, ".png")
    addon = _bootstrap.enable_addon()
    import bpy

    studio = addon.studio
    material = addon.bump.material
    scene = picture_scene(addon, args.size, args.samples)
    bpy.ops.mesh.primitive_monkey_add(rotation=(0.0, 0.0, 0.0))
    ob = bpy.context.active_object
    ob.data.polygons.foreach_set("use_smooth", [True] * len(ob.data.polygons))
    if bpy.ops.analytic_bump.prepare_mesh() != {"FINISHED"}:
        raise _bootstrap.ScriptError("Prepare Mesh failed")
    if bpy.ops.analytic_bump.add_bump_material(**SETTINGS) != {"FINISHED"}:
        raise _bootstrap.ScriptError("Add Bump Material failed")
    # the same mesh beside it, shaded by Blender's Bump node on the same height
    node = bpy.data.objects.new("Suzanne · Bump node", ob.data.copy())
    scene.collection.objects.link(node)
    node.location.x = 2.3
    mat = material.new_material("Suzanne · Bump node", material.BUMP_NODE)
    ob.analytic_bump.bump_node_material = mat
    node.data.materials[0] = mat
    if addon.bump.sync.sync(ob):
        raise _bootstrap.ScriptError(ob.analytic_bump.error)
    for o in (ob, node):
        studio.engines.disable_terminator_corrections(o, o.data.materials[0])
    studio.stage.refresh(scene)  # the copy's new place, for the camera's bounds
    photograph(addon, scene, [ob, node], out, azimuth_deg=-10.0, elevation_deg=10.0)  # left: analytic, right: Bump node
    return 0


if __name__ == "__main__":
    _bootstrap.run(main)
