"""Render the quick start's result: the teapot with Add Bump Material and its Add Displaced Twin,
every default, side by side (the README's picture of what the first minutes give).

    python bench/quickstart_shot.py --out docs/images/quickstart.png [--size 480x240] [--samples 16]
    blender -b --python-exit-code 1 -P bench/quickstart_shot.py -- --out docs/images/quickstart.png

Headless Blender draws no user interface, so the sidebar itself cannot be pictured from a
script; this renders what its three buttons make instead, so the picture stays true to the
defaults.
"""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(os.path.dirname(HERE), "scripts")]  # bench/, and scripts/ for _bootstrap

import _bootstrap  # noqa: E402
from gallery import photograph, picture_scene, size  # noqa: E402


def main(argv=None) -> int:
    p = _bootstrap.ArgumentParser(prog="quickstart_shot.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="output PNG")
    p.add_argument("--size", type=size, default=(480, 240), help="WIDTHxHEIGHT (default 480x240)")
    p.add_argument("--samples", type=_bootstrap.int_in(1, 4096), default=16)
    args = p.parse_args(_bootstrap.script_args() if argv is None else argv)
    out = _bootstrap.output_file(args.out, ".png")
    addon = _bootstrap.enable_addon()
    import bpy

    scene = picture_scene(addon, args.size, args.samples)
    # the quick start, every default: Add › Mesh › Bézier Teapot, Add Bump Material, Add Displaced Twin
    for op in (bpy.ops.mesh.primitive_bezier_teapot_add, bpy.ops.analytic_bump.add_bump_material,
               bpy.ops.analytic_bump.add_displaced_twin):
        if op() != {"FINISHED"}:
            raise _bootstrap.ScriptError(f"{op.idname_py()} did not finish")
    shown = [o for o in scene.objects if o.type == "MESH"]
    photograph(addon, scene, shown, out, azimuth_deg=0.0, elevation_deg=18.0)
    return 0


if __name__ == "__main__":
    _bootstrap.run(main)
