"""The speed-for-accuracy trade, measured in one run: every method side by side on the same
scene, renders interleaved, with Cycles' own adaptive displacement among them.

    python scripts/trade.py --out DIR [--quick] [options]
    blender -b --python-exit-code 1 -P scripts/trade.py -- --out DIR [--quick] [options]

Writes into DIR: ``trade.md`` (the tables), ``trade.json`` (every figure: ``frame`` (the
render's [width, height], 1920x1080 by default) and ``crop`` ([x, y, width, height] of the window
rendered, from the frame's top-left), ``rows``, each with ``method``, ``engine``, ``pattern``,
``amplitude``, ``render_s``, ``prep_s``, ``peak_mib``, ``triangles``, ``angle_deg`` {median,
p95, max}, ``silhouette_px``, ``flip`` and ``flip_p95``), ``trade.png`` (render time against p95
normal error with the Pareto front; peak memory against p95 beside it; render time against the
mean ꟻLIP) and per scene
``flip_<pattern>_<amplitude>.png`` (each method's ꟻLIP error map).

Only the crop window is rendered (Cycles' border render), at the frame's full resolution: the
camera spans the whole frame, so the adaptive twin's plan and Cycles' dicing are those of the
frame.  ꟻLIP (flip-evaluator, LDR) compares each method's last timed render, as its sRGB PNG,
with the finest analytic twin rendered at ``--reference-samples``; a second reference with
another seed measures the reference's own noise.

Per scene (pattern and amplitude) every available method gets its own object at the origin,
built through the add-on's operators; the renders go round-robin over the methods (one warm-up
pass, then ``--repeat`` passes; medians), each object rendered alone with the comparison's
camera and light (Cycles CPU, fixed samples and size).  Then each method's data views (the
comparison's id and shading-normal renders) give the angle to the float64 exact normal of
p + d n at every teapot pixel and the silhouette, compared with the reference: the uniform
twin with the most segments (the finest geometry of the run).  A method the installed add-on
does not offer yet (an operator property missing) is listed as not available.

Bad arguments: one line and exit status 2; matplotlib missing: one line and exit status 1.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import platform
import shutil
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(os.path.dirname(HERE), "scripts")]  # bench/, and scripts/ for _bootstrap

import _bootstrap  # noqa: E402
import cycles_dicing  # noqa: E402
import harness  # noqa: E402
import render_stats  # noqa: E402
import shading_cost  # noqa: E402
import trade_measures  # noqa: E402

_options = _bootstrap.source_options()
PATTERNS = tuple(p for p in _options.PATTERN_IDS if p != _options.EXPRESSION)  # the library's patterns
FULL_SCENES = tuple((p, a) for p in ("WAVES", "SCALES", "ROUGH") for a in (0.001, 0.01, 0.05))
QUICK_SCENES = (("SCALES", 0.01), ("ROUGH", 0.05))
FULL_TWINS = (16, 32, 64, 128, 256)
QUICK_TWINS = (16, 64, 256)
# The frame users render (1920x1080: the adaptive twin's plan and Cycles' dicing follow it) and a
# crop window of it rendered at full resolution (Cycles' border render), as fractions of the
# frame (x, y from the top-left, width, height): the body's right silhouette against the
# background and where the spout joins it, 256x144 px at 1080p.  What the time affords: at
# 480x270 one bump render took 22 s on the 2 shared cores (load 13), at 256x144 about 4x less.
# The quick run: half the full run's samples, one timed render after the warm-up (its time is
# the renders: docs/trade.md's profile), references at 64 samples (their own noise, measured in
# every run, is about half the rows' 16-sample noise floor).
CROP_FRACTION = (0.6, 0.36, 2 / 15, 2 / 15)
FULL = {"width": 1920, "height": 1080, "samples": 32, "repeat": 3, "pixel_sizes": (1.0, 0.5), "eevee": True,
        "reference_samples": 512}
QUICK = {"width": 1920, "height": 1080, "samples": 16, "repeat": 1, "pixel_sizes": (1.0,), "eevee": False,
         "reference_samples": 64}
REFERENCE_SEEDS = (0, 1)  # two references, the second's difference from the first is its own noise
FLIP_MODE = "LDR"  # on the display-referred sRGB PNG (Standard view, 8 bits): what a user looks at
DISPLACEMENT_BUMP = "cycles_displacement_bump_1px"
SHADING = "shading"  # --scene's name for the shading-cost table
EEVEE_FAMILIES = ("bump", "twin")  # rendered by EEVEE too (--eevee): Cycles' own displacement is Cycles'
PART_FILE = "trade_part.json"  # one part's figures (--scene), joined by --merge
BUMP_RESOLUTION = 32  # segments of the bump teapots (the comparison's)
CYCLES_BASE = 16  # segments of the base mesh Cycles dices (the issue's first reading)
ELEVATION_DEG, AZIMUTH_DEG = 18.0, 0.0  # the comparison's camera (compare.scene.frame)
CAMERA_MARGIN = 1.12  # the comparison's framing: the pot fills the frame's height

# Operator options whose value was the only behaviour before the option existed: left out, not
# refused, where the installed add-on lacks them.
OPTIONS_BEFORE_THEY_EXISTED = {("bump_model", "FIRST_ORDER"), ("shading", "MESH")}


def _scene_arg(text: str):
    pattern, sep, amp = text.partition(":")
    pattern = pattern.upper()
    if not sep or pattern not in PATTERNS:
        raise _bootstrap.argparse.ArgumentTypeError(f"expected PATTERN:AMPLITUDE with a library pattern, got {text!r}")
    return pattern, _bootstrap.finite_float(amp)


def _part_arg(text: str):
    return SHADING if text.strip().lower() == SHADING else _scene_arg(text)


def parser():
    p = _bootstrap.ArgumentParser(prog="trade.py", description="Every method side by side: time, memory, error.")
    p.add_argument("--out", required=True, help="output folder (created)")
    p.add_argument("--quick", action="store_true", help="Scales 0.01 and Rough 0.05, twins 16/64/256, smaller frame")
    p.add_argument("--scenes", type=_scene_arg, nargs="+", default=None, metavar="PATTERN:AMP",
                   help="scenes to measure (default: quick or full set)")
    p.add_argument("--resolutions", type=_bootstrap.int_in(1, 512), nargs="+", default=None,
                   help="segments of the uniform twins")
    p.add_argument("--pixel-sizes", type=_bootstrap.positive_float, nargs="+", default=None,
                   help="dicing rates of Cycles' adaptive displacement, in pixels")
    p.add_argument("--width", type=_bootstrap.int_in(16, 4096), default=None)
    p.add_argument("--height", type=_bootstrap.int_in(16, 4096), default=None)
    p.add_argument("--crop", type=_bootstrap.int_in(0, 4096), nargs=4, default=None, metavar=("X", "Y", "W", "H"),
                   help="the window of the frame rendered, in pixels from its top-left corner "
                        "(default: the pot's right side, a quarter of the frame each way)")
    p.add_argument("--samples", type=_bootstrap.int_in(1, 4096), default=None)
    p.add_argument("--reference-samples", type=_bootstrap.int_in(1, 65536), default=None,
                   help="samples of the two ꟻLIP reference renders (default: quick 64, full 512)")
    p.add_argument("--repeat", type=_bootstrap.int_in(1, 20), default=None, help="timed renders per method (median)")
    p.add_argument("--bump-resolution", type=_bootstrap.int_in(1, 512), default=BUMP_RESOLUTION)
    p.add_argument("--cycles-base", type=_bootstrap.int_in(1, 512), default=CYCLES_BASE)
    p.add_argument("--camera-margin", type=_bootstrap.positive_float, default=CAMERA_MARGIN,
                   help="the camera's distance as the frame's margin around the pot (1.12: the comparison's "
                        "framing; 2.24: the pot and its features half as large on screen)")
    p.add_argument("--methods", nargs="+", default=None, metavar="ID",
                   help="measure only these methods (trade.json ids; default: every one)")
    p.add_argument("--eevee", action=_bootstrap.argparse.BooleanOptionalAction, default=None,
                   help="also the bump rows on EEVEE (first scene only; default: full run yes, quick no)")
    p.add_argument("--shading-patterns", type=str.upper, nargs="*", default=list(PATTERNS), choices=PATTERNS,
                   help="patterns of the shading-cost table (none: skip it)")
    p.add_argument("--scene", type=_part_arg, default=None, metavar="PATTERN:AMP|shading",
                   help=f"measure one part of the run only (a render farm's task): one of its scenes, or 'shading' "
                        f"(the shading-cost table); writes {PART_FILE} into --out for --merge")
    p.add_argument("--merge", nargs="+", default=None, metavar="DIR",
                   help=f"join the parts in these folders ({PART_FILE} each) into trade.md, trade.json, trade.png")
    return p


def _options(args) -> dict:
    base = QUICK if args.quick else FULL
    o = dict(base)
    for key in ("width", "height", "samples", "repeat", "eevee", "reference_samples"):
        if getattr(args, key) is not None:
            o[key] = getattr(args, key)
    o["pixel_sizes"] = tuple(args.pixel_sizes) if args.pixel_sizes else base["pixel_sizes"]
    o["scenes"] = tuple(args.scenes) if args.scenes else (QUICK_SCENES if args.quick else FULL_SCENES)
    o["twins"] = tuple(sorted(set(args.resolutions))) if args.resolutions else (QUICK_TWINS if args.quick else FULL_TWINS)
    o["bump_resolution"], o["cycles_base"] = args.bump_resolution, args.cycles_base
    o["camera_margin"] = args.camera_margin
    o["methods"] = tuple(args.methods) if args.methods else None
    o["shading_patterns"] = tuple(args.shading_patterns)
    o["quick"] = bool(args.quick)
    if args.crop is not None:
        o["crop"] = tuple(args.crop)
    else:
        fx, fy, fw, fh = CROP_FRACTION
        w, h = max(1, round(fw * o["width"])), max(1, round(fh * o["height"]))
        o["crop"] = (min(round(fx * o["width"]), o["width"] - w), min(round(fy * o["height"]), o["height"] - h), w, h)
    return o


def _need_flip():
    try:
        import flip_evaluator  # noqa: F401
    except ImportError:
        raise _bootstrap.ScriptError("the image error needs ꟻLIP in this Python: pip install flip-evaluator "
                                     "(tools/env.sh installs it into the project's environments)") from None


def _need_matplotlib():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot  # noqa: F401
    except ImportError:
        raise _bootstrap.ScriptError("trade.png needs matplotlib in this Python: pip install matplotlib "
                                     "(tools/env.sh installs it into the project's environments)") from None


class Progress:
    """One line per step: '[done/total] elapsed, ETA · message' (ETA from the mean step)."""

    def __init__(self, total: int):
        self.total, self.done, self.t0 = max(total, 1), 0, time.perf_counter()

    def __call__(self, message: str) -> None:
        elapsed = time.perf_counter() - self.t0
        eta = "--:--" if self.done == 0 else _mmss(elapsed / self.done * max(self.total - self.done, 0))
        print(f"[{self.done:3d}/{self.total}] {_mmss(elapsed)} elapsed, ETA {eta} · {message}", flush=True)
        self.done = min(self.done + 1, self.total)


def _mmss(seconds: float) -> str:
    return f"{int(seconds // 60):02d}:{int(seconds % 60):02d}"


# ---------------------------------------------------------------- methods and availability


class Method:
    """One row of the trade: a rung of the method table (compare.methods) with its parameters."""

    def __init__(self, rung, mid, label, extra=None):
        self.rung, self.id, self.family, self.label, self.engine = rung, mid, rung.family, label, rung.engine
        self.extra = dict(extra or {})  # the operator's options
        self.available, self.reason = True, ""
        self.ob = None  # the rendered object
        self.owner = None  # the object carrying the height settings
        self.before_render = None


def _op_offers(op, prop: str, value=None) -> bool:
    """Whether operator ``op`` has property ``prop`` (and, for an enum, the item ``value``)."""
    props = op.get_rna_type().properties
    if prop not in props.keys():
        return False
    p = props[prop]
    if value is None or p.type != "ENUM":
        return True
    return value in {item.identifier for item in p.enum_items}


def _offered(m: Method, op, name: str) -> None:
    """Keep the options of ``m`` that ``op`` offers; one it lacks makes ``m`` unavailable,
    except those that were the only behaviour before they existed (left out)."""
    missing = []
    for key, value in list(m.extra.items()):
        if _op_offers(op, key, value if isinstance(value, str) else None):
            continue
        if (key, value) in OPTIONS_BEFORE_THEY_EXISTED:
            del m.extra[key]
        else:
            missing.append(f"{key}='{value}'" if isinstance(value, str) else key)
    if missing:
        m.available, m.reason = False, f"{name} has no {', '.join(missing)} in this build"


def plan_methods(o, addon=None, engine: str = "CYCLES") -> list[Method]:
    """The trade's rows on ``engine``: every rung of the method table the trade shows
    (compare.methods) that this engine renders, family by family, the Bump node first (the baseline of the bumps), each uniform twin rung at every
    resolution of ``o['twins']``, each Cycles rung at its dicing rate (or every one of
    ``o['pixel_sizes']``).  ``addon``: the enabled add-on (by default the checkout's, enabled here)."""
    import bpy

    addon = addon or _bootstrap.enable_addon()
    table = _mod(addon, "compare.methods")
    adaptive = cycles_dicing
    bump_op, twin_op = bpy.ops.analytic_bump.add_bump_material, bpy.ops.analytic_bump.add_displaced_twin
    rungs = [r for r in table.of(table.TRADE) if r.engine == engine]
    methods = []
    for r in sorted((r for r in rungs if r.family == table.BUMP), key=lambda r: r.material != table.BUMP_NODE):
        m = Method(r, r.id_for(table.TRADE), r.label, r.bump)
        _offered(m, bump_op, "add_bump_material")
        methods.append(m)
    twins = [r for r in rungs if r.family == table.TWIN]
    for n in o["twins"]:
        for r in (r for r in twins if r.uniform):
            m = Method(r, r.id_for(table.TRADE, resolution=n), f"{r.label}, {n} segments", {"resolution": n, **r.twin})
            _offered(m, twin_op, "add_displaced_twin")
            methods.append(m)
    for r in (r for r in twins if not r.uniform):
        m = Method(r, r.id_for(table.TRADE), r.label, r.twin)
        _offered(m, twin_op, "add_displaced_twin")
        methods.append(m)
    for r in (r for r in rungs if r.family == table.CYCLES):
        fixed = r.cycles["pixel_size"]
        for px in o["pixel_sizes"] if fixed is None else (fixed,):
            m = Method(r, r.id_for(table.TRADE, pixel_size=px), f"{r.label}, {px:g} px")
            m.pixel_size, m.displacement_method = px, r.cycles["displacement_method"]
            if m.displacement_method == "BOTH" and not adaptive.displacement_and_bump_adaptive():
                m.available, m.reason = False, adaptive.DISPLACEMENT_AND_BUMP_BEFORE_5
            methods.append(m)
    return methods


def selected_methods(o, addon=None) -> list[Method]:
    """The run's methods: plan_methods', only those named by --methods when it is given."""
    methods = plan_methods(o, addon)
    return methods if o["methods"] is None else [m for m in methods if m.id in o["methods"]]


# ---------------------------------------------------------------- building


def _mod(addon, dotted):
    return importlib.import_module(f"{addon.__name__}.{dotted}")


def _teapot(resolution):
    import bpy

    if bpy.ops.mesh.primitive_bezier_teapot_add(resolution=resolution, location=(0.0, 0.0, 0.0)) != {"FINISHED"}:
        raise _bootstrap.ScriptError(f"adding a teapot at {resolution} segments failed")
    return bpy.context.active_object


def _bump_material(pattern, amplitude, **extra):
    import bpy

    r = bpy.ops.analytic_bump.add_bump_material(pattern=pattern, amplitude=amplitude, **extra)
    if r != {"FINISHED"}:
        raise _bootstrap.ScriptError(f"add_bump_material({pattern}, {amplitude}, {extra}) failed")


def build_method(addon, m: Method, scene, pattern, amplitude, o) -> float:
    """Make ``m``'s object (through the operators) at the origin; returns the build seconds."""
    import bpy

    t0 = time.perf_counter()
    if m.family == "bump":
        ob = _teapot(o["bump_resolution"])
        _bump_material(pattern, amplitude, **m.extra)
        if m.rung.material == _mod(addon, "compare.methods").BUMP_NODE:
            shading_cost.use_bump_node(addon, ob)
        m.ob = m.owner = ob
    elif m.family == "twin":
        source = _teapot(4)  # carries the settings; the twin is rebuilt from the patches
        _bump_material(pattern, amplitude)
        r = bpy.ops.analytic_bump.add_displaced_twin(spacing=0.0, **m.extra)
        if r != {"FINISHED"}:
            raise _bootstrap.ScriptError(f"add_displaced_twin({m.extra}) failed")
        source.hide_render = True
        m.ob, m.owner = _mod(addon, "bump.twin").find_twin(source), source
    else:  # Cycles' own displacement of the same height, diced at render time
        adaptive = cycles_dicing
        ob = _teapot(o["cycles_base"])
        _bump_material(pattern, amplitude)
        try:
            adaptive.displacement_material(addon, ob, f"AB Trade · {ob.name} (Cycles displacement)",
                                           m.displacement_method)
        except ValueError as exc:
            raise _bootstrap.ScriptError(str(exc)) from None
        adaptive.use_adaptive_subdivision(scene, ob, m.pixel_size)
        # 4.2-4.5 have one dicing rate per scene: set this method's before each of its renders
        m.before_render = lambda ob=ob, px=m.pixel_size: adaptive.use_adaptive_subdivision(scene, ob, px)
        m.ob = m.owner = ob
    bpy.context.view_layer.update()
    seconds = time.perf_counter() - t0
    _mod(addon, "compare.scene").no_terminator_tricks(m.ob, m.ob.data.materials[0] if m.ob.data.materials else None)
    return seconds


def warm_groups(addon, scene, pattern, amplitude, keep_tag) -> float:
    """Build the pattern's shader and Geometry Nodes groups once (a throw-away teapot and twin),
    so that no method's prep time carries that one-time cost; returns its seconds."""
    import bpy

    t0 = time.perf_counter()
    _teapot(1)
    _bump_material(pattern, amplitude)
    if bpy.ops.analytic_bump.add_displaced_twin(resolution=1, spacing=0.0) != {"FINISHED"}:
        raise _bootstrap.ScriptError("add_displaced_twin failed")
    seconds = time.perf_counter() - t0
    harness.clear_scene(scene, keep_tag)
    return seconds


# ---------------------------------------------------------------- rendering and measuring


class Renderer:
    """Renders one object alone (the others hidden) and reads back what the render reports."""

    def __init__(self, addon, scene, folder):
        self.addon, self.scene, self.path = addon, scene, os.path.join(folder, "timing.png")
        self.stage, self.stats, self.views = _mod(addon, "studio.stage"), render_stats, _mod(addon, "compare.views")
        self.stats.enable(scene)

    def render(self, objects: list, ob, before=None, keep=None) -> tuple[float, dict]:
        """Seconds and stats of a render of ``ob`` alone; ``keep``: a path to copy the picture to."""
        seconds = harness.render_alone(self.addon, self.scene, objects, ob, self.path, before)["wall"]
        if keep is not None:
            shutil.copyfile(self.path, keep)
        return seconds, self.stats.read(self.path)


def _all_objects(scene, studio_tag):
    return [ob for ob in scene.objects if not ob.get(studio_tag) and ob.type == "MESH"]


def time_methods(methods, renderer, scene, studio_tag, repeat, progress, label, engine="CYCLES", keep_dir=None) -> dict:
    """Round-robin renders (bench/harness.py): a warm-up pass, then ``repeat`` passes; {id:
    {first_s, times, stats}} (and ``picture``: the last render's copy in ``keep_dir``, when given)."""
    objects = _all_objects(scene, studio_tag)
    by_id = {m.id: m for m in methods}

    def measure(mid, rep):
        m = by_id[mid]
        progress(f"{label} · {mid}{' (EEVEE)' if engine != 'CYCLES' else ''} · "
                 f"{harness.pass_name(rep, repeat, 'first render', 'render')}")
        keep = os.path.join(keep_dir, f"{mid}.png") if keep_dir is not None and rep == repeat else None
        return renderer.render(objects, m.ob, m.before_render, keep=keep) + (keep,)

    warm, timed = harness.round_robin(by_id, repeat, measure)
    out = {}
    for mid, passes in timed.items():
        out[mid] = {"first_s": warm[mid][0], "times": [p[0] for p in passes], "stats": [p[1] for p in passes]}
        if passes and passes[-1][2] is not None:
            out[mid]["picture"] = passes[-1][2]
    return out


def _geometry_key(m: Method):
    """Methods with the same key have the same geometry, hence the same id view: the uniform
    twins of one resolution, shaded by the mesh or analytically (one Geometry Nodes displacement);
    Cycles' displacement at one dicing rate, with or without the bump of the residual (the bump
    changes the shading, not the diced surface)."""
    if m.family == "twin" and "resolution" in m.extra:
        return ("twin", m.extra["resolution"])
    if m.family == "cycles":
        return ("cycles", m.pixel_size)
    return ("own", m.id)


def measure_method(addon, m: Method, scene, studio_tag, size, id_views: dict):
    """(angle stats, nan pixels, coverage alpha) of ``m`` from its data views; ``id_views``
    caches the id view per geometry key."""
    views, run, sync = _mod(addon, "compare.views"), _mod(addon, "compare.run"), _mod(addon, "bump.sync")
    if m.before_render is not None:
        m.before_render()
    hidden = [o for o in _all_objects(scene, studio_tag) if o is not m.ob]
    objects, ids = {m.id: m.ob}, (m.id,)
    key = _geometry_key(m)
    if key not in id_views:
        id_views[key] = views.render_view(scene, objects, "id", hidden=hidden, methods=ids)
    id_view = id_views[key]
    normal_view = views.render_view(scene, objects, "normal", hidden=hidden, methods=ids)
    hs = sync.height_settings(m.owner)
    measured = run.measure(hs, objects, id_view, normal_view, size, methods=ids)
    entry = measured["methods"][m.id]
    return entry["angle_deg"], entry["nan_pixels"], id_view[..., 3]


# ---------------------------------------------------------------- the run


def main(argv=None) -> int:
    p = parser()
    args = p.parse_args(_bootstrap.script_args() if argv is None else argv)
    if args.scene is not None and args.merge is not None:
        p.error("--scene measures one part and --merge joins parts: give one of them")
    o = _options(args)
    if args.scene is not None and args.scene != SHADING and args.scene not in o["scenes"]:
        p.error(f"--scene {args.scene[0]}:{args.scene[1]:g} is not one of this run's scenes "
                f"({' '.join(f'{pt}:{a:g}' for pt, a in o['scenes'])}; see --scenes, --quick)")
    x, y, w, h = o["crop"]
    if w < 1 or h < 1 or x + w > o["width"] or y + h > o["height"]:
        p.error(f"--crop {x} {y} {w} {h} is not a window inside the {o['width']}x{o['height']} frame")
    if args.merge is None:
        _need_flip()
    if args.scene is None:
        _need_matplotlib()
    out_dir = _bootstrap.output_dir(args.out)
    if args.merge is not None:
        return merge(args.merge, out_dir)
    started = time.perf_counter()
    studio = Studio(o)
    if studio.unknown_methods:
        p.error(f"--methods: no method {', '.join(studio.unknown_methods)} in this run "
                f"(its methods: {' '.join(m.id for m in plan_methods(o, studio.addon))})")
    core_tm, report = trade_measures, _mod(studio.addon, "compare.report")
    if args.scene is None:
        scenes, shading = list(enumerate(o["scenes"])), bool(o["shading_patterns"])
    elif args.scene == SHADING:
        scenes, shading = [], bool(o["shading_patterns"])
    else:
        scenes, shading = [(o["scenes"].index(args.scene), args.scene)], False
    per_scene = len(studio.available) * (1 + (o["repeat"] + 1) + 1) + 1 + len(REFERENCE_SEEDS) + 1
    eevee_steps = (len(studio.eevee_methods) * (o["repeat"] + 1) + 4
                   if o["eevee"] and any(i == 0 for i, _ in scenes) else 0)
    total = len(scenes) * per_scene + eevee_steps + (len(o["shading_patterns"]) * (1 + 3 * (o["repeat"] + 1))
                                                      if shading else 0) + 2
    progress = Progress(total)
    parts = [studio.measure_scene(pattern, amplitude, o, progress, eevee=o["eevee"] and index == 0, out_dir=out_dir)
             for index, (pattern, amplitude) in scenes]
    shading_rows = studio.shading_cost(o, progress) if shading else []
    duration = time.perf_counter() - started
    result = {**studio.meta(o, duration), "scenes": [part["scene"] for part in parts],
              "eevee_note": next((part["eevee_note"] for part in parts if part["eevee_note"]), ""),
              "rows": [r for part in parts for r in part["rows"]],
              "unavailable": [u for part in parts for u in part["unavailable"]], "shading_cost": shading_rows}
    if args.scene is not None:
        progress(f"writing {PART_FILE}")
        result["part"] = SHADING if args.scene == SHADING else scenes[0][0]
        _write_json(os.path.join(out_dir, PART_FILE), result, report)
        progress(f"done in {_mmss(duration)} ({duration:.0f} s)")
        return 0
    progress("writing trade.json, trade.md, trade.png")
    write_results(out_dir, result, core_tm, report)
    progress(f"done in {_mmss(duration)} ({duration:.0f} s)")
    print(markdown(result))
    return 0


class Studio:
    """The trade's scene (frame, camera, light: the comparison's) and the measuring of its
    parts: one scene of methods, or the shading-cost table."""

    def __init__(self, o):
        self.addon = addon = _bootstrap.enable_addon()
        import bpy

        self.stage, self.engines = _mod(addon, "studio.stage"), _mod(addon, "studio.engines")
        self.core_tm = trade_measures
        self.views = _mod(addon, "compare.views")
        bpy.ops.wm.read_homefile(use_empty=True)
        self.scene = scene = bpy.context.scene
        self.stage.set_output(scene, o["width"], o["height"])
        harness.use_crop(scene, self.core_tm.crop_border((o["width"], o["height"]), o["crop"]))
        self.engines.use_cycles_cpu(scene, samples=o["samples"])
        self.engines.use_standard_view(scene)
        probe = _teapot(2)
        self.stage.add_camera(scene, [probe], azimuth_deg=AZIMUTH_DEG, elevation_deg=ELEVATION_DEG, margin=o["camera_margin"])
        self.stage.add_lights(scene)
        self.size = _mod(addon, "bump.twin").teapot_parameters(probe.data)["size"]
        bpy.data.objects.remove(probe)
        self.unknown_methods = sorted(set(o["methods"] or ()) - {m.id for m in plan_methods(o, addon)})
        self.available = [m for m in selected_methods(o, addon) if m.available]
        self.eevee_methods = [m for m in self.available if m.family in EEVEE_FAMILIES]
        self.folder = tempfile.mkdtemp(prefix="analytic_bump_trade_")
        self.renderer = Renderer(addon, scene, self.folder)

    def measure_scene(self, pattern, amplitude, o, progress, eevee, out_dir) -> dict:
        """Every method on one scene: {rows, unavailable, scene, eevee_note} (EEVEE's bump rows
        too when ``eevee``: the first scene of a run)."""
        import bpy

        addon, scene, stage, core_tm, renderer = self.addon, self.scene, self.stage, self.core_tm, self.renderer
        label = f"{pattern.title()} {amplitude:g}"
        methods = selected_methods(o, addon)
        unavailable = [{"method": m.id, "pattern": pattern, "amplitude": amplitude, "reason": m.reason}
                       for m in methods if not m.available]
        methods = [m for m in methods if m.available]
        progress(f"{label} · building the height groups (once per pattern)")
        groups_s = warm_groups(addon, scene, pattern, amplitude, stage.STUDIO_TAG)
        builds = {}
        for m in methods:
            progress(f"{label} · {m.id} · building")
            builds[m.id] = build_method(addon, m, scene, pattern, amplitude, o)
        timed = time_methods(methods, renderer, scene, stage.STUDIO_TAG, o["repeat"], progress, label,
                             keep_dir=self.folder)
        depsgraph = bpy.context.evaluated_depsgraph_get()
        run = _mod(addon, "compare.run")
        measured, id_views = {}, {}
        for m in methods:
            progress(f"{label} · {m.id} · data views (ids, normals)")
            measured[m.id] = measure_method(addon, m, scene, stage.STUDIO_TAG, self.size, id_views)
        # the finest uniform twin's geometry, the mesh-shaded one where it is measured (the same id view)
        twins = [m for m in methods if m.family == "twin" and m.id.startswith("twin_uniform_")]
        reference = max(twins, key=lambda m: (m.extra["resolution"], not m.id.endswith("_analytic"))) if twins else None
        ref_alpha = measured[reference.id][2] if reference else None
        flip = self.image_errors(methods, timed, o, progress, label, out_dir, pattern, amplitude)
        rows = []
        for m in methods:
            t = timed[m.id]
            render_s = harness.median(t["times"])
            angles, nan_px, alpha = measured[m.id]
            tris = run.triangle_count(m.ob, depsgraph)
            row = {
                "method": m.id, "engine": "CYCLES", "pattern": pattern, "amplitude": amplitude,
                "render_s": render_s,
                "prep_s": builds[m.id] + max(t["first_s"] - render_s, 0.0),
                "build_s": builds[m.id], "first_render_s": t["first_s"],
                "peak_mib": harness.median([s["peak_mib"] for s in t["stats"]]),
                "sync_s": harness.median([s["sync_s"] for s in t["stats"]]),
                "triangles": self.diced_triangles(m) if m.family == "cycles" else tris,
                "triangles_source": f"estimated by Cycles' dicing rule from the {tris:,}-triangle base mesh in the "
                                    f"{o['width']}x{o['height']} frame (bench/trade_measures.py: diced_triangles; Cycles "
                                    "reports no diced count)" if m.family == "cycles" else "evaluated mesh",
                "flip": flip["rows"][m.id]["mean"], "flip_p95": flip["rows"][m.id]["p95"],
                "angle_deg": angles, "nan_pixels": nan_px,
                "silhouette_px": core_tm.silhouette_px(alpha, ref_alpha) if ref_alpha is not None else None,
                "teapot_px": int(core_tm.coverage_mask(alpha).sum()),
            }
            rows.append(row)
        _mark_pareto(core_tm, rows)
        eevee_note, eevee_scene = "", {}
        if eevee and self.eevee_methods:
            eevee_rows, eevee_note, eevee_scene = self.eevee_rows(methods, builds, rows, o, progress, label, pattern,
                                                                  amplitude, out_dir)
            rows += eevee_rows
        harness.clear_scene(scene, stage.STUDIO_TAG)
        return {"rows": rows, "unavailable": unavailable, "eevee_note": eevee_note,
                "scene": {"pattern": pattern, "amplitude": amplitude,
                          "reference": reference.id if reference else None, "groups_s": groups_s,
                          "flip_reference": flip["reference"], "flip_reference_samples": o["reference_samples"],
                          "flip_reference_noise": flip["noise"], "flip_image": flip["image"], **eevee_scene}}

    def diced_triangles(self, m) -> int:
        """Cycles' diced triangles of ``m``'s base mesh by its rule, at ``m``'s dicing rate."""
        import numpy as np

        camera = _mod(self.addon, "bump.twin_plan").planner_camera(self.scene)
        mesh = m.ob.data
        co = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", co)
        world = np.array(m.ob.matrix_world)
        points = co.reshape(-1, 3) @ world[:3, :3].T + world[:3, 3]
        faces = [tuple(poly.vertices) for poly in mesh.polygons]
        return self.core_tm.diced_triangles(points, faces, camera.world_to_camera, camera.focal_px, m.pixel_size)

    def image_errors(self, methods, timed, o, progress, label, out_dir, pattern, amplitude, engine="CYCLES",
                     failed=()) -> dict:
        """ꟻLIP of each method's last timed render against the reference (the finest analytic
        twin at ``reference_samples``, rendered by ``engine``; a method of ``failed`` is never the
        reference); a second reference with another seed gives the reference's own noise (EEVEE
        has no seed: one reference, noise None).  Writes one picture of the error
        maps into ``out_dir``.  {rows, reference, noise, image}."""
        import flip_evaluator

        twins = [m for m in methods if m.family == "twin" and m.id.startswith("twin_uniform_") and m.id not in failed]
        finest = max((m.extra["resolution"] for m in twins), default=None)
        candidates = [m for m in twins if m.extra["resolution"] == finest]
        reference = next((m for m in candidates if m.id.endswith("_analytic")), candidates[0] if candidates else None)
        if reference is None:
            return {"rows": {m.id: {"mean": None, "p95": None} for m in methods}, "reference": None,
                    "noise": None, "image": None}
        scene, objects = self.scene, _all_objects(self.scene, self.stage.STUDIO_TAG)
        saved = scene.cycles.samples, scene.cycles.seed, scene.eevee.taa_render_samples
        refs = []
        try:
            # EEVEE has no seed (a second reference would be the first again, at minutes a render here)
            for seed in REFERENCE_SEEDS if engine == "CYCLES" else REFERENCE_SEEDS[:1]:
                progress(f"{label} · ꟻLIP reference: {reference.id}, {o['reference_samples']} samples, seed {seed}")
                scene.cycles.samples, scene.cycles.seed = o["reference_samples"], seed
                scene.eevee.taa_render_samples = o["reference_samples"]
                path = os.path.join(self.folder, f"reference_{engine.lower()}_{seed}.png")
                self.renderer.render(objects, reference.ob, reference.before_render, keep=path)
                refs.append(self._srgb(path))
        finally:
            scene.cycles.samples, scene.cycles.seed, scene.eevee.taa_render_samples = saved

        def error_map(test):
            return flip_evaluator.evaluate(refs[0], test, FLIP_MODE, applyMagma=False)[0][..., 0]

        progress(f"{label} · ꟻLIP of every method")
        maps = {m.id: error_map(self._srgb(timed[m.id]["picture"])) for m in methods}
        noise = error_map(refs[1]) if len(refs) > 1 else None
        name = f"flip_{pattern.lower()}_{amplitude:g}{'' if engine == 'CYCLES' else '_' + engine.lower()}.png"
        _flip_picture(os.path.join(out_dir, name), refs[0], maps, noise,
                      f"{label}: ꟻLIP against {reference.id} ({engine})")
        return {"rows": {k: self.core_tm.image_error_stats(e) for k, e in maps.items()}, "reference": reference.id,
                "noise": None if noise is None else {"flip": self.core_tm.image_error_stats(noise)["mean"],
                                                     "flip_p95": self.core_tm.image_error_stats(noise)["p95"]},
                "image": name}

    def eevee_rows(self, methods, builds, cycles_rows, o, progress, label, pattern, amplitude, out_dir):
        """The bumps and the twins on EEVEE: render time; what a material costs when it first
        appears (its first render minus a render of the empty studio, once EEVEE itself has
        started: the shaders' compile and the object's draw) and what a second render saves
        (first minus the median of the later ones: the compile where EEVEE keeps the shaders);
        ꟻLIP against the finest analytic twin on EEVEE at ``reference_samples``.  The
        normal angles and silhouette are the Cycles rows' (the same node graph on the same mesh:
        EEVEE data views would compile every material again).  (rows, note, scene figures)."""
        scene, engines = self.scene, self.engines
        ee = [m for m in methods if m.family in EEVEE_FAMILIES]
        folder = os.path.join(self.folder, "eevee")
        os.makedirs(folder, exist_ok=True)
        engines.use_eevee(scene, samples=o["samples"])
        try:
            empty = []  # the first starts EEVEE and compiles the world's shader; the second is the baseline
            for k in range(2):
                progress(f"{label} · EEVEE · the empty studio, render {k + 1}/2")
                with self.views.hide_render(_all_objects(scene, self.stage.STUDIO_TAG)):
                    t0 = time.perf_counter()
                    self.stage.render_still(scene, os.path.join(folder, "empty.png"))
                    empty.append(time.perf_counter() - t0)
            start_s, empty_s = empty
            timed = time_methods(ee, self.renderer, scene, self.stage.STUDIO_TAG, o["repeat"], progress, label,
                                 engine="EEVEE", keep_dir=folder)
            magenta = {m.id: _magenta_px(self._srgb(timed[m.id]["picture"])) for m in ee}
            failed = {k for k, px in magenta.items() if px}
            flip = self.image_errors(ee, timed, o, progress, f"{label} · EEVEE", out_dir, pattern, amplitude,
                                     engine="EEVEE", failed=failed)
        except RuntimeError as exc:
            return [], f"EEVEE could not render here: {str(exc).strip().splitlines()[0]}", {}
        finally:
            engines.use_cycles_cpu(scene, samples=o["samples"])
        by_id = {r["method"]: r for r in cycles_rows}
        rows = []
        for m in ee:
            t, c = timed[m.id], by_id[m.id]
            render_s = harness.median(t["times"])
            rows.append({
                "method": m.id, "engine": "EEVEE", "pattern": pattern, "amplitude": amplitude, "render_s": render_s,
                "prep_s": builds[m.id] + max(t["first_s"] - render_s, 0.0), "build_s": builds[m.id],
                "first_render_s": t["first_s"], "compile_s": max(t["first_s"] - render_s, 0.0),
                "first_over_empty_s": max(t["first_s"] - empty_s, 0.0),
                # EEVEE's Memory stamp is not its GPU memory (it read 1 MiB for any teapot): not reported
                "peak_mib": None, "triangles": c["triangles"], "triangles_source": c["triangles_source"],
                "angle_deg": c["angle_deg"], "silhouette_px": c["silhouette_px"], "teapot_px": c["teapot_px"],
                "angle_source": "the Cycles row's data views (the same node graph on the same mesh)",
                "flip": None if m.id in failed else flip["rows"][m.id]["mean"],
                "flip_p95": None if m.id in failed else flip["rows"][m.id]["p95"],
                "magenta_px": magenta[m.id],
                "failed": (f"EEVEE drew {magenta[m.id]:,} pixels magenta: the material's shader did not compile "
                           "(Blender's log says why, e.g. 'uses too many attributes')") if m.id in failed else "",
            })
        node = next((r for r in rows if r["method"] == "bump_node"), None)
        for r in rows:
            for key in ("compile_s", "first_over_empty_s"):
                r[key.replace("_s", "_vs_bump_node")] = r[key] / node[key] if node and node[key] else None
        failures = "".join(f" {r['method']}: {r['failed']}." for r in rows if r["failed"])
        note = (f"EEVEE ({engines.eevee_id()}, {o['samples']} samples): the bumps and the "
                f"twins of {label}. first over empty s: a material's first render minus a render of the empty "
                f"studio (the shaders' compile and the object's draw: what a viewport user waits for when the "
                f"material first shows on Material Preview); compile s: the first render minus the median of the "
                f"later ones (what EEVEE's shader cache saves on a second render). Two renders of the empty studio "
                f"({start_s:.1f} s, then {empty_s:.1f} s) started EEVEE first. Angles and silhouette: the Cycles "
                f"rows' (the same node graph on the same mesh). ꟻLIP against {flip['reference']} on EEVEE (the finest uniform twin whose shader compiled, "
                "shaded analytically where that one did). "
                "EEVEE reports no peak memory of its own." + failures)
        return rows, note, {"eevee_flip_reference": flip["reference"], "eevee_flip_reference_noise": flip["noise"],
                            "eevee_flip_image": flip["image"], "eevee_start_s": start_s,
                            "eevee_empty_s": empty_s}

    def _srgb(self, path):
        """A render's PNG as ꟻLIP's LDR input: the stored (display-referred sRGB) values in 0..1, RGB."""
        import numpy as np

        return np.ascontiguousarray(self.views.read_image(path)[..., :3], dtype=np.float32)

    def shading_cost(self, o, progress) -> list:
        scene, stage, renderer = self.scene, self.stage, self.renderer

        def render_variant(objects, key):
            seconds, _ = renderer.render(list(objects.values()), objects[key])
            return seconds

        return shading_cost.shading_cost(self.addon, o["shading_patterns"], o["repeat"], o["bump_resolution"],
                                     progress, render_variant, lambda: harness.clear_scene(scene, stage.STUDIO_TAG))

    def meta(self, o, duration) -> dict:
        import bpy

        return {
            "blender": bpy.app.version_string, "machine": _machine(), "duration_s": duration,
            "image": {"width": o["width"], "height": o["height"], "samples": o["samples"], "engine": "CYCLES (CPU)",
                      "threads": self.scene.render.threads},
            "frame": [o["width"], o["height"]], "crop": list(o["crop"]),
            "flip": {"mode": FLIP_MODE, "input": "the render's 8-bit sRGB PNG (Standard view)",
                     "reference_samples": o["reference_samples"], "seeds": list(REFERENCE_SEEDS)},
            "repeat": o["repeat"], "quick": o["quick"], "bump_resolution": o["bump_resolution"],
            "cycles_base_resolution": o["cycles_base"], "camera_margin": o["camera_margin"],
        }


def _magenta_px(rgb) -> int:
    """Pixels of pure magenta in an sRGB render (0..1): what EEVEE draws for a material whose
    shader failed to compile."""
    import numpy as np

    return int(np.all(rgb == np.array([1.0, 0.0, 1.0], dtype=rgb.dtype), axis=-1).sum())


def _flip_picture(path, reference, maps, noise, title):
    """The scene's ꟻLIP error maps side by side (magma, 0..1), with the reference render and the
    reference's own noise (a second seed against the first)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("reference", reference, None)] + [(k, e, e.mean()) for k, e in maps.items()] + \
             ([("reference noise (seed 1 vs 0)", noise, noise.mean())] if noise is not None else [])
    cols = 4
    rows = math.ceil(len(panels) / cols)
    h, w = reference.shape[:2]
    fig, axes = plt.subplots(rows, cols, figsize=(cols * 3.6, rows * 3.6 * h / w + 0.6), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (name, img, mean) in zip(axes.ravel(), panels):
        if mean is None:
            ax.imshow(img)
            ax.set_title(name, fontsize=8)
        else:
            ax.imshow(img, cmap="magma", vmin=0.0, vmax=1.0)
            ax.set_title(f"{name}\nmean {mean:.4f}", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _write_json(path, result, report):
    with open(path, "w") as fh:
        json.dump(report.json_safe(result), fh, indent=2)


def write_results(out_dir, result, core_tm, report):
    """trade.json, trade.md and trade.png of a run (or of merged parts)."""
    _write_json(os.path.join(out_dir, "trade.json"), result, report)
    with open(os.path.join(out_dir, "trade.md"), "w") as fh:
        fh.write(markdown(result))
    plot(os.path.join(out_dir, "trade.png"), result["rows"], core_tm)


# What must agree between the parts of one merged trade (else their figures do not compare).
_SAME_IN_EVERY_PART = ("blender", "image", "frame", "crop", "flip", "repeat", "quick", "bump_resolution",
                       "cycles_base_resolution", "camera_margin")


def merge(folders, out_dir) -> int:
    """--merge: the parts (trade_part.json, one per folder) as one trade, in the run's order
    of scenes, the shading-cost table after them."""
    parts = []
    for folder in folders:
        path = os.path.join(folder, PART_FILE)
        try:
            with open(path) as fh:
                parts.append(json.load(fh))
        except OSError as exc:
            raise _bootstrap.ScriptError(f"--merge: cannot read {path}: {exc.strerror}") from None
        except json.JSONDecodeError as exc:
            raise _bootstrap.ScriptError(f"--merge: {path} is not JSON: {exc.msg} (line {exc.lineno})") from None
        if not isinstance(parts[-1], dict) or "part" not in parts[-1]:
            raise _bootstrap.ScriptError(f"--merge: {path} is not a part written by trade.py --scene")
    keys = [part["part"] for part in parts]
    repeated = sorted({str(k) for k in keys if keys.count(k) > 1})
    if repeated:
        raise _bootstrap.ScriptError(f"--merge: the same part more than once ({', '.join(repeated)})")
    for key in _SAME_IN_EVERY_PART:
        values = {json.dumps(part.get(key), sort_keys=True) for part in parts}
        if len(values) > 1:
            raise _bootstrap.ScriptError(f"--merge: the parts were measured with different {key} "
                                         f"({' / '.join(sorted(values))}): run them alike")
    scene_parts = sorted((p for p in parts if p["part"] != SHADING), key=lambda p: p["part"])
    machines = sorted({part["machine"] for part in parts})
    first = parts[0]
    result = {"blender": first["blender"],
              "machine": machines[0] if len(machines) == 1 else f"{len(machines)} machines: " + "; ".join(machines),
              "duration_s": sum(part["duration_s"] for part in parts),
              **{key: first[key] for key in _SAME_IN_EVERY_PART if key != "blender"},
              "scenes": [s for part in scene_parts for s in part["scenes"]],
              "eevee_note": next((part["eevee_note"] for part in scene_parts if part["eevee_note"]), ""),
              "rows": [r for part in scene_parts for r in part["rows"]],
              "unavailable": [u for part in scene_parts for u in part["unavailable"]],
              "shading_cost": [r for part in parts if part["part"] == SHADING for r in part["shading_cost"]]}
    for folder, part in zip(folders, parts):  # each scene's ꟻLIP picture beside the merged tables
        for sc in part["scenes"]:
            src = os.path.join(folder, sc.get("flip_image") or "")
            if sc.get("flip_image") and os.path.isfile(src) and os.path.abspath(folder) != os.path.abspath(out_dir):
                shutil.copyfile(os.path.join(folder, sc["flip_image"]), os.path.join(out_dir, sc["flip_image"]))
    addon = _bootstrap.enable_addon()
    write_results(out_dir, result, trade_measures, _mod(addon, "compare.report"))
    print(f"merged {len(parts)} parts into {out_dir}: trade.json, trade.md, trade.png")
    return 0


def _mark_pareto(core_tm, rows):
    for r in rows:
        r["pareto_time"] = r["pareto_memory"] = False
    p95 = [r["angle_deg"]["p95"] if r["angle_deg"]["p95"] is not None else math.nan for r in rows]
    for key, flag in (("render_s", "pareto_time"), ("peak_mib", "pareto_memory")):
        cost = [r[key] if r[key] is not None else math.nan for r in rows]
        for i in core_tm.pareto_front(cost, p95):
            rows[i][flag] = True


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu)
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} logical CPUs, {platform.system()} {platform.release()}"


def _f(x, fmt):
    return "—" if x is None else format(x, fmt)


def _noise_sentence(sc) -> str:
    noise = sc.get("flip_reference_noise")
    if not noise:
        return ""
    return (f"ꟻLIP reference: {sc['flip_reference']} at {sc['flip_reference_samples']} samples; its own noise "
            f"(seed 1 against seed 0): mean {noise['flip']:.4f}, p95 {noise['flip_p95']:.3f}. "
            f"Error maps: {sc['flip_image']}.")


def markdown(result) -> str:
    img = result["image"]
    lines = [
        "# The trade: every method side by side",
        "",
        f"Blender {result['blender']}, {img['engine']}, a {result['crop'][2]}×{result['crop'][3]} window at "
        f"({result['crop'][0]}, {result['crop'][1]}) of the {img['width']}×{img['height']} frame (border render: the "
        f"adaptive twin's plan and Cycles' dicing follow the whole frame), {img['samples']} samples; "
        f"{result['machine']}. Renders interleaved round-robin over the methods of a scene, median of "
        f"{result['repeat']} after a warm-up pass. Bump teapots at {result['bump_resolution']} segments, Cycles' "
        f"adaptive displacement diced from a {result['cycles_base_resolution']}-segment base. "
        f"{'Quick run' if result['quick'] else 'Full run'}: {result['duration_s'] / 60:.1f} min.",
        "",
        "Angles: between the rendered shading normal and the float64 exact normal of p + d·n at each teapot "
        "pixel. silhouette px: pixels whose coverage differs from the reference (the finest uniform twin). "
        "peak MiB: Cycles' reported peak render memory (the render's Memory metadata, whole MiB). "
        "prep s: build + (first render − median render). * on the Pareto front of time and p95. "
        f"ꟻLIP: {result['flip']['mode']}-ꟻLIP (flip-evaluator, 67 pixels per degree) of each method's last timed "
        f"render ({result['flip']['input']}) against the finest analytic twin at {result['flip']['reference_samples']} "
        "samples; mean and p95 over the window's pixels (0 = identical, 1 = most different). The reference's own "
        "noise (the same render with another seed) is given per scene: differences below it are not measured. "
        "Cycles rows' triangles: estimated by Cycles' dicing rule (each edge of the base mesh split to the dicing "
        "rate at its depth in the whole frame).",
    ]
    for sc in result["scenes"]:
        rows = [r for r in result["rows"] if r["pattern"] == sc["pattern"] and r["amplitude"] == sc["amplitude"]]
        lines += ["", f"## {sc['pattern'].title()}, amplitude {sc['amplitude']:g}", "",
                  f"Reference silhouette: {sc['reference']}. The pattern's node groups took {sc['groups_s']:.1f} s to "
                  "build once (reused by every method, so not in their prep s). " + _noise_sentence(sc), "",
                  "| method | engine | render s | prep s | peak MiB | triangles | median° | p95° | max° | silhouette px "
                  "| ꟻLIP | ꟻLIP p95 |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            a = r["angle_deg"]
            tri = f"{r['triangles']:,}" + (" (rule)" if r["method"].startswith("cycles_") else "")
            star = " *" if r.get("pareto_time") else ""
            lines.append(f"| {r['method']}{star} | {r['engine']} | {_f(r['render_s'], '.2f')} | {_f(r['prep_s'], '.2f')} | "
                         f"{_f(r['peak_mib'], '.0f')} | {tri} | {_f(a['median'], '.3f')} | {_f(a['p95'], '.2f')} | "
                         f"{_f(a['max'], '.1f')} | {_f(r['silhouette_px'], ',')} | {_f(r.get('flip'), '.4f')} | "
                         f"{_f(r.get('flip_p95'), '.3f')} |")
        missing = [u for u in result["unavailable"] if u["pattern"] == sc["pattern"] and u["amplitude"] == sc["amplitude"]]
        for u in missing:
            lines.append(f"| {u['method']} | — | not available in this build ({u['reason']}) | | | | | | | | | |")
        eevee = [r for r in rows if r["engine"] == "EEVEE"]
        if eevee:
            lines += ["", "EEVEE per material beside the Bump node: its first render over the empty studio's (compile "
                      "and draw) and what a second render saves (first minus median); ꟻLIP against "
                      f"{sc.get('eevee_flip_reference')} on EEVEE"
                      + " (EEVEE has no seed: no noise figure)"
                      + (f"; error maps: {sc['eevee_flip_image']}" if sc.get("eevee_flip_image") else "") + ".", "",
                      "| method (EEVEE) | first over empty s | × Bump node's | compile s | × Bump node's | render s "
                      "| ꟻLIP | ꟻLIP p95 |", "|---|---|---|---|---|---|---|---|"]
            for r in eevee:
                lines.append(f"| {r['method']} | {_f(r.get('first_over_empty_s'), '.1f')} | "
                             f"{_f(r.get('first_over_empty_vs_bump_node'), '.2f')} | {_f(r.get('compile_s'), '.1f')} | "
                             f"{_f(r.get('compile_vs_bump_node'), '.2f')} | {_f(r['render_s'], '.2f')} | "
                             f"{_f(r.get('flip'), '.4f')} | {_f(r.get('flip_p95'), '.3f')} |"
                             + (" shader failed |" if r.get("failed") else ""))
    lines += ["", result["eevee_note"] or (
        "EEVEE: not in this run (--quick leaves it out: its first render compiles the shaders, tens of seconds "
        "per material here). The full run, or --eevee, adds the bumps and the twins on EEVEE for the first scene.")]
    if result["shading_cost"]:
        lines += ["", "## Shading cost per pattern", "",
                  "Render time of one teapot with no bump, the analytic bump (first order, mesh frame) and the Bump "
                  "node on the same height group; overhead over no bump. Interleaved, medians.", "",
                  "| pattern | no bump s | analytic s | Bump node s | analytic overhead | Bump node overhead | ratio |",
                  "|---|---|---|---|---|---|---|"]
        for r in result["shading_cost"]:
            lines.append(f"| {r['pattern'].title()} | {r['none_s']:.2f} | {r['analytic_s']:.2f} | {r['bump_node_s']:.2f} | "
                         f"{r['analytic_overhead_pct']:+.0f}% | {r['bump_node_overhead_pct']:+.0f}% | "
                         f"{_f(r['ratio_to_bump_node'], '.2f')} |")
    lines += ["", "Cycles' adaptive displacement: triangles estimated by its dicing rule (it reports no diced count). "
              "Its dicing time is inside its render s (every render re-syncs the scene).", ""]
    return "\n".join(lines)


def plot(path, rows, core_tm):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in rows if r["engine"] == "CYCLES" and r["angle_deg"]["p95"] is not None and r["render_s"]]
    fig, axes = plt.subplots(1, 3, figsize=(21, 6.5))
    scenes = sorted({(r["pattern"], r["amplitude"]) for r in rows})
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    angle = ("p95 normal error, degrees (below 0.001° drawn at 0.001°)", lambda r: max(r["angle_deg"]["p95"], 1e-3))
    flip = ("mean ꟻLIP against the reference (below 1e-4 drawn at 1e-4)",
            lambda r: max(r["flip"], 1e-4) if r.get("flip") is not None else None)
    for ax, key, xlabel, (ylabel, error) in ((axes[0], "render_s", "render time, s (median)", angle),
                                             (axes[1], "peak_mib", "peak render memory, MiB (Cycles)", angle),
                                             (axes[2], "render_s", "render time, s (median)", flip)):
        for k, sc in enumerate(scenes):
            pts = [r for r in rows if (r["pattern"], r["amplitude"]) == sc and r[key] and error(r) is not None]
            if not pts:
                continue
            col = colours[k % len(colours)]
            x = [r[key] for r in pts]
            y = [error(r) for r in pts]
            ax.scatter(x, y, color=col, s=22, label=f"{sc[0].title()} {sc[1]:g}", zorder=3)
            for r, xi, yi in zip(pts, x, y):
                ax.annotate(r["method"].replace("twin_uniform_", "twin ").replace("analytic_", "a_"),
                            (xi, yi), fontsize=6, xytext=(3, 2), textcoords="offset points", color=col)
            front = core_tm.pareto_front(x, y)
            ax.step([x[i] for i in front], [y[i] for i in front], where="post", color=col, lw=1.2, alpha=0.8, zorder=2)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=8)
    axes[0].set_title("time against normal error (lines: Pareto front per scene)")
    axes[1].set_title("memory against normal error")
    axes[2].set_title("time against image error (ꟻLIP)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    _bootstrap.run(main)
