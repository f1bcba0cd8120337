"""The UV sphere table: a prepared Blender UV sphere's bump normal -- the analytic bump's and
Blender's Bump node's on the same height -- against the first-order bump of the TRUE sphere
(float64, closed form), per resolution, away from the poles (tests/blender/sphere.py).

    python bench/sphere_table.py                  # with the bpy module
    blender -b --factory-startup --python-exit-code 1 -P bench/sphere_table.py -- --segments 32 64 128

Prints a Markdown table: segments x {analytic median / p99, Bump node median / p99} in degrees.
"""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(os.path.dirname(HERE), "scripts")]  # bench/, and scripts/ for _bootstrap

import _bootstrap  # noqa: E402


def parser():
    p = _bootstrap.ArgumentParser(prog="sphere_table.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--segments", type=_bootstrap.int_in(8, 512), nargs="+", default=[32, 64, 128],
                   help="UV sphere segments (rings: half as many); default 32 64 128")
    return p


def main(argv=None) -> int:
    import importlib
    import types

    args = parser().parse_args(_bootstrap.script_args() if argv is None else argv)
    addon = _bootstrap.enable_addon()
    import bpy

    sys.path.insert(0, _bootstrap.REPO)
    from tests.blender import sphere  # the test's measurement (one harness, not a copy)

    ab = types.SimpleNamespace(**{alias: importlib.import_module(f"{addon.__name__}.{dotted}") for alias, dotted in (
        ("height", "core.height"), ("bump", "core.bump"), ("mesh_frames", "core.mesh_frames"),
        ("material", "bump.material"), ("sync", "bump.sync"), ("properties", "bump.properties"))})
    rows = []
    for segments in args.segments:
        bpy.ops.wm.read_homefile(use_empty=True)
        bpy.context.scene.render.engine = "CYCLES"
        ob = sphere.add_sphere(segments)
        hs = sphere.shade(ab, ob)
        analytic, tilt = sphere.angles(ab, ob, hs, "ANALYTIC")
        node, _ = sphere.angles(ab, ob, hs, "BUMP_NODE")
        rows.append((segments, sphere.stats(analytic), sphere.stats(node), sphere.stats(tilt)))
    t = rows[0][3]
    print(f"\nBlender {bpy.app.version_string}, Cycles bake {sphere.BAKE_SIZE[0]} x {sphere.BAKE_SIZE[1]} texels; "
          f"v in [{sphere.BAND[0]}, {sphere.BAND[1]}] ({t['texels']:,} texels); Waves 8 x 4 crossed, amplitude "
          f"{sphere.PATTERN['amplitude']}: the true normal tilted by {t['median']:.1f}° (median), {t['max']:.1f}° (max)\n")
    print("| segments | analytic median | analytic p99 | Bump node median | Bump node p99 |")
    print("|---|---|---|---|---|")
    for segments, a, b, _ in rows:
        print(f"| {segments} × {segments // 2} | {a['median']:.3f}° | {a['p99']:.3f}° | {b['median']:.3f}° | {b['p99']:.3f}° |")
    return 0


if __name__ == "__main__":
    _bootstrap.run(main)
