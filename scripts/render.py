"""Render the Bezier teapot with Cycles on the CPU.

    blender -b --python-exit-code 1 -P scripts/render.py -- --out teapot.png
    python scripts/render.py --out teapot.png          # with the bpy module

Options: --resolution (segments per patch edge), --size (teapot scale), --samples,
--width/--height (image pixels).  Bad arguments: a one-line error and exit status 2.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import _bootstrap  # noqa: E402  (sibling module; works under blender -P and python)


def parser():
    p = _bootstrap.ArgumentParser(prog="render.py", description="Render the Bezier teapot (Cycles, CPU).")
    p.add_argument("--out", required=True, help="output PNG file")
    p.add_argument("--resolution", type=_bootstrap.int_in(1, 512), default=16,
                   help="segments per patch edge (1-512, default 16)")
    p.add_argument("--size", type=_bootstrap.positive_float, default=1.0, help="teapot scale (default 1)")
    p.add_argument("--samples", type=_bootstrap.int_in(1, 4096), default=32, help="Cycles samples (default 32)")
    p.add_argument("--width", type=_bootstrap.int_in(16, 8192), default=640, help="image width in pixels")
    p.add_argument("--height", type=_bootstrap.int_in(16, 8192), default=480, help="image height in pixels")
    return p


def main(argv=None) -> int:
    args = parser().parse_args(_bootstrap.script_args() if argv is None else argv)
    out = _bootstrap.output_file(args.out, ".png")
    addon = _bootstrap.enable_addon()
    import bpy

    from_studio = addon.studio
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    from_studio.stage.set_output(scene, args.width, args.height)
    from_studio.engines.use_cycles_cpu(scene, samples=args.samples)
    from_studio.engines.use_standard_view(scene)
    result = bpy.ops.mesh.primitive_bezier_teapot_add(resolution=args.resolution, size=args.size)
    if result != {"FINISHED"}:
        raise _bootstrap.ScriptError("could not add the teapot")
    teapot = bpy.context.active_object
    material = bpy.data.materials.new("AB Porcelain")
    if bpy.app.version < (5, 0, 0):
        material.use_nodes = True
    bsdf = next(n for n in material.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (0.8, 0.78, 0.72, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.35
    teapot.data.materials.append(material)
    from_studio.stage.add_camera(scene, [teapot])
    from_studio.stage.add_lights(scene)
    from_studio.stage.render_still(scene, out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    _bootstrap.run(main)
