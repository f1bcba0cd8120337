"""Render Newell's tea set -- teapot, teacup, teaspoon -- side by side with the analytic bump
(docs/tea_set.md's picture), each added with Add › Mesh › Bézier Patches.

    python bench/tea_set.py --out docs/images [--size 480x200] [--samples 16]
    blender -b --python-exit-code 1 -P bench/tea_set.py -- --out docs/images
"""

import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(os.path.dirname(HERE), "scripts")]  # bench/, and scripts/ for _bootstrap

import _bootstrap  # noqa: E402
from gallery import photograph, picture_scene, size  # noqa: E402

# Per model: where it stands (object location, rotation in degrees, object scale) and its pattern.
# The data's coordinates are kept in the meshes (a cup's rim is 0.45 across, the spoon 1.2 long);
# the objects are placed with their transforms only.
LAYOUT = (
    ("TEAPOT", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0, {"pattern": "SCALES", "amplitude": 0.015}),
    ("TEACUP", (3.6, 0.0, 0.0), (0.0, 0.0, -60.0), 1.6, {"pattern": "TILES", "amplitude": 0.01}),
    # bowl down in the cup, the handle leaning out over the rim
    ("TEASPOON", (3.75, 0.0, 0.45), (0.0, 160.0, 0.0), 1.5, {"pattern": "WAVES", "amplitude": 0.004}),
)


def main(argv=None) -> int:
    p = _bootstrap.ArgumentParser(prog="tea_set.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="output folder (writes tea_set.png)")
    p.add_argument("--size", type=size, default=(480, 200))
    p.add_argument("--samples", type=_bootstrap.int_in(1, 4096), default=16)
    p.add_argument("--resolution", type=_bootstrap.int_in(1, 256), default=24)
    args = p.parse_args(_bootstrap.script_args() if argv is None else argv)
    out = _bootstrap.output_dir(args.out)
    addon = _bootstrap.enable_addon()
    import bpy

    scene = picture_scene(addon, args.size, args.samples)
    objects = []
    for model, location, rotation, scale, settings in LAYOUT:
        bpy.ops.mesh.primitive_bezier_patches_add(model=model, resolution=args.resolution)
        ob = bpy.context.active_object
        ob.location = location
        ob.rotation_euler = tuple(math.radians(a) for a in rotation)
        ob.scale = (scale,) * 3
        bpy.ops.analytic_bump.add_bump_material(**settings)
        objects.append(ob)
    bpy.context.view_layer.update()
    photograph(addon, scene, objects, os.path.join(out, "tea_set.png"), azimuth_deg=-10.0, elevation_deg=20.0)
    return 0


if __name__ == "__main__":
    _bootstrap.run(main)
