"""The adaptive twin against uniform twins, measured (not a test).

    python scripts/adaptive.py [--width 1920 --height 1080] [--pixel-size 1] [--scene comparison|closeup|distant]
                               [--measured-cells] [--picture PATH]
    blender -b --factory-startup --python-exit-code 1 -P scripts/adaptive.py -- [options]

The scene is the default comparison's (its camera, its placement of the adaptive twin; with
--scene closeup a camera close to the spout instead) at the given frame size, with a smooth
symmetric pattern: Waves with one wave across x and y, L = 6 I (six waves per patch edge), amplitude 0.02,
a unit teapot.  It prints
* the product's plan (``plan(measure=True)``): triangles, segments per patch edge (min / median /
  max over cells), planner time (first call, with the pattern's statistics, and again, median
  of 9) and its verification's (median of 5);
* the screen error of the adaptive twin and of uniform twins (core.twin_error: samples inside
  every triangle against the exact p + h n, projected; visible front-facing samples only),
  median / p99 / max in pixels (the adaptive twin also kept as quads, with how many of them
  Blender would cut against the plan), and the smallest uniform twin whose p99 is no worse, with the
  ratio of triangles (uniform twins are measured with quads, as Blender cuts them: the product's
  uniform twin); then the same for uniform twins cut as the adaptive twin is, along the plan's
  diagonals and as triangles (the uniform twin itself does neither), to tell the cut's share
  from the plan's;
* the Blender build time of the adaptive mesh, of the uniform mesh with the nearest triangle
  count and of the uniform mesh of equal p99 (interleaved, median of --repeat), each as a twin
  shaded MESH builds it (no control-point attributes) and as one shaded ANALYTIC (with them);
  and the first two as a first build (shaded MESH, every cached template forgotten: the session's
  first adaptive twin, or one for a view unlike those planned before, and a uniform resolution not
  built before; a Re-plan after a camera move reuses most templates: 1 to 11 of about 107 new
  for a camera moved 5 cm to 1 m on this scene);
* Blender's own writes of the same arrays (geometry, attributes) apart from the numpy before
  them (evaluation, topology), and what the build would take if the adaptive twin's numpy were
  as fast as the uniform's: the cost of its triangles in Blender alone;
and with --picture writes a false-colour render of the twin's per-cell rates.

With --memory it renders (Cycles, CPU, 1 sample) the adaptive twin shaded analytically and Cycles'
adaptive displacement at the same pixel size, each alone, and prints their peak memory.

With --table it prints docs/adaptive.md's tables instead (TABLE: one per scene and pattern):
per pixel size the product's plan to the tolerance (planned, verified), its measured p99 / max,
the smallest uniform twin whose p99 is within the tolerance and their ratio, the ratio to the
smallest uniform twin whose max is within twice the tolerance too (the calibration's other
half), the triangles Cycles' adaptive subdivision would dice at that dicing rate
(``core.planner.cycles_dice_count``, from its rule, on the 16-segment base mesh the trade
dices), the a-priori plan's triangles, and plan + build + verification against the uniform
twin's build (warm, interleaved, median of --repeat).

With --measured-cells it also asks what per-cell rates could do on this scene if every cell's
error were known instead of bounded: from the measured per-cell maxima of the uniform twins
above, a plan at 4 x 4 and at 8 x 8 cells per patch takes, per cell, the coarsest measured rate
whose error there stays under a threshold (cells with no visible sample get the minimum rate,
more generous than the planner's off-screen rule); each such plan is built and measured like
the others, and the fewest triangles reaching a given p99 is compared with the smallest uniform
twin reaching it.  (Equalising the per-cell maxima is a construction, not an optimum: it shows
where a planner that measured instead of bounding would land, not a proof of the best.)
"""

import collections
import dataclasses
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(os.path.dirname(HERE), "scripts")]  # bench/, and scripts/ for _bootstrap

import _bootstrap  # noqa: E402  (works under blender -P and python)
import cycles_dicing  # noqa: E402
import render_stats  # noqa: E402
import harness  # noqa: E402

REPLAN_MOVE = 0.2  # m along x: on the comparison camera 25 of 32 patches keep their cells' rates (1 m: 13)

UNIFORM = (8, 12, 16, 20, 24, 28, 32, 36, 40, 44, 48, 52, 56, 60, 64, 72, 80, 96, 128, 160, 192, 256)


def parser():
    p = _bootstrap.ArgumentParser(prog="adaptive.py", description="Measure the adaptive twin against uniform twins.")
    p.add_argument("--width", type=_bootstrap.int_in(64, 8192), default=1920)
    p.add_argument("--height", type=_bootstrap.int_in(64, 8192), default=1080)
    p.add_argument("--pixel-size", type=_bootstrap.positive_float, default=1.0, help="the plan's tolerance (px)")
    p.add_argument("--pattern", choices=("WAVES", "DIMPLES", "SCALES", "TILES", "SCRATCHES", "ROUGH"), default="WAVES",
                   help="the height pattern at L = 6 I, amplitude 0.02 (WAVES: one wave across x and y, smooth and symmetric; "
                        "the others with their default parameters)")
    p.add_argument("--scene", choices=tuple(SCENES), default="comparison",
                   help="comparison: the comparison's camera; closeup: a 35 mm camera "
                        "close to the spout, part of the pot out of frame, depth from 2 to 9 units")
    p.add_argument("--samples", type=_bootstrap.int_in(1000, 10 ** 7), default=200_000,
                   help="triangles sampled per twin for the screen error (random subset)")
    p.add_argument("--repeat", type=_bootstrap.int_in(1, 50), default=3, help="timed builds of each mesh")
    p.add_argument("--picture", default=None, help="write a false-colour PNG of the per-cell rates here")
    p.add_argument("--picture-only", action="store_true", help="only the plan and the picture (no measurements)")
    p.add_argument("--table", action="store_true",
                   help="docs/adaptive.md's tables: per scene and pixel size the plan to the tolerance against the "
                        "smallest uniform twin within it, Cycles' diced count and the build times (about 10 min)")
    p.add_argument("--rows", type=int, nargs="+", default=None, help="with --table, only these rows of TABLE (from 0)")
    p.add_argument("--memory", action="store_true",
                   help="Cycles' peak render memory: the adaptive twin shaded analytically against Cycles' adaptive "
                        "displacement at the same pixel size, one object each, --scene's camera, 1 sample")
    p.add_argument("--measured-cells", action="store_true",
                   help="also build and measure per-cell plans from measured per-cell errors (about 3 min more)")
    return p


# Cameras relative to the twin's origin (its base centre): (location, target, lens mm); None:
# the comparison's own camera.
SCENES = {"comparison": None, "closeup": ((4.2, -3.6, 3.4), (1.6, 0.0, 1.4), 35.0),
          "distant": ((0.0, -17.0, 6.5), (0.0, 0.0, 1.2), 50.0)}
# docs/adaptive.md's rows: (scene, pattern, amplitude, L's diagonal, pixel sizes).  Waves one wave
# across x and y at L = 6 I; Scales and Rough with their defaults at L = 2 I, at amplitudes where
# their displacement shows (a few pixels; Scales 0.05 there is within 1 px of uniform 8, 0.1 needs
# 160 segments); the last rows are scenes the planner was not tuned on.
TABLE = (("comparison", "WAVES", 0.02, 6.0, (0.5, 1.0, 2.0)), ("closeup", "WAVES", 0.02, 6.0, (1.0,)),
         ("distant", "WAVES", 0.02, 6.0, (1.0,)), ("comparison", "SCALES", 0.05, 2.0, (1.0,)),
         ("comparison", "SCALES", 0.1, 2.0, (1.0,)),
         ("comparison", "ROUGH", 0.05, 2.0, (1.0,)), ("closeup", "SCALES", 0.01, 2.0, (1.0,)),
         ("distant", "ROUGH", 0.02, 2.0, (1.0,)), ("closeup", "DIMPLES", 0.02, 3.0, (1.0,)))
TABLE_SAMPLES = 30_000  # triangles sampled per twin for the table's screen errors (seed 1)


def use_camera(scene, twin, view):
    """Point a new scene camera at the twin as ``SCENES`` says (the comparison's otherwise)."""
    import bpy
    from mathutils import Vector

    if view is None:
        return
    location, target, lens = view
    base = twin.matrix_world.translation
    cam = bpy.data.objects.new("AB close-up", bpy.data.cameras.new("AB close-up"))
    scene.collection.objects.link(cam)
    cam.location = base + Vector(location)
    cam.rotation_euler = (base + Vector(target) - cam.location).to_track_quat("-Z", "Y").to_euler()
    cam.data.lens, cam.data.clip_start = lens, 0.05
    scene.camera = cam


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


MEASURED_SPLITS = (4, 8)
# Thresholds on a cell's measured max error (px) for the measured-cell plans: 18 steps of 14%
# from well under to well over the p99 levels compared (0.3 to 1.4 px).
MEASURED_THRESHOLDS = tuple(0.15 * 10 ** (i / 17) for i in range(18))


def errors(addon, settings, cam, plan, matrix, samples, cells_for=(), quads=False):
    """Screen-error figures of a plan's twin; with ``cells_for`` (splits) also its per-cell
    maxima at each split (key 'cells'); ``quads``: the twin with quads, as Blender cuts them
    (a uniform twin's), not the adaptive twin's triangles."""
    import importlib

    import numpy as np

    twin_error = importlib.import_module(addon.__name__ + ".core.twin_error")
    e, patch, uv = twin_error.screen_errors(settings, cam, plan.topology(quads=quads), plan.patches, matrix,
                                            max_triangles=samples, where=True)
    out = {"median": float(np.median(e)), "p99": float(np.percentile(e, 99)), "max": float(e.max()), "n": len(e)}
    out["cells"] = {split: twin_error.cell_maxima(e, patch, uv, plan.patches, split) for split in cells_for}
    return out


def measured_cell_plans(addon, settings, cam, matrix, samples, uniform_cells, uniform_rows, levels):
    """Per-cell plans from measured per-cell maxima (see the module's docstring): prints one
    table per split and returns {split: [(level, triangles, p99, uniform n, uniform triangles)]}."""
    import numpy as np

    planner = addon.core.planner
    out = {}
    for split in MEASURED_SPLITS:
        sizes = sorted(n for n in uniform_cells if n % split == 0 and n // split >= 2)
        table = np.array([uniform_cells[n][split] for n in sizes])  # (sizes, cells)
        seen = (table > 0).any(axis=0)
        measured = []
        for limit in MEASURED_THRESHOLDS:
            ok = table <= limit
            first = np.where(ok.any(axis=0), ok.argmax(axis=0), len(sizes) - 1)
            rates = np.where(seen, np.array(sizes)[first] // split, 2)
            plan = planner.from_cell_rates(rates, split, settings=settings)
            r = errors(addon, settings, cam, plan, matrix, samples)
            measured.append((plan.triangles, r["p99"], limit))
        rows = []
        print(f"\n{split} x {split} cells per patch, rates from measured per-cell errors:")
        print("| p99 at most (px) | fewest triangles of such a plan (its p99) | smallest uniform: n, triangles | ratio |")
        print("|---|---|---|---|")
        for level in levels:
            fits = [m for m in measured if m[1] <= level]
            uni = next(((n, t) for n, t, p99 in uniform_rows if p99 <= level), None)
            if not fits or uni is None:
                print(f"| {level:.3f} | {'-' if not fits else min(fits)[0]} | {'-' if uni is None else uni} | - |")
                continue
            tris, p99, _ = min(fits)
            rows.append((level, tris, p99, uni[0], uni[1]))
            print(f"| {level:.3f} | {tris:,} ({p99:.3f}) | {uni[0]}, {uni[1]:,} | {uni[1] / tris:.2f}x |")
        out[split] = rows
    return out


def table(addon, args) -> int:
    """docs/adaptive.md's table: see TABLE and the module's docstring."""
    import bpy
    import numpy as np

    import importlib

    core, planner = addon.core, addon.core.planner
    twin_error = importlib.import_module(addon.__name__ + ".core.twin_error")
    build, adaptive_mesh = addon.mesh.build, addon.mesh.adaptive
    base = core.height.HeightSettings(pattern="WAVES", amplitude=0.02, matrix=(6.0, 0.0, 0.0, 6.0),
                                      params={"waves_x": 1.0, "waves_y": 1.0})
    scene, twin = comparison_scene(addon, base, args.width, args.height)
    views = {}
    for name, view in SCENES.items():
        use_camera(scene, twin, view)
        views[name] = addon.bump.twin_plan.planner_camera(scene)
    matrix = np.array(twin.matrix_world)
    print(f"Blender {bpy.app.version_string}, {args.width}x{args.height}, unit teapot; screen errors at "
          f"{TABLE_SAMPLES:,} sampled triangles (seed 1); build times interleaved, median of {args.repeat}")
    for row, (name, pattern, amplitude, scale, taus) in enumerate(TABLE):
        if args.rows is not None and row not in args.rows:
            continue
        print(f"\n**{pattern.title()}, amplitude {amplitude:g}, L = {scale:g} I, {name} camera**\n")
        print("| tau px | adaptive triangles | p99 / max px (plan's own) | smallest uniform with p99 <= tau: n, "
              "triangles (p99 / max) | ratio | the same with max <= 2 tau too | Cycles dices at tau | a-priori plan "
              "| plan + build + verify / uniform build |")
        print("|---|---|---|---|---|---|---|---|---|")
        params = {"waves_x": 1.0, "waves_y": 1.0} if pattern == "WAVES" else {}
        settings = core.height.HeightSettings(pattern=pattern, amplitude=amplitude, matrix=(scale, 0.0, 0.0, scale),
                                              params=params)
        cam = views[name]
        for tau in taus:
            def product_plan():
                return planner.plan(settings, cam, matrix, tolerance_px=tau, measure=True,
                                    verify_triangles=planner.VERIFY_TRIANGLES)

            plan = product_plan()
            e = twin_error.screen_errors(settings, cam, plan.topology(), plan.patches, matrix,
                                         max_triangles=TABLE_SAMPLES, seed=1)
            p99, worst = float(np.percentile(e, 99)), float(e.max())
            smallest = bounded = None  # the smallest uniform twin with p99 <= tau; and with max <= 2 tau too
            for n in UNIFORM:
                u = planner.uniform(n)
                eu = twin_error.screen_errors(settings, cam, u.topology(quads=True), u.patches, matrix,
                                              max_triangles=TABLE_SAMPLES, seed=1)
                if smallest is None and np.percentile(eu, 99) <= tau:
                    smallest = (n, u.triangles, float(np.percentile(eu, 99)), float(eu.max()))
                if np.percentile(eu, 99) <= tau and eu.max() <= 2 * tau:
                    bounded = (n, u.triangles)
                    break
            apriori = planner.plan(settings, cam, matrix, tolerance_px=tau, max_triangles=10 ** 12).triangles  # counted
            cycles = planner.cycles_dice_count(cam, matrix, dicing_rate=tau)
            ratio, timing = "-", "-"
            if smallest is not None:
                ratio = f"{smallest[1] / plan.triangles:.2f}x"

                def adaptive_build():
                    p = product_plan()
                    bpy.data.meshes.remove(adaptive_mesh.adaptive_mesh(p, build.part_names(), 1.0, name="AB bench",
                                                                       control_points=False))

                def uniform_build():
                    bpy.data.meshes.remove(build.teapot_mesh(smallest[0], name="AB bench", control_points=False))

                builds = {"adaptive": adaptive_build, "uniform": uniform_build}
                # the warm-up pass caches the templates of both, as in a session
                runs = harness.round_robin(builds, args.repeat, lambda key, rep: timed(builds[key], 1)[0])[1]
                ta, tu = (statistics.median(runs[k]) for k in ("adaptive", "uniform"))
                timing = f"{ta / tu:.2f} ({ta * 1000:.0f} / {tu * 1000:.0f} ms)"
            m = plan.measured or {}
            own = f"{m.get('p99_px', 0.0):.2f} / {m.get('max_px', 0.0):.2f}"
            uni = ("none up to 256" if smallest is None
                   else f"{smallest[0]}, {smallest[1]:,} ({smallest[2]:.2f} / {smallest[3]:.2f})")
            within = "none up to 256" if bounded is None else f"{bounded[0]}: {bounded[1] / plan.triangles:.2f}x"
            print(f"| {tau:g} | {plan.triangles:,} | {p99:.2f} / {worst:.2f} "
                  f"({own}) | {uni} | {ratio} | {within} | {cycles:,} | {apriori:,} | {timing} |", flush=True)
    return 0


def render_memory(addon, args) -> int:
    """Cycles' peak memory rendering the adaptive twin (shaded ANALYTIC, its control-point
    attributes included) and Cycles' adaptive displacement of the same height at dicing rate
    --pixel-size on the 16-segment base mesh, each alone in a fresh scene at --scene's camera
    (relative to the teapot at the origin), 1 sample on the CPU; the peak is what Cycles stamps
    into the image (``bench/render_stats.py``)."""
    import importlib
    import tempfile

    import bpy

    def mod(dotted):
        return importlib.import_module(f"{addon.__name__}.{dotted}")

    view = SCENES[args.scene] or ((0.0, -11.4, 5.2), (0.0, 0.0, 1.2), 50.0)
    settings = dict(pattern="WAVES", amplitude=0.02, matrix=(6.0, 0.0, 0.0, 6.0), waves_waves_x=1, waves_waves_y=1)
    print(f"Blender {bpy.app.version_string}, {args.width}x{args.height}, {args.scene} camera, Waves (1, 1), "
          f"L = 6 I, amplitude 0.02, {args.pixel_size:g} px, 1 sample, CPU")
    print("| method | triangles | peak MiB | sync s | render s |")
    print("|---|---|---|---|---|")
    for method in ("twin_adaptive", "cycles_adaptive"):
        bpy.ops.wm.read_homefile(use_empty=True)
        scene = bpy.context.scene
        mod("studio.stage").set_output(scene, args.width, args.height)
        mod("studio.engines").use_cycles_cpu(scene, samples=1)
        render_stats.enable(scene)
        if bpy.ops.mesh.primitive_bezier_teapot_add(resolution=16 if method == "cycles_adaptive" else 4) != {"FINISHED"}:
            raise _bootstrap.ScriptError("adding a teapot failed")
        ob = bpy.context.active_object
        if bpy.ops.analytic_bump.add_bump_material(**settings) != {"FINISHED"}:
            raise _bootstrap.ScriptError("add_bump_material failed")
        from mathutils import Vector

        location, target, lens = view
        cam = bpy.data.objects.new("AB memory", bpy.data.cameras.new("AB memory"))
        scene.collection.objects.link(cam)
        cam.location = Vector(location)
        cam.rotation_euler = (Vector(target) - cam.location).to_track_quat("-Z", "Y").to_euler()
        cam.data.lens, cam.data.clip_start = lens, 0.05
        scene.camera = cam
        bpy.context.view_layer.update()
        if method == "twin_adaptive":
            if bpy.ops.analytic_bump.add_displaced_twin(resolution_mode="ADAPTIVE", pixel_size=args.pixel_size,
                                                        spacing=0.0, shading="ANALYTIC") != {"FINISHED"}:
                raise _bootstrap.ScriptError("add_displaced_twin failed")
            ob.hide_render = True
            rendered = mod("bump.twin").find_twin(ob)
            triangles = f"{mod('mesh.adaptive').stored_plan(rendered.data).triangles:,}"
        else:
            try:
                cycles_dicing.displacement_material(addon, ob, f"AB memory · {ob.name}")
            except ValueError as exc:
                raise _bootstrap.ScriptError(str(exc)) from None
            cycles_dicing.use_adaptive_subdivision(scene, ob, args.pixel_size)
            camera = addon.bump.twin_plan.planner_camera(scene)
            triangles = f"{addon.core.planner.cycles_dice_count(camera, dicing_rate=args.pixel_size):,} (its rule)"
        with tempfile.TemporaryDirectory() as folder:
            scene.render.filepath = os.path.join(folder, "memory.png")
            scene.render.image_settings.file_format = "PNG"
            bpy.ops.render.render(write_still=True)
            stats = render_stats.read(scene.render.filepath)
        print(f"| {method} | {triangles} | {stats['peak_mib']} | {stats['sync_s']} | {stats['engine_render_s']} |",
              flush=True)
    return 0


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
    try:
        return _measure(addon, args, picture_path)
    except addon.core.planner.PlanTooLarge as exc:  # a scene past the cap: said, not a traceback
        raise _bootstrap.ScriptError(str(exc)) from None


def _measure(addon, args, picture_path) -> int:
    import importlib

    import bpy
    import numpy as np

    core = addon.core
    if args.table:
        return table(addon, args)
    if args.memory:
        return render_memory(addon, args)
    params = {"waves_x": 1.0, "waves_y": 1.0} if args.pattern == "WAVES" else {}
    settings = core.height.HeightSettings(pattern=args.pattern, amplitude=0.02, matrix=(6.0, 0.0, 0.0, 6.0),
                                          params=params)
    scene, twin = comparison_scene(addon, settings, args.width, args.height)
    if SCENES[args.scene] is not None:
        use_camera(scene, twin, SCENES[args.scene])
        addon.bump.twin_plan.replan(twin, scene)  # the twin itself (its picture) for this camera
    cam = addon.bump.twin_plan.planner_camera(scene)
    matrix = np.array(twin.matrix_world)
    planner = core.planner
    planner.clear_caches()

    def product_plan():  # the product's plan, unverified
        return planner.plan(settings, cam, matrix, tolerance_px=args.pixel_size, measure=True)

    t0 = time.perf_counter()
    plan = product_plan()
    first = time.perf_counter() - t0
    again = statistics.median(timed(product_plan, 9))
    verifying = statistics.median(timed(lambda: planner.verify(plan, settings, cam, matrix,
                                                               triangles=planner.VERIFY_TRIANGLES), 5))
    s = plan.summary()
    where = "default comparison camera" if args.scene == "comparison" else "close-up camera (35 mm, near the spout)"
    what = "Waves (1, 1)" if args.pattern == "WAVES" else args.pattern.title()
    print(f"scene: {where}, {args.width}x{args.height}, {what}, L = 6 I, amplitude 0.02, "
          f"unit teapot; Blender {bpy.app.version_string}")
    print(f"plan for {args.pixel_size:g} px: {s['triangles']:,} triangles, {s['cells']} cells "
          f"({s['visible_cells']} in view), segments per patch edge min {s['min']} / median {s['median']:g} / "
          f"max {s['max']}, {s['saturated_cells']} cells at the cap")
    print(f"planner (measure=True): {first * 1000:.1f} ms first call (pattern statistics included), "
          f"{again * 1000:.1f} ms again (median of 9); verification {verifying * 1000:.1f} ms (median of 5)")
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
    # The same twin kept as quads: Blender would cut the folded ones the other way.
    as_quads = errors(addon, settings, cam, plan, matrix, args.samples, quads=True)
    print(f"| adaptive {args.pixel_size:g} px, kept as quads | {plan.triangles:,} | {as_quads['median']:.3f} | "
          f"{as_quads['p99']:.3f} | {as_quads['max']:.3f} | {as_quads['n']:,} |")
    match = None
    uniform_cells, uniform_rows = {}, []
    for n in UNIFORM:
        u = planner.uniform(n)
        r = errors(addon, settings, cam, u, matrix, args.samples, MEASURED_SPLITS if args.measured_cells else (),
                   quads=True)
        uniform_cells[n], uniform_rows = r["cells"], uniform_rows + [(n, u.triangles, r["p99"])]
        print(f"| uniform {n} | {u.triangles:,} | {r['median']:.3f} | {r['p99']:.3f} | {r['max']:.3f} | {r['n']:,} |")
        if match is None and r["p99"] <= adaptive["p99"]:
            match = (n, u.triangles, r)
    # The same uniform twins cut as the adaptive twin is, along the planner's diagonals and as
    # triangles (the uniform twin itself keeps Blender's default cut, and quads, which Blender
    # re-cuts where they fold): how much of the saving is the cut, how much the plan.
    oriented = None
    for n in UNIFORM:
        u = planner.uniform(n, settings=settings)
        if (u.diagonals == 1).all():
            break  # the pattern prefers the default cut: these rows would repeat the ones above
        r = errors(addon, settings, cam, u, matrix, args.samples)
        print(f"| uniform {n}, cut like the plan's | {u.triangles:,} | {r['median']:.3f} | {r['p99']:.3f} | "
              f"{r['max']:.3f} | {r['n']:,} |")
        if r["p99"] <= adaptive["p99"]:
            oriented = (n, u.triangles)
            break
    print()
    quads = plan.topology(quads=True)
    twin_error = importlib.import_module(addon.__name__ + ".core.twin_error")
    plain = twin_error.triangles(quads)
    ruled = twin_error.triangles(quads, twin_error.displaced_vertices(settings, quads, plan.patches))
    folded = int((plain != ruled).any(axis=1).sum()) // 2  # both halves of a folded quad change
    n_quads = int((np.diff(np.append(quads.loop_starts, len(quads.corner_verts))) == 4).sum())
    print(f"kept as quads, {folded:,} of the adaptive twin's {n_quads:,} quads would be folded, and Blender would "
          f"cut them against the plan")
    if oriented is not None:
        print(f"smallest uniform twin cut like the plan with p99 <= {adaptive['p99']:.3f} px: {oriented[0]} segments, "
              f"{oriented[1]:,} triangles: {oriented[1] / plan.triangles:.2f}x the adaptive twin's")
    if match is None:
        most = planner.uniform(UNIFORM[-1]).triangles
        print(f"no uniform twin up to {UNIFORM[-1]} segments reaches the adaptive twin's p99 of {adaptive['p99']:.3f} px: "
              f"more than {most / plan.triangles:.2f}x the adaptive twin's {plan.triangles:,} triangles")
    else:
        n, tris, r = match
        print(f"smallest uniform twin with p99 <= {adaptive['p99']:.3f} px: {n} segments, {tris:,} triangles: "
              f"{tris / plan.triangles:.2f}x the adaptive twin's {plan.triangles:,}")
    if args.measured_cells:
        measured_cell_plans(addon, settings, cam, matrix, args.samples, uniform_cells, uniform_rows,
                            (adaptive["p99"], 0.5, 0.75, 1.0, 1.4))

    # Build time at equal triangles, and against the uniform twin of equal p99, interleaved: as
    # the operator's default twin (shaded with its mesh normals: no control-point attributes) and
    # as an analytic twin (with them).
    build, adaptive_mesh = addon.mesh.build, addon.mesh.adaptive
    n_eq = min(range(2, 513), key=lambda n: abs(planner.uniform(n).triangles - plan.triangles))
    kinds = (("mesh", False), ("analytic", True))
    times = {(kind, twin): [] for kind, _ in kinds for twin in ("adaptive", "uniform", "equal")}
    stages = collections.defaultdict(list)  # (kind, twin): per build, seconds per stage

    def build_adaptive(kind, cps):
        stages[kind, "adaptive"].append({})
        bpy.data.meshes.remove(adaptive_mesh.adaptive_mesh(plan, build.part_names(), 1.0, name="AB bench",
                                                           timings=stages[kind, "adaptive"][-1], control_points=cps))

    def build_uniform(kind, cps):
        stages[kind, "uniform"].append({})
        bpy.data.meshes.remove(build.teapot_mesh(n_eq, name="AB bench", timings=stages[kind, "uniform"][-1],
                                                 control_points=cps))

    def build_equal_error(kind, cps):
        bpy.data.meshes.remove(build.teapot_mesh(match[0], name="AB bench", control_points=cps))

    def first_build(builder):  # as the session's first build: no cached templates
        core.adaptive_topology.clear_caches()
        core.mesh_topology.patch_template.cache_clear()
        builder("first", False)

    # A Re-plan after the camera moved REPLAN_MOVE along x: the new plan's mesh built after the
    # old one's (whose patches are kept: only those whose cells' rates changed are meshed again).
    moved_to = np.array(cam.world_to_camera, dtype=np.float64) @ _translation(-REPLAN_MOVE, 0.0, 0.0)
    moved = planner.plan(settings, dataclasses.replace(cam, world_to_camera=moved_to), matrix,
                         tolerance_px=args.pixel_size)
    def per_patch(p):  # what a patch's mesh is made from, patch by patch
        diagonals = np.ones(len(p.rates)) if p.diagonals is None else p.diagonals
        return [np.concatenate([x.ravel() for x in parts]) for parts in
                zip(*(np.split(x, len(p.patches)) for x in (p.rates, p.edge_rates, diagonals)))]

    remeshed = sum(not np.array_equal(a, b) for a, b in zip(per_patch(plan), per_patch(moved)))

    def replan_build():
        core.adaptive_topology._pieces.clear()
        build_adaptive("replan", False)  # the old plan's patches kept, as a twin built for it keeps them
        start = time.perf_counter()
        bpy.data.meshes.remove(adaptive_mesh.adaptive_mesh(moved, build.part_names(), 1.0, name="AB bench",
                                                           control_points=False))
        return time.perf_counter() - start

    builders = {"adaptive": build_adaptive, "uniform": build_uniform, "equal": build_equal_error}
    cases = [("first", "adaptive"), ("first", "uniform"), ("replan", "adaptive")]
    cases += [(kind, twin) for kind, _ in kinds for twin in ("adaptive", "uniform", "equal")
              if match is not None or twin != "equal"]

    def measure(case, rep):
        kind, twin = case
        if kind == "first":
            return timed(lambda: first_build(builders[twin]), 1)[0]
        if kind == "replan":
            seconds = replan_build()
            build_adaptive("first", False), build_uniform("first", False)  # the caches warm again
            return seconds
        return timed(lambda: builders[twin](kind, dict(kinds)[kind]), 1)[0]

    timed_runs = harness.round_robin(cases, args.repeat, measure)[1]
    first_builds = {twin: timed_runs["first", twin] for twin in ("adaptive", "uniform")}
    replans = timed_runs["replan", "adaptive"]
    times.update({case: runs for case, runs in timed_runs.items() if case[0] in dict(kinds)})
    print(f"build (Blender mesh, median of {args.repeat}, interleaved; adaptive {plan.triangles:,} triangles, "
          f"uniform {n_eq} {planner.uniform(n_eq).triangles:,}):")
    for kind, cps in kinds:
        ma, mu = statistics.median(times[kind, "adaptive"]), statistics.median(times[kind, "uniform"])
        what = "shaded ANALYTIC (with the 16 control points)" if cps else "shaded MESH (the default)"
        line = f"  {what}: adaptive {ma * 1000:.0f} ms, uniform {n_eq} {mu * 1000:.0f} ms: ratio {ma / mu:.2f}"
        if match is not None:
            me = statistics.median(times[kind, "equal"])
            line += (f"; at equal p99, uniform {match[0]} (its {match[1]:,} triangles) {me * 1000:.0f} ms: "
                     f"the adaptive twin builds in {ma / me:.2f}x its time")
        print(line)
        for which in ("adaptive", "uniform"):  # not ``twin``: the picture below draws the twin object
            runs = stages[kind, which][1:]
            names = sorted({k for r in runs for k in r})
            print(f"    {which} stages (median ms): " + ", ".join(
                f"{k} {statistics.median(r.get(k, 0.0) for r in runs) * 1000:.1f}" for k in names))
    ma, mu = (statistics.median(first_builds[twin]) for twin in ("adaptive", "uniform"))
    print(f"  first build (shaded MESH, no cached templates: the session's first twin, or an unseen view): "
          f"adaptive {ma * 1000:.0f} ms, uniform {n_eq} {mu * 1000:.0f} ms: ratio {ma / mu:.2f}")
    mr, mu = statistics.median(replans), statistics.median(times["mesh", "uniform"])
    print(f"  Re-plan after the camera moved {REPLAN_MOVE * 100:.0f} cm (shaded MESH, {moved.triangles:,} triangles, "
          f"{remeshed} of {len(plan.patches)} patches meshed again, the others kept from the build before): adaptive "
          f"{mr * 1000:.0f} ms, against the uniform {n_eq}'s {mu * 1000:.0f} ms: ratio {mr / mu:.2f}")
    floor = build_floor(addon, plan, n_eq, args.repeat)
    print(f"  Blender's own writes, the same arrays each time (shaded MESH): geometry {floor['geometry'][0]:.1f} / "
          f"{floor['geometry'][1]:.1f} ms, attributes {floor['attributes'][0]:.1f} / {floor['attributes'][1]:.1f} ms "
          f"(adaptive / uniform); numpy: evaluation {floor['evaluation'][0]:.1f} / {floor['evaluation'][1]:.1f} ms, "
          f"topology arrays {floor['topology'][0]:.1f} / {floor['topology'][1]:.1f} ms")
    fa, fu = (floor["geometry"][i] + floor["attributes"][i] + floor["evaluation"][1] + floor["topology"][1]
              for i in (0, 1))
    print(f"  with the adaptive twin's numpy as fast as the uniform's: {fa:.1f} against {fu:.1f} ms, ratio {fa / fu:.2f} "
          f"(the triangles' own cost in Blender)")
    if picture_path:
        picture(addon, scene, twin, plan, picture_path)
        print(f"wrote {picture_path}")
    return 0


def _translation(x, y, z):
    import numpy as np

    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out


def build_floor(addon, plan, n, repeat) -> dict:
    """Per stage, (adaptive, uniform n) medians in ms, interleaved: Blender's writes of the same
    arrays into a new mesh ('geometry': elements, positions, edges, corners, face offsets;
    'attributes': UV map and named attributes) and the numpy the builders do before them
    ('evaluation', 'topology': warm)."""
    import bpy
    import numpy as np

    build, mesh_topology = addon.mesh.build, addon.core.mesh_topology
    ids = np.asarray(plan.patches)
    collapsed = build._collapsed(ids)
    topo = {"adaptive": plan.topology(), "uniform": mesh_topology.build(n, collapsed)}
    stages = {
        "evaluation": {"adaptive": lambda: build.point_arrays(ids[topo["adaptive"].vertex_patch],
                                                              topo["adaptive"].vertex_uv, 1.0,
                                                              grids=topo["adaptive"].inner_grids(ids)),
                       "uniform": lambda: build.vertex_arrays(n, ids, 1.0)},
        "topology": {"adaptive": plan.topology, "uniform": lambda: mesh_topology.build(n, collapsed)},
    }
    arrays = {twin: stages["evaluation"][twin]() for twin in topo}
    out = collections.defaultdict(lambda: ([], []))
    for _ in range(max(3, repeat)):
        for i, twin in enumerate(("adaptive", "uniform")):
            mesh = bpy.data.meshes.new("AB bench")
            t0 = time.perf_counter()
            build._set_geometry(mesh, topo[twin], arrays[twin]["position"])
            t1 = time.perf_counter()
            build._set_attributes(mesh, topo[twin], dict(arrays[twin]), ids)
            t2 = time.perf_counter()
            bpy.data.meshes.remove(mesh)
            out["geometry"][i].append(t1 - t0)
            out["attributes"][i].append(t2 - t1)
            for name, fns in stages.items():
                out[name][i].append(timed(fns[twin], 1)[0])
    return {name: tuple(statistics.median(v) * 1000 for v in pair) for name, pair in out.items()}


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
    tree = addon.studio.compat.node_tree(mat)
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
    harness.use_crop(scene, {"min_x": max(0.0, min(p.x for p in pts) - 0.01),
                             "max_x": min(1.0, max(p.x for p in pts) + 0.01),
                             "min_y": max(0.0, min(p.y for p in pts) - 0.01),
                             "max_y": min(1.0, max(p.y for p in pts) + 0.01)})
    r = scene.render
    scene.cycles.samples = 16
    r.resolution_percentage = 150  # a closer look than the plan's frame (the rates stay those planned)
    addon.studio.stage.render_still(scene, path)


if __name__ == "__main__":
    _bootstrap.run(main)
