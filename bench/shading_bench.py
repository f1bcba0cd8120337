"""What the analytic bump costs to shade and to build, per library pattern (a benchmark, not a
test).

    python bench/shading_bench.py [--census] [--build] [--overhead] [options]
    python bench/shading_bench.py --model-cost | --frame-cost [--floor] | --frame-accuracy [options]
    blender -b --factory-startup --python-exit-code 1 -P bench/shading_bench.py -- [options]

With no mode flag, --census, --build and --overhead run, in that order:

* ``--census``: the node groups the bump material uses, per pattern, counted by node type and
  Math operation -- nodes *built* (each generated group once, function groups included) and
  *inlined* (what the renderer evaluates: a group's nodes once per group node using it) -- and
  split into the fixed part (inputs, q, f, fade, output; the AB Bump group and the material's
  attribute reads) and the pattern part (d̃ and its gradient).  Deterministic.
* ``--build``: the first build of each pattern's groups in a fresh file (shader and geometry
  height groups, the AB Displace group), seconds, median of ``--build-repeat`` fresh builds.
* ``--overhead``: the shading overhead (docs/trade.md's shading-cost table): Cycles CPU, ``--size`` pixels,
  ``--samples`` samples, a teapot at ``--resolution`` segments with no bump, with the analytic
  bump (the material ``analytic_bump.add_bump_material`` makes) and with Blender's Bump node on
  the same height group, rendered round-robin (``shading_cost.shading_cost``: a warm-up pass, then
  ``--repeat`` passes; medians), overhead over no bump and the ratio analytic / Bump node.

Render-time comparisons of the bump's options (each variant a teapot at the origin rendered
alone, ``interleaved``: round-robin, the order reversed every other pass, one warm-up pass, then
``--repeat`` timed passes; medians of the process's CPU time, the wall clock, and Cycles' own
scene sync and path tracing from the image's metadata):

* ``--model-cost``: ``bump_model='EXACT'`` against ``'FIRST_ORDER'`` (mesh frame), with no bump
  and Blender's Bump node beside them: the ratio EXACT / FIRST_ORDER of Cycles' path-tracing time
  and each bump's overhead over no bump.
* ``--frame-cost``: ``frame='PATCH'`` against ``'MESH'`` (bump model ``--model``), with no bump:
  the ratio PATCH / MESH of the whole render (the figure its target bounds; also the median of the
  per-pass ratios) and the ratio of their shading overheads.  ``--floor`` adds 'reads': the MESH
  material plus the control-point attribute reads alone (their sum scaled by 1e-30 into
  Tangent U), the part of PATCH's cost that no arithmetic can remove.
* ``--frame-accuracy``: bakes (Cycles EMIT, a 32-tile atlas: tests/blender/bake.py's machinery)
  the bump normal of both frames at each of ``--resolutions``, Waves with cross waves (no flat
  areas), amplitude 0.01, L = (3, 1; -1, 2), and prints per part the angle to the float64
  first-order formula (median / p99 / max), collapsed edges excluded (v < 0.02 on the pole
  patches), as docs/comparison.md's frame table.

Options a mode does not set keep that mode's default (see --help).  ``--json FILE`` also writes
every figure.  Bad arguments: one line, exit status 2.
"""

from __future__ import annotations

import collections
import importlib
import json
import os
import platform
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(os.path.dirname(HERE), "scripts")]  # bench/, and scripts/ for _bootstrap

import _bootstrap  # noqa: E402
import harness  # noqa: E402
import render_stats  # noqa: E402
import shading_cost  # noqa: E402

_options = _bootstrap.source_options()
PATTERNS = tuple(p for p in _options.PATTERN_IDS if p != _options.EXPRESSION)  # the library's patterns
# The shading's targets: the analytic overhead against the Bump node's, the first build, Rough's shader group
# within Blender's practical node count (docs/trade.md's shading cost).
TARGET_RATIO = 1.0  # analytic overhead <= Bump node's, every pattern
TARGET_RATIO_HEAVY = {"SCALES": 0.5, "ROUGH": 0.5}
TARGET_BUILD_S = 1.0
TARGET_ROUGH_NODES = 300
# The patch frame's target: its render time at most this many times the mesh frame's (16 attribute reads
# per shading point must stay a small part of a render).
TARGET_FRAME_RATIO = {"WAVES": 1.2, "ROUGH": 1.1}
# Frames of the generated groups (nodes.layout) -> census part; unframed nodes are I/O.
FIXED_STAGES = ("input", "q", "f", "fade", "output")
PATTERN_STAGES = ("pattern", "gradient")
MODES = ("census", "build", "overhead", "model_cost", "frame_cost", "frame_accuracy")
# Each render mode's defaults for the options it shares (those of the scripts it replaced:
# shading_bench.py --overhead, bump_cost.py, frame_cost.py); threads 0 = all cores.
RENDER_DEFAULTS = {
    "overhead": dict(patterns=PATTERNS, size=(320, 320), samples=32, resolution=32, threads=0),
    "model_cost": dict(patterns=("WAVES", "SCALES", "ROUGH"), size=(320, 240), samples=16, resolution=32, threads=1),
    "frame_cost": dict(patterns=("WAVES", "ROUGH"), size=(320, 240), samples=16, resolution=16, threads=1),
}


def parser():
    p = _bootstrap.ArgumentParser(prog="shading_bench.py",
                                  description="Node census, first-build times and render cost of the bump.")
    p.add_argument("--census", action="store_true", help="count the nodes of the generated groups")
    p.add_argument("--build", action="store_true", help="time the first build of each pattern's groups")
    p.add_argument("--overhead", action="store_true", help="render and time the shading overhead")
    p.add_argument("--model-cost", action="store_true", help="render cost of bump_model EXACT against FIRST_ORDER")
    p.add_argument("--frame-cost", action="store_true", help="render cost of frame PATCH against MESH")
    p.add_argument("--floor", action="store_true",
                   help="with --frame-cost: also time the MESH material plus the control-point reads alone")
    p.add_argument("--frame-accuracy", action="store_true",
                   help="bake both frames and print their accuracy table")
    p.add_argument("--model", choices=("FIRST_ORDER", "EXACT"),
                   help="bump model of --frame-cost / --frame-accuracy (FIRST_ORDER)")
    p.add_argument("--resolutions", type=_bootstrap.int_in(1, 512), nargs="+",
                   help="teapot resolutions of --frame-accuracy (8 16 64)")
    p.add_argument("--patterns", type=_pattern_list,
                   help="comma-separated library patterns (all six; --model-cost WAVES,SCALES,ROUGH; "
                        "--frame-cost WAVES,ROUGH)")
    p.add_argument("--size", type=_bootstrap.int_in(16, 4096), nargs="+", metavar="PIXELS",
                   help="frame width [height], one value = square (320; --model-cost, --frame-cost 320 240)")
    p.add_argument("--samples", type=_bootstrap.int_in(1, 4096),
                   help="Cycles samples (32; --model-cost, --frame-cost 16)")
    p.add_argument("--resolution", type=_bootstrap.int_in(1, 512),
                   help="teapot segments per patch edge (32; --frame-cost 16, the Add menu's)")
    p.add_argument("--threads", type=_bootstrap.int_in(0, 1024),
                   help="Cycles threads, 0 = all cores (0; --model-cost, --frame-cost 1: steadier on a "
                        "shared machine)")
    p.add_argument("--repeat", type=_bootstrap.int_in(1, 100), default=5, help="timed render passes (5)")
    p.add_argument("--build-repeat", type=_bootstrap.int_in(1, 100), default=3,
                   help="fresh builds per pattern (3)")
    p.add_argument("--json", metavar="FILE", help="also write every figure to FILE (.json)")
    return p


def _pattern_list(text: str) -> list:
    import argparse

    names = [t.strip().upper() for t in text.split(",") if t.strip()]
    bad = [n for n in names if n not in PATTERNS]
    if not names or bad:
        raise argparse.ArgumentTypeError(f"choose from {','.join(PATTERNS)}; got {text!r}")
    return names


def _check(p, args) -> None:
    """Argument errors argparse cannot see (one line, exit 2 through ``p.error``)."""
    if args.size is not None and len(args.size) > 2:
        p.error("--size takes a width and at most one height")
    if args.floor and not args.frame_cost:
        p.error("--floor needs --frame-cost")
    if args.model and not (args.frame_cost or args.frame_accuracy):
        p.error("--model needs --frame-cost or --frame-accuracy")
    if args.resolutions and not args.frame_accuracy:
        p.error("--resolutions needs --frame-accuracy")
    if args.json and not args.json.lower().endswith(".json"):
        p.error("--json must name a .json file")


def render_settings(args, mode: str) -> dict:
    """The shared render options for ``mode``: the ones given, else the mode's defaults."""
    s = dict(RENDER_DEFAULTS[mode])
    for name in ("patterns", "samples", "resolution", "threads"):
        if getattr(args, name) is not None:
            s[name] = getattr(args, name)
    if args.size is not None:
        s["size"] = (args.size[0], args.size[-1])
    s["repeat"] = args.repeat
    return s


def _mod(addon, dotted):
    return importlib.import_module(f"{addon.__name__}.{dotted}")


# ---------------------------------------------------------------- census

def _stage_of(node) -> str:
    parent = node.parent
    if parent is not None and parent.name.startswith("AB Frame "):
        return parent.name[len("AB Frame "):]
    return "io"


def _kind(node) -> str:
    if node.bl_idname == "ShaderNodeMath":
        return f"Math {node.operation}"
    return node.bl_idname.replace("ShaderNode", "").replace("GeometryNode", "").replace("Node", "")


def tree_census(tree) -> dict:
    """Counts for one node tree and the generated groups inside it: ``built`` (every tree once)
    and ``inlined`` (each group node's tree expanded) -- by kind and by stage -- with
    ``trees`` the names of the trees built."""
    built_kinds, built_stages = collections.Counter(), collections.Counter()
    seen = []

    def visit(t, factor, inlined_kinds, inlined_stages):
        first = t.name not in seen
        if first:
            seen.append(t.name)
        for node in t.nodes:
            if node.bl_idname == "NodeFrame":
                continue
            sub = getattr(node, "node_tree", None)
            stage = _stage_of(node)  # a function group's nodes sit in its own stage frames
            if sub is not None:
                # a group node costs nothing itself: its contents are what gets evaluated
                visit(sub, factor, inlined_kinds, inlined_stages)
                if first:
                    built_kinds["Group node"] += 1
                continue
            if node.bl_idname in ("NodeGroupInput", "NodeGroupOutput"):
                if first:
                    built_kinds[_kind(node)] += 1
                continue
            inlined_kinds[_kind(node)] += factor
            inlined_stages[stage] += factor
            if first:
                built_kinds[_kind(node)] += 1
                built_stages[_stage_of(node)] += 1

    inlined_kinds, inlined_stages = collections.Counter(), collections.Counter()
    visit(tree, 1, inlined_kinds, inlined_stages)
    return {"trees": seen, "built": sum(built_kinds.values()), "inlined": sum(inlined_kinds.values()),
            "built_kinds": dict(built_kinds), "inlined_kinds": dict(inlined_kinds),
            "built_stages": dict(built_stages), "inlined_stages": dict(inlined_stages)}


def census(addon, patterns, progress) -> list[dict]:
    """Per pattern, the census of the bump material as ``add_bump_material`` makes it."""
    import bpy

    rows = []
    for pattern in patterns:
        progress(f"census · {pattern.title()}")
        bpy.ops.wm.read_homefile(use_empty=True)
        assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
        ob = bpy.context.active_object
        if bpy.ops.analytic_bump.add_bump_material(pattern=pattern) != {"FINISHED"}:
            raise _bootstrap.ScriptError(f"add_bump_material failed for {pattern}")
        mat = ob.data.materials[0]
        material = addon.bump.material
        height = material.height_node(mat)
        h = tree_census(height.node_tree)
        bump = mat.node_tree.nodes.get(material.BUMP_NODE_NAME)
        b = tree_census(bump.node_tree) if bump is not None and bump.bl_idname == "ShaderNodeGroup" else None
        others = collections.Counter(_kind(n) for n in mat.node_tree.nodes
                                     if n not in (height, bump) and n.bl_idname != "NodeFrame"
                                     and not n.bl_idname.startswith(("ShaderNodeBsdf", "ShaderNodeOutput")))
        fixed = sum(h["inlined_stages"].get(s, 0) for s in FIXED_STAGES) + h["inlined_stages"].get("io", 0)
        rows.append({
            "pattern": pattern, "height_group": height.node_tree.name, "height": h, "bump_group": b,
            "material_reads": dict(others),
            "height_fixed_inlined": fixed,
            "height_pattern_inlined": sum(h["inlined_stages"].get(s, 0) for s in PATTERN_STAGES),
            "material_inlined": h["inlined"] + (b["inlined"] if b else 0) + sum(others.values()),
        })
    return rows


def print_census(rows) -> None:
    print("\nNode census of the bump material (add_bump_material defaults; built = every generated group "
          "once, inlined = what the renderer evaluates)\n")
    print("| pattern | height built | height inlined | fixed (in, q, f, fade, out) | pattern + gradient "
          "| AB Bump inlined | material reads | material inlined |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        h, b = r["height"], r["bump_group"]
        st = h["inlined_stages"]
        fixed = " + ".join(str(st.get(s, 0)) for s in ("io", "q", "f", "fade", "output"))
        patt = f"{st.get('pattern', 0)} + {st.get('gradient', 0)}"
        print(f"| {r['pattern'].title()} | {h['built']} | {h['inlined']} | {fixed} = {r['height_fixed_inlined']} "
              f"| {patt} = {r['height_pattern_inlined']} | {b['inlined'] if b else '—'} "
              f"| {sum(r['material_reads'].values())} | {r['material_inlined']} |")
    print("\nBy node type (inlined; Math by operation):\n")
    for r in rows:
        kinds = sorted(r["height"]["inlined_kinds"].items(), key=lambda kv: (-kv[1], kv[0]))
        print(f"- {r['pattern'].title()} ({r['height_group']}, trees: {', '.join(r['height']['trees'])}): "
              + ", ".join(f"{k} {v}" for k, v in kinds))
    if rows and rows[0]["bump_group"]:
        b = rows[0]["bump_group"]
        kinds = sorted(b["inlined_kinds"].items(), key=lambda kv: (-kv[1], kv[0]))
        print(f"- AB Bump ({', '.join(b['trees'])}): " + ", ".join(f"{k} {v}" for k, v in kinds))
        print("- material reads: " + ", ".join(f"{k} {v}" for k, v in rows[0]["material_reads"].items()))


# ---------------------------------------------------------------- first build

def build_times(addon, patterns, repeat, progress) -> list[dict]:
    """Seconds for the first build of each pattern's groups, in a fresh file each time: the
    variant add_bump_material makes by default (pole fade 0) and the one with the fade stage."""
    import bpy

    height, nodes_h, nodes_d = addon.core.height, addon.nodes.height_group, addon.nodes.displace_group
    rows = []
    for pattern in patterns:
        for fade in (False, True):
            hg = height.height_graph(pattern, fade=fade)
            times = collections.defaultdict(list)
            for rep in range(repeat):
                progress(f"first build · {pattern.title()} · {'fade' if fade else 'no fade'} · {rep + 1}/{repeat}")
                bpy.ops.wm.read_homefile(use_empty=True)
                for what, make in (("shader", lambda: nodes_h.height_group(hg, "SHADER")),
                                   ("geometry", lambda: nodes_h.height_group(hg, "GEOMETRY")),
                                   ("displace", lambda: nodes_d.displace_group(hg))):
                    t0, c0 = time.perf_counter(), time.process_time()
                    make()
                    times[what].append(time.perf_counter() - t0)
                    times[what + "_cpu"].append(time.process_time() - c0)
                times["total"].append(sum(times[w][-1] for w in ("shader", "geometry", "displace")))
                times["total_cpu"].append(sum(times[w + "_cpu"][-1] for w in ("shader", "geometry", "displace")))
            rows.append({"pattern": pattern, "fade": fade, **{k: statistics.median(v) for k, v in times.items()}})
    return rows


def print_build(rows, load) -> None:
    print(f"\nFirst build of the groups, fresh file, seconds, median (target ≤ {TARGET_BUILD_S:g} s per pattern, "
          f"judged on CPU time: this process's own, so other work on a shared machine does not count; "
          f"wall time beside it; load average {load})\n")
    print("| pattern | pole fade | shader | geometry | displace | total CPU | total wall | target |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        ok = "ok" if r["total_cpu"] <= TARGET_BUILD_S else "MISSED"
        print(f"| {r['pattern'].title()} | {'on' if r['fade'] else 'off'} | {r['shader_cpu']:.3f} "
              f"| {r['geometry_cpu']:.3f} | {r['displace_cpu']:.3f} | {r['total_cpu']:.3f} | {r['total']:.3f} | {ok} |")


# ---------------------------------------------------------------- timing (bench/harness.py)

MEASURES = ("cpu", "wall", "sync", "trace")


def studio_scene(addon, size, samples: int, threads: int = 0, **camera):
    """A fresh file with the benchmark's studio: Cycles CPU at ``samples``, ``size`` = (width,
    height) pixels, ``threads`` render threads (0 = all cores), render figures in the image's
    metadata, a camera (``stage.add_camera`` options) framing a teapot, the studio lights."""
    import bpy

    stage, engines = _mod(addon, "studio.stage"), _mod(addon, "studio.engines")
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    engines.use_cycles_cpu(scene, samples=samples)
    engines.use_standard_view(scene)
    stage.set_output(scene, *size)
    render_stats.enable(scene)
    if threads:
        scene.render.threads_mode = "FIXED"
        scene.render.threads = threads
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    framing = bpy.context.active_object
    stage.refresh(scene)
    stage.add_camera(scene, [framing], **camera)
    stage.add_lights(scene)
    bpy.data.objects.remove(framing)
    return scene


def frame_path() -> str:
    """Where the benchmark's renders go (overwritten by each)."""
    folder = _bootstrap.output_dir(os.path.join(os.environ.get("TMPDIR", "/tmp"), "ab_shading_bench"))
    return os.path.join(folder, "frame.png")


def time_render(addon, scene, objects, key, path) -> dict:
    """Seconds of rendering ``objects[key]`` alone (``harness.render_alone``): ``cpu`` the
    process's CPU time (all threads: the steadiest measure on a shared machine), ``wall`` the
    render call's wall clock, ``sync`` and ``trace`` Cycles' own scene sync and path tracing
    (from the image's metadata; nan if it has none or reports 0, below its 0.01 s resolution,
    so that ratios of tiny renders are nan, not a division by zero)."""
    seconds = harness.render_alone(addon, scene, list(objects.values()), objects[key], path)
    figures = render_stats.read(path)
    nan = float("nan")
    return {**seconds, "sync": figures["sync_s"] or nan, "trace": figures["engine_render_s"] or nan}


def interleaved(keys, repeat: int, measure, progress, label: str) -> dict:
    """{key: [measure(key) of each timed pass]}: ``harness.round_robin`` with the order reversed
    every other pass (so that no variant always follows the same one), the warm-up left out."""
    return harness.round_robin(keys, repeat, lambda key, rep: measure(key), alternate=True,
                               after_pass=lambda rep: progress(f"{label} · {harness.pass_name(rep, repeat)}"))[1]


def medians(times: dict) -> dict:
    """{key: {measure: median seconds}} of ``interleaved``'s passes of ``time_render``."""
    return {k: {m: statistics.median(t[m] for t in v) for m in MEASURES} for k, v in times.items()}


def teapot_variants(addon, pattern: str, resolution: int, variants: dict) -> dict:
    """One teapot at the origin per variant: ``variants[key]`` is None for no bump (plain
    porcelain), else ``(options, finish)``: ``add_bump_material(pattern=pattern, **options)``,
    then ``finish(ob)`` (or nothing if None)."""
    import bpy

    objects = {}
    for key, spec in variants.items():
        assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=resolution) == {"FINISHED"}
        ob = bpy.context.active_object
        if spec is None:
            ob.data.materials.append(_mod(addon, "bump.twin").plain_material())
        else:
            options, finish = spec
            if bpy.ops.analytic_bump.add_bump_material(pattern=pattern, **options) != {"FINISHED"}:
                raise _bootstrap.ScriptError(f"add_bump_material failed for {pattern}")
            if finish is not None:
                finish(ob)
        _mod(addon, "compare.scene").no_terminator_tricks(ob, ob.data.materials[0])
        objects[key] = ob
    return objects


def render_cost(addon, settings: dict, variants: dict, label: str, progress) -> list:
    """Per pattern, (pattern, ``interleaved`` passes of ``time_render``) of the teapot variants on
    a fresh studio scene (camera at -35°/22°, margin 1.12)."""
    scene = studio_scene(addon, settings["size"], settings["samples"], settings["threads"], margin=1.12)
    path = frame_path()
    rows = []
    for pattern in settings["patterns"]:
        progress(f"{label} · {pattern.title()}: building")
        objects = teapot_variants(addon, pattern, settings["resolution"], variants)
        times = interleaved(objects, settings["repeat"],
                            lambda key: time_render(addon, scene, objects, key, path),
                            progress, f"{label} · {pattern.title()}")
        rows.append((pattern, times))
        harness.clear_scene(scene, _mod(addon, "studio.stage").STUDIO_TAG)
    return rows


def _setup_line(settings) -> str:
    import bpy

    w, h = settings["size"]
    return (f"Blender {bpy.app.version_string}, Cycles CPU ({settings['threads'] or 'all'} thread(s)), {w}×{h}, "
            f"{settings['samples']} samples, teapot at {settings['resolution']} segments")


# ---------------------------------------------------------------- shading overhead

def overhead(addon, settings, progress) -> list[dict]:
    """The shading-cost rows of ``shading_cost.shading_cost`` on a fresh studio scene (camera at
    0°/18°): each variant rendered alone (others hidden), wall-clock seconds of the render call;
    the same figures from CPU time beside them."""
    scene = studio_scene(addon, settings["size"], settings["samples"], settings["threads"],
                         azimuth_deg=0.0, elevation_deg=18.0)
    path = frame_path()
    cpu: dict = {}  # id(objects) -> {key: [process CPU seconds, warm-up first]}

    def render(objects, key):
        figures = time_render(addon, scene, objects, key, path)
        cpu.setdefault(id(objects), {}).setdefault(key, []).append(figures["cpu"])
        return figures["wall"]

    rows = shading_cost.shading_cost(addon, settings["patterns"], settings["repeat"], settings["resolution"],
                                 progress, render, lambda: harness.clear_scene(scene, _mod(addon, "studio.stage").STUDIO_TAG))
    # the same figures from CPU time (all render threads of this process): less sensitive to
    # other processes on a shared machine than the wall clock
    for row, per_key in zip(rows, cpu.values()):
        med = {k: statistics.median(v[1:]) for k, v in per_key.items()}
        over = {k: 100.0 * (med[k] - med["none"]) / med["none"] for k in ("analytic", "bump_node")}
        row.update({"none_cpu_s": med["none"], "analytic_cpu_overhead_pct": over["analytic"],
                    "bump_node_cpu_overhead_pct": over["bump_node"],
                    "cpu_ratio_to_bump_node": over["analytic"] / over["bump_node"] if over["bump_node"] > 0 else None})
    return rows


def print_overhead(rows, meta, settings) -> None:
    w, h = settings["size"]
    print(f"\nShading overhead over no bump ({meta['engine']}, {f'{w}²' if w == h else f'{w}×{h}'}, "
          f"{settings['samples']} samples, "
          f"teapot at {settings['resolution']} segments, round-robin, median of {settings['repeat']}; "
          f"Blender {meta['blender']}, {meta['date']})\n")
    print("| pattern | no bump s | analytic | Bump node | ratio | target | CPU: analytic | CPU: Bump node | CPU ratio |")
    print("|---|---|---|---|---|---|---|---|---|")

    def fmt(x):
        return "—" if x is None else f"{x:.2f}"

    for r in rows:
        ratio = r["ratio_to_bump_node"]
        target = TARGET_RATIO_HEAVY.get(r["pattern"], TARGET_RATIO)
        ok = "—" if ratio is None else ("ok" if ratio <= target else "MISSED")
        print(f"| {r['pattern'].title()} | {r['none_s']:.2f} | {r['analytic_overhead_pct']:+.1f}% "
              f"| {r['bump_node_overhead_pct']:+.1f}% | {fmt(ratio)} | ≤ {target:g}: {ok} "
              f"| {r['analytic_cpu_overhead_pct']:+.1f}% | {r['bump_node_cpu_overhead_pct']:+.1f}% "
              f"| {fmt(r['cpu_ratio_to_bump_node'])} |")


# ---------------------------------------------------------------- bump model cost

def model_cost(addon, settings, progress) -> list[dict]:
    """Per pattern, medians of no bump, the first-order and the exact bump (mesh frame) and the
    Bump node on the same height."""
    table = _mod(addon, "compare.methods")

    def variant(key):  # a rung of the method table as teapot_variants builds it
        rung = table.BY_KEY[key]
        if rung.family == table.PLAIN:
            return None
        bump_node = rung.material == table.BUMP_NODE
        return dict(rung.bump), (lambda ob: shading_cost.use_bump_node(addon, ob)) if bump_node else None

    variants = {"none": variant("plain"), "FIRST_ORDER": variant("analytic_first_order"),
                "EXACT": variant("analytic_exact"), "bump_node": variant("bump_node")}
    return [{"pattern": pattern, "median": medians(times)}
            for pattern, times in render_cost(addon, settings, variants, "bump model cost", progress)]


def print_model_cost(rows, settings) -> None:
    print(f"\n{_setup_line(settings)}, mesh frame; median of {settings['repeat']} (interleaved); "
          f"Cycles' path-tracing time (s)\n")
    print("| pattern | no bump | first order | exact | Bump node | exact / first order | "
          "overhead first order | overhead exact | overhead Bump node |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        t = {k: v["trace"] for k, v in r["median"].items()}
        over = {k: 100.0 * (t[k] - t["none"]) / t["none"] for k in ("FIRST_ORDER", "EXACT", "bump_node")}
        print(f"| {r['pattern'].title()} | {t['none']:.3f} | {t['FIRST_ORDER']:.3f} | {t['EXACT']:.3f} | "
              f"{t['bump_node']:.3f} | {t['EXACT'] / t['FIRST_ORDER']:.3f} | {over['FIRST_ORDER']:+.0f}% | "
              f"{over['EXACT']:+.0f}% | {over['bump_node']:+.0f}% |")


# ---------------------------------------------------------------- patch frame cost and accuracy

def set_frame(addon, ob, frame: str, model: str) -> None:
    """The object's bump with this frame and model, through its settings (as the panel sets them)."""
    s = ob.analytic_bump
    s.frame = frame
    s.bump_model = model
    error = _mod(addon, "bump.sync").sync(ob)
    if error:
        raise _bootstrap.ScriptError(error)


def add_reads(addon, ob) -> None:
    """The 'reads' variant: ``ob``'s (MESH) material also reads the 12 packed control-point attributes, summed
    and scaled by 1e-30 into AB Bump's Tangent U (kept alive, changing nothing visible)."""
    names = _mod(addon, "mesh.build").CONTROL_POINTS
    tree = ob.data.materials[0].node_tree
    total = None
    for name in names:
        node = tree.nodes.new("ShaderNodeAttribute")
        node.attribute_type, node.attribute_name = "GEOMETRY", name
        if total is None:
            total = node.outputs["Vector"]
            continue
        add = tree.nodes.new("ShaderNodeVectorMath")
        add.operation = "ADD"
        tree.links.new(total, add.inputs[0])
        tree.links.new(node.outputs["Vector"], add.inputs[1])
        total = add.outputs["Vector"]
    bump = tree.nodes["AB Bump"]
    tangent = bump.inputs["Tangent U"].links[0].from_socket
    fold = tree.nodes.new("ShaderNodeVectorMath")
    fold.operation = "MULTIPLY_ADD"
    tree.links.new(total, fold.inputs[0])
    fold.inputs[1].default_value = (1e-30, 1e-30, 1e-30)
    tree.links.new(tangent, fold.inputs[2])
    tree.links.new(fold.outputs["Vector"], bump.inputs["Tangent U"])


def frame_cost(addon, settings, model: str, floor: bool, progress) -> list[dict]:
    """Per pattern, medians of no bump, the MESH and the PATCH frame (and with ``floor`` the
    'reads' variant), and the median of the per-pass PATCH / MESH ratios."""

    def framed(frame, reads=False):
        def finish(ob):
            set_frame(addon, ob, frame, model)
            if reads:
                add_reads(addon, ob)

        return {}, finish

    variants = {"none": None, "MESH": framed("MESH"), "PATCH": framed("PATCH")}
    if floor:
        variants["reads"] = framed("MESH", reads=True)
    rows = []
    for pattern, times in render_cost(addon, settings, variants, "frame cost", progress):
        # MESH and PATCH render back to back in every pass (none, MESH, PATCH / PATCH, MESH,
        # none): the ratio within a pass sees the same machine load, so its median is steadier.
        ratio = {m: statistics.median(p[m] / q[m] for p, q in zip(times["PATCH"], times["MESH"])) for m in MEASURES}
        rows.append({"pattern": pattern, "median": medians(times), "pass_ratio": ratio})
    return rows


def print_frame_cost(rows, settings, model: str) -> None:
    print(f"\n{_setup_line(settings)}, bump model {model}, median of {settings['repeat']} (interleaved).  "
          f"cpu = the render call's CPU time (all threads), wall = its wall-clock time, "
          f"trace = Cycles' path-tracing time; Patch / Mesh is the ratio its target bounds\n")
    print("| pattern | measure | no bump s | Mesh s | Patch s | Patch / Mesh | per-pass Patch / Mesh | target | "
          "(Patch − none) / (Mesh − none) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        med, pattern = r["median"], r["pattern"]
        target = f"≤ {TARGET_FRAME_RATIO[pattern]}" if pattern in TARGET_FRAME_RATIO else "—"
        for m in ("cpu", "wall", "trace"):
            none_s, mesh_s, patch_s = med["none"][m], med["MESH"][m], med["PATCH"][m]
            over = (patch_s - none_s) / (mesh_s - none_s) if mesh_s > none_s else float("nan")
            print(f"| {pattern.title()} | {m} | {none_s:.3f} | {mesh_s:.3f} | {patch_s:.3f} | "
                  f"{patch_s / mesh_s:.3f} | {r['pass_ratio'][m]:.3f} | {target} | {over:.2f} |")
    if rows and "reads" in rows[0]["median"]:
        print()
        print("| pattern | measure | Mesh + the 16 reads s | (Mesh + reads) / Mesh | Patch / (Mesh + reads) |")
        print("|---|---|---|---|---|")
        for r in rows:
            med = r["median"]
            for m in ("cpu", "wall", "trace"):
                print(f"| {r['pattern'].title()} | {m} | {med['reads'][m]:.3f} | {med['reads'][m] / med['MESH'][m]:.3f} | "
                      f"{med['PATCH'][m] / med['reads'][m]:.3f} |")


# Parts of the accuracy table: (label, patch ids).  The lid knob's top (20-23) and the bottom
# centre (28-31) are the pole patches, collapsed at v = 0.
PARTS = (("body (lower)", range(8, 12)), ("body (upper)", range(4, 8)), ("rim", range(0, 4)),
         ("handle", range(12, 16)), ("spout", range(16, 20)), ("lid knob", range(20, 24)),
         ("lid", range(24, 28)), ("bottom", range(28, 32)))
POLE_PATCHES = tuple(range(20, 24)) + tuple(range(28, 32))
ACCURACY_SETTINGS = dict(pattern="WAVES", amplitude=0.01, matrix=(3.0, 1.0, -1.0, 2.0), waves_cross=0.6)
ACCURACY_RESOLUTIONS = (8, 16, 64)
TILE, MARGIN = 64, 0.02  # core.atlas's 8 x 4 tiles of 64² texels, each inset by 0.02 of its side


def add_atlas(addon, ob):
    """A second UV map, active for the bake, placing patch k in its own tile (the bake's atlas,
    ``bump.bake.ensure_atlas``, at this benchmark's margin); the material still reads UVMap."""
    ob.data.uv_layers.active = _mod(addon, "bump.bake").ensure_atlas(ob.data, name="AB Atlas", margin=MARGIN)


def frame_accuracy(addon, resolutions, model, progress) -> list[dict]:
    """Per resolution and frame, the angle of the baked bump normal to the float64 first-order
    formula per part (median, p99, max, degrees) and the number of non-finite texels."""
    import bpy
    import numpy as np

    sys.path.insert(0, _bootstrap.REPO)
    from tests.blender import bake  # the tests' bake machinery (one harness, not a copy)

    core_teapot, core_bump, core_height = (_mod(addon, m) for m in ("core.teapot", "core.bump", "core.height"))
    sync = _mod(addon, "bump.sync")
    core_atlas = _mod(addon, "core.atlas")
    size = (core_atlas.COLUMNS * TILE, core_atlas.ROWS * TILE)
    tu, tv = bake.texel_uv(size)
    patch, uv = core_atlas.patch_uv(np.stack([tu, tv], axis=-1), MARGIN)
    u, v = uv[..., 0], uv[..., 1]
    table = []
    for n in resolutions:
        bpy.ops.wm.read_homefile(use_empty=True)
        assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=n) == {"FINISHED"}
        ob = bpy.context.active_object
        add_atlas(addon, ob)
        if bpy.ops.analytic_bump.add_bump_material(**ACCURACY_SETTINGS) != {"FINISHED"}:
            raise _bootstrap.ScriptError("add_bump_material failed")
        hs = sync.height_settings(ob)
        for frame in ("MESH", "PATCH"):
            progress(f"frame accuracy · {n} segments · {frame}: baking")
            set_frame(addon, ob, frame, model)
            node = ob.data.materials[0].node_tree.nodes["AB Bump"]
            rgb, covered = bake.bake_emission(ob, node.outputs["Normal"], size)
            inside = covered & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
            k, uu, vv = patch[inside], u[inside], v[inside]
            got = rgb[inside] / np.linalg.norm(rgb[inside], axis=-1, keepdims=True)
            d = core_teapot.evaluate_points(k, uu, vv)
            pole = np.array([core_teapot.pole_axis(i) for i in range(32)])[k]
            _, gu, gv = core_height.evaluate(hs, np.stack([uu, vv], -1), pole)
            ref = core_bump.first_order_normal(d["dp_du"], d["dp_dv"], d["normal"], gu, gv)
            angles = core_bump.angle_deg(got, ref)
            away = ~(np.isin(k, POLE_PATCHES) & (vv < 0.02))
            parts = {}
            for label, ids in PARTS:
                a = angles[np.isin(k, list(ids)) & away]
                parts[label] = {"median_deg": float(np.median(a)), "p99_deg": float(np.percentile(a, 99)),
                                "max_deg": float(a.max())}
            nan = int((~np.isfinite(rgb[inside])).any(axis=-1).sum())
            table.append({"segments": n, "frame": frame, "parts": parts, "nan": nan})
    return table


def print_frame_accuracy(rows, model) -> None:
    import bpy

    print(f"\nBlender {bpy.app.version_string}: the bump normal baked against the float64 first-order formula, "
          f"Waves (cross 0.6), amplitude 0.01, L = (3, 1; −1, 2), bump model {model}; median / p99 / max per part, "
          f"collapsed edges excluded (v < 0.02)\n")
    print("| segments | frame | " + " | ".join(label for label, _ in PARTS) + " | NaN |")
    print("|---|---|" + "---|" * len(PARTS) + "---|")
    for r in rows:
        cells = [f"{p['median_deg']:.3f}° / {p['p99_deg']:.3f}° / {p['max_deg']:.2f}°"
                 for p in (r["parts"][label] for label, _ in PARTS)]
        print(f"| {r['segments']} | {r['frame'].title()} | " + " | ".join(cells) + f" | {r['nan']} |")


# ---------------------------------------------------------------- main

def main():
    p = parser()
    args = p.parse_args(_bootstrap.script_args())
    _check(p, args)
    json_path = _bootstrap.output_file(args.json, ".json") if args.json else None
    chosen = [m for m in MODES if getattr(args, m)] or ["census", "build", "overhead"]
    patterns = args.patterns or list(PATTERNS)
    model = args.model or "FIRST_ORDER"
    addon = _bootstrap.enable_addon()
    import bpy

    def progress(message):
        print(f"[shading_bench] {message}", flush=True)

    meta = {"blender": bpy.app.version_string, "machine": f"{platform.machine()}, {os.cpu_count()} CPUs",
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "engine": "Cycles CPU",
            "modes": chosen, "repeat": args.repeat}
    meta["load_average"] = " ".join(f"{x:.1f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    settings = {m: render_settings(args, m) for m in RENDER_DEFAULTS if m in chosen}
    meta["settings"] = settings
    result = {"meta": meta}
    if "census" in chosen:
        result["census"] = census(addon, patterns, progress)
    if "build" in chosen:
        result["build"] = build_times(addon, patterns, args.build_repeat, progress)
    if "overhead" in chosen:
        started = time.perf_counter()
        result["overhead"] = overhead(addon, settings["overhead"], progress)
        meta["overhead_duration_s"] = time.perf_counter() - started
    if "model_cost" in chosen:
        result["model_cost"] = model_cost(addon, settings["model_cost"], progress)
    if "frame_cost" in chosen:
        result["frame_cost"] = frame_cost(addon, settings["frame_cost"], model, args.floor, progress)
    if "frame_accuracy" in chosen:
        result["frame_accuracy"] = frame_accuracy(addon, args.resolutions or ACCURACY_RESOLUTIONS, model, progress)
    if "census" in result:
        print_census(result["census"])
    if "build" in result:
        print_build(result["build"], meta["load_average"])
    if "overhead" in result:
        print_overhead(result["overhead"], meta, settings["overhead"])
    if "model_cost" in result:
        print_model_cost(result["model_cost"], settings["model_cost"])
    if "frame_cost" in result:
        print_frame_cost(result["frame_cost"], settings["frame_cost"], model)
    if "frame_accuracy" in result:
        print_frame_accuracy(result["frame_accuracy"], model)
    if json_path:
        with open(json_path, "w") as fh:
            json.dump(result, fh, indent=1)
        print(f"\nwrote {json_path}")
    return 0


if __name__ == "__main__":
    _bootstrap.run(main)
