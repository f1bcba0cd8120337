"""The adaptive twin against uniform twins, measured (not a test).

    python scripts/adaptive.py [--width 1920 --height 1080] [--pixel-size 1] [--picture PATH]
    blender -b --factory-startup --python-exit-code 1 -P scripts/adaptive.py -- [options]

The scene is the default comparison's (its camera, its placement of the adaptive twin) at the
given frame size, with the issue's pattern: Waves with one wave along each of x and y, L = 6 I
(six waves per patch edge each way), amplitude 0.02, a unit teapot.  It prints
* the plan: triangles, segments per patch edge (min / median / max over cells), planner time
  (first call, with the pattern's statistics, and again, median of 5);
* the screen error of the adaptive twin and of uniform twins (core.twin_error: samples inside
  every triangle against the exact p + h n, projected; visible front-facing samples only),
  median / p99 / max in pixels, and the smallest uniform twin whose p99 is no worse, with the
  ratio of triangles;
* the Blender build time of the adaptive mesh and of the uniform mesh with the nearest
  triangle count (interleaved, median of --repeat);
and with --picture writes a false-colour render of the twin's per-cell rates.
"""

import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import _bootstrap  # noqa: E402  (sibling module; works under blender -P and python)

UNIFORM = (16, 24, 32, 40, 44, 48, 52, 56, 60, 64, 72, 80, 96, 128, 192, 256)


def parser():
    p = _bootstrap.ArgumentParser(prog="adaptive.py", description="Measure the adaptive twin against uniform twins.")
    p.add_argument("--width", type=_bootstrap.int_in(64, 8192), default=1920)
    p.add_argument("--height", type=_bootstrap.int_in(64, 8192), default=1080)
    p.add_argument("--pixel-size", type=_bootstrap.positive_float, default=1.0, help="the plan's tolerance (px)")
    p.add_argument("--samples", type=_bootstrap.int_in(1000, 10 ** 7), default=200_000,
                   help="triangles sampled per twin for the screen error (random subset)")
    p.add_argument("--repeat", type=_bootstrap.int_in(1, 50), default=3, help="timed builds of each mesh")
    p.add_argument("--picture", default=None, help="write a false-colour PNG of the per-cell rates here")
    p.add_argument("--picture-only", action="store_true", help="only the plan and the picture (no measurements)")
    return p


def comparison_scene(addon, settings, width, height):
    """The comparison's scene with the adaptive twin beside its default methods, framed at
    width x height; returns (scene, the adaptive twin)."""
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    addon.studio.stage.set_output(scene, width, height)
    cs = addon.compare.scene
    objects = cs.build(scene, settings, methods=cs.ALL_METHODS)
    cs.frame(scene, objects)
    cs.plan_adaptive(scene, objects)
    return scene, objects["twin_adaptive"]


def errors(addon, settings, cam, plan, matrix, samples):
    import importlib

    import numpy as np

    twin_error = importlib.import_module(addon.__name__ + ".core.twin_error")
    e = twin_error.screen_errors(settings, cam, plan.topology(), plan.patches, matrix,
                                             max_triangles=samples)
    return {"median": float(np.median(e)), "p99": float(np.percentile(e, 99)), "max": float(e.max()), "n": len(e)}


def timed(fn, repeat):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main(argv=None) -> int:
    args = parser().parse_args(_bootstrap.script_args() if argv is None else argv)
    picture_path = _bootstrap.output_file(args.picture, ".png") if args.picture else None
    addon = _bootstrap.enable_addon()
    import bpy
    import numpy as np

    core = addon.core
    settings = core.height.HeightSettings(pattern="WAVES", amplitude=0.02, matrix=(6.0, 0.0, 0.0, 6.0),
                                          params={"waves_x": 1.0, "waves_y": 1.0})
    scene, twin = comparison_scene(addon, settings, args.width, args.height)
    cam = addon.bump.twin_plan.planner_camera(scene)
    matrix = np.array(twin.matrix_world)
    planner = core.planner
    planner._pattern_bounds.cache_clear()
    planner._cell_samples.cache_clear()
    t0 = time.perf_counter()
    plan = planner.plan(settings, cam, matrix, tolerance_px=args.pixel_size)
    first = time.perf_counter() - t0
    again = statistics.median(timed(lambda: planner.plan(settings, cam, matrix, tolerance_px=args.pixel_size), 5))
    s = plan.summary()
    print(f"scene: default comparison camera, {args.width}x{args.height}, Waves (1, 1), L = 6 I, amplitude 0.02, "
          f"unit teapot; Blender {bpy.app.version_string}")
    print(f"plan for {args.pixel_size:g} px: {s['triangles']:,} triangles, {s['cells']} cells "
          f"({s['visible_cells']} in view), segments per patch edge min {s['min']} / median {s['median']:g} / "
          f"max {s['max']}, {s['saturated_cells']} cells at the cap")
    print(f"planner: {first * 1000:.1f} ms first call (pattern statistics included), {again * 1000:.1f} ms again")
    if args.picture_only:
        if picture_path:
            picture(addon, scene, twin, plan, picture_path)
            print(f"wrote {picture_path}")
        return 0
    print()
    print("| twin | triangles | median px | p99 px | max px | samples |")
    print("|---|---|---|---|---|---|")
    adaptive = errors(addon, settings, cam, plan, matrix, args.samples)
    print(f"| adaptive {args.pixel_size:g} px | {plan.triangles:,} | {adaptive['median']:.3f} | {adaptive['p99']:.3f} | "
          f"{adaptive['max']:.3f} | {adaptive['n']:,} |")
    match = None
    for n in UNIFORM:
        u = planner.uniform(n)
        r = errors(addon, settings, cam, u, matrix, args.samples)
        print(f"| uniform {n} | {u.triangles:,} | {r['median']:.3f} | {r['p99']:.3f} | {r['max']:.3f} | {r['n']:,} |")
        if match is None and r["p99"] <= adaptive["p99"]:
            match = (n, u.triangles, r)
    print()
    if match is None:
        print(f"no uniform twin up to {UNIFORM[-1]} reaches the adaptive twin's p99 of {adaptive['p99']:.3f} px")
    else:
        n, tris, r = match
        print(f"smallest uniform twin with p99 <= {adaptive['p99']:.3f} px: {n} segments, {tris:,} triangles: "
              f"{tris / plan.triangles:.2f}x the adaptive twin's {plan.triangles:,}")

    # Build time at equal triangles, interleaved.
    build, adaptive_mesh = addon.mesh.build, addon.mesh.adaptive
    n_eq = min(range(2, 513), key=lambda n: abs(planner.uniform(n).triangles - plan.triangles))
    ta, tu = [], []

    def build_adaptive():
        bpy.data.meshes.remove(adaptive_mesh.adaptive_mesh(plan, build.part_names(), 1.0, name="AB bench"))

    def build_uniform():
        bpy.data.meshes.remove(build.teapot_mesh(n_eq, name="AB bench"))

    build_adaptive(), build_uniform()  # warm-up
    for _ in range(args.repeat):
        ta += timed(build_adaptive, 1)
        tu += timed(build_uniform, 1)
    ma, mu = statistics.median(ta), statistics.median(tu)
    print(f"build (Blender mesh, median of {args.repeat}, interleaved): adaptive {ma * 1000:.0f} ms for "
          f"{plan.triangles:,} triangles; uniform {n_eq} {mu * 1000:.0f} ms for {planner.uniform(n_eq).triangles:,}: "
          f"ratio {ma / mu:.2f}")
    if picture_path:
        picture(addon, scene, twin, plan, picture_path)
        print(f"wrote {picture_path}")
    return 0


def picture(addon, scene, twin, plan, path):
    """The twin's cells coloured by rate (segments per patch edge, log scale blue to red), with
    the triangles' edges drawn dark, cropped to the twin in the comparison camera's view."""
    import bpy
    import numpy as np
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    mesh = twin.data
    topo = plan.topology()
    # per face: the rate of its cell (faces are written cell by cell's patch: recompute from uv)
    S = plan.split
    corner_uv = topo.vertex_uv[topo.corner_verts]
    starts = topo.loop_starts
    sizes = np.diff(np.append(starts, len(topo.corner_verts)))
    centre = np.add.reduceat(corner_uv, starts, axis=0) / sizes[:, None]
    i = np.minimum((centre[:, 0] * S).astype(int), S - 1)
    j = np.minimum((centre[:, 1] * S).astype(int), S - 1)
    cell = (topo.face_patch.astype(int) * S + j) * S + i
    rate = plan.rates[cell].max(axis=1) * S
    seen = plan.rates[plan.visible].max(axis=1) * S if plan.visible.any() else rate
    lo, hi = float(seen.min()), float(max(seen.max(), seen.min() + 1))
    value = np.clip((np.log2(rate) - np.log2(lo)) / np.log2(hi / lo), 0.0, 1.0)  # blue lo .. red hi
    print(f"picture: blue {lo:g} to red {hi:g} segments per patch edge (log scale)")
    attr = mesh.attributes.get("ab_rate") or mesh.attributes.new("ab_rate", "FLOAT", "FACE")
    attr.data.foreach_set("value", value.astype(np.float32))
    mat = bpy.data.materials.new("AB Rates")
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    read = tree.nodes.new("ShaderNodeAttribute")
    read.attribute_name = "ab_rate"
    ramp = tree.nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].color = (0.05, 0.15, 0.9, 1.0)
    ramp.color_ramp.elements[1].color = (0.95, 0.1, 0.05, 1.0)
    mid = ramp.color_ramp.elements.new(0.5)
    mid.color = (0.95, 0.9, 0.2, 1.0)
    wire = tree.nodes.new("ShaderNodeWireframe")
    wire.use_pixel_size = True
    wire.inputs["Size"].default_value = 0.5
    faint = tree.nodes.new("ShaderNodeMath")
    faint.operation = "MULTIPLY"
    faint.inputs[1].default_value = 0.45
    mix = tree.nodes.new("ShaderNodeMixRGB")
    mix.inputs["Color2"].default_value = (0.02, 0.02, 0.02, 1.0)
    emit = tree.nodes.new("ShaderNodeEmission")
    tree.links.new(read.outputs["Fac"], ramp.inputs["Fac"])
    tree.links.new(ramp.outputs["Color"], mix.inputs["Color1"])
    tree.links.new(wire.outputs["Fac"], faint.inputs[0])
    tree.links.new(faint.outputs["Value"], mix.inputs["Fac"])
    tree.links.new(mix.outputs["Color"], emit.inputs["Color"])
    tree.links.new(emit.outputs["Emission"], out.inputs["Surface"])
    mesh.materials[0] = mat
    for ob in scene.objects:
        if ob.type in {"MESH", "FONT"} and ob != twin:
            ob.hide_render = True
    lo, hi = addon.studio.stage.world_bounds([twin])
    pts = [world_to_camera_view(scene, scene.camera, Vector((x, y, z)))
           for x in (lo.x, hi.x) for y in (lo.y, hi.y) for z in (lo.z, hi.z)]
    r = scene.render
    r.use_border, r.use_crop_to_border = True, True
    r.border_min_x = max(0.0, min(p.x for p in pts) - 0.01)
    r.border_max_x = min(1.0, max(p.x for p in pts) + 0.01)
    r.border_min_y = max(0.0, min(p.y for p in pts) - 0.01)
    r.border_max_y = min(1.0, max(p.y for p in pts) + 0.01)
    scene.cycles.samples = 16
    r.resolution_percentage = 150  # a closer look than the plan's frame (the rates stay those planned)
    addon.studio.stage.render_still(scene, path)


if __name__ == "__main__":
    _bootstrap.run(main)
