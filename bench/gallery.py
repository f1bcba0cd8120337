"""Render every library pattern on the teapot with the analytic bump (the README's pictures).

    python bench/gallery.py --out docs/images [--size 320x240] [--samples 16]
    blender -b --python-exit-code 1 -P bench/gallery.py -- --out docs/images
"""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(os.path.dirname(HERE), "scripts")]  # bench/, and scripts/ for _bootstrap

import _bootstrap  # noqa: E402

# Per pattern: settings that show it well on the teapot (amplitude in object units).
SHOWCASE = {
    "WAVES": {"amplitude": 0.02},
    "DIMPLES": {"amplitude": 0.03},
    "SCALES": {"amplitude": 0.015},
    "TILES": {"amplitude": 0.02},
    "SCRATCHES": {"amplitude": -0.01},
    "ROUGH": {"amplitude": 0.02},
}


def size(text):
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise _bootstrap.argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise _bootstrap.argparse.ArgumentTypeError(f"{text} is outside 16..4096")
    return w, h


def picture_scene(addon, size, samples: int):
    """An empty scene for one of the documentation pictures: ``size`` (width, height) pixels,
    Cycles on the CPU at ``samples``, the Standard view transform."""
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    addon.studio.stage.set_output(scene, *size)
    addon.studio.engines.use_cycles_cpu(scene, samples=samples)
    addon.studio.engines.use_standard_view(scene)
    return scene


def photograph(addon, scene, objects, path: str, **camera) -> None:
    """A camera framing ``objects`` (``camera``: ``studio.stage.add_camera``'s angles), the
    studio's lights, and one still written to ``path``."""
    stage = addon.studio.stage
    stage.add_camera(scene, objects, **camera)
    stage.add_lights(scene)
    stage.render_still(scene, path)
    print(f"wrote {path}")


def main(argv=None) -> int:
    p = _bootstrap.ArgumentParser(prog="gallery.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--size", type=size, default=(320, 240))
    p.add_argument("--samples", type=_bootstrap.int_in(1, 4096), default=16)
    p.add_argument("--resolution", type=_bootstrap.int_in(1, 256), default=48)
    args = p.parse_args(_bootstrap.script_args() if argv is None else argv)
    out = _bootstrap.output_dir(args.out)
    addon = _bootstrap.enable_addon()
    import bpy

    for pattern, settings in SHOWCASE.items():
        scene = picture_scene(addon, args.size, args.samples)
        bpy.ops.mesh.primitive_bezier_teapot_add(resolution=args.resolution)
        ob = bpy.context.active_object
        bpy.ops.analytic_bump.add_bump_material(pattern=pattern, **settings)
        photograph(addon, scene, [ob], os.path.join(out, f"pattern_{pattern.lower()}.png"))
    return 0


if __name__ == "__main__":
    _bootstrap.run(main)
