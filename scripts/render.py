"""Render the Bézier teapot with its height pattern: a still, frames of an animation, or the
comparison -- the pipeline tool (a farm can split the work by frame).

    blender -b --python-exit-code 1 -P scripts/render.py -- --out teapot.png --pattern SCALES
    python scripts/render.py --out frames/teapot_####.png --frames 1-24 \\
        --key amplitude=1:0.0,24:0.02                       # with the bpy module
    python scripts/render.py --config shot.json --frames 5   # flags override the file
    python scripts/render.py --blend shot.blend --out frames/####.png --frames 1-24  # a saved file

Every panel setting is a flag (``--pattern --param NAME=VALUE --amplitude --scale --rotation
--shear --matrix --offset --period-min --period-max --pole-fade --expression
--expression-params --frame --bump-model``; ``--tangent-frame`` is the old name of
``--frame``); ``--config FILE`` gives the same as a JSON object whose
keys are the flag names (``{"pattern": "SCALES", "param": {"rows": 6}, "key": {"amplitude":
{"1": 0, "24": 0.02}}}``).  ``--mode`` bump | bump_exact | displacement |
displacement_analytic | compare | bake (the normal and height maps, ``--width`` texels
wide, into the folder --out: docs/bake.md), ``--engine`` cycles | eevee, ``--frames`` N or A-B (one
progress line per frame; '#'s in --out become the zero-padded frame number, else _NNNN is
added).  ``--key NAME=F:V,F:V`` keyframes a setting (NAME may be indexed: ``scale[0]``).
Bad flags or config: one line and exit status 2; other user errors one line and status 1.

``--blend FILE`` renders a saved .blend instead, with its own scene, camera and render settings
(only ``--out`` and ``--frames`` apply; the add-on is neither built nor needed: a saved file of
it renders without it).
"""

import json
import os
import re
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import _bootstrap  # noqa: E402  (sibling module; works under blender -P and python)

MODES = ("bump", "bump_exact", "displacement", "displacement_analytic", "compare", "bake")
ENGINES = ("cycles", "eevee")
_VECTOR_FLAGS = {"scale": 2, "matrix": 4, "offset": 2, "period_min": 2, "period_max": 2}


def frame_range(text):
    m = re.fullmatch(r"\s*(-?\d+)\s*(?:-\s*(-?\d+)\s*)?", str(text))
    if not m:
        raise _bootstrap.argparse.ArgumentTypeError(f"expected N or A-B, got {text!r}")
    a = int(m.group(1))
    b = int(m.group(2)) if m.group(2) is not None else a
    if b < a or b - a > 100000:
        raise _bootstrap.argparse.ArgumentTypeError(f"{text!r} is not a range A-B with A <= B")
    return a, b


def key_spec(text):
    """NAME=F:V,F:V -> (name, index or -1, [(frame, value)])."""
    name, sep, rest = str(text).partition("=")
    m = re.fullmatch(r"\s*([a-z_][a-z0-9_]*)(?:\[(\d)\])?\s*", name)
    if not sep or not m:
        raise _bootstrap.argparse.ArgumentTypeError(f"expected NAME=FRAME:VALUE,..., got {text!r}")
    keys = []
    for item in rest.split(","):
        f, sep, v = item.partition(":")
        try:
            keys.append((int(f), _bootstrap.finite_float(v)))
        except (ValueError, _bootstrap.argparse.ArgumentTypeError):
            raise _bootstrap.argparse.ArgumentTypeError(f"bad key {item!r} in {text!r} (FRAME:VALUE)") from None
    return m.group(1), int(m.group(2)) if m.group(2) is not None else -1, keys


def parser():
    b = _bootstrap
    p = b.ArgumentParser(prog="render.py", description="Render the Bézier teapot with its height pattern.")
    p.add_argument("--config", metavar="FILE.json", help="settings as a JSON object of flag names; flags override it")
    p.add_argument("--out", required=True, help="output PNG (stills, frames) or folder (--mode compare)")
    p.add_argument("--mode", choices=MODES, default="bump", help="what to render (default bump)")
    p.add_argument("--engine", type=str.lower, choices=ENGINES, default="cycles",
                   help="render engine (default cycles, CPU)")
    p.add_argument("--frames", type=frame_range, default=None, metavar="N|A-B", help="render these frames")
    p.add_argument("--key", type=key_spec, action="append", default=[], metavar="NAME=F:V,F:V",
                   help="keyframe a setting (repeatable), e.g. amplitude=1:0,24:0.02")
    p.add_argument("--resolution", type=b.int_in(1, 512), default=16, help="segments per patch edge (default 16)")
    p.add_argument("--twin-resolution", type=b.int_in(1, 512), default=64,
                   help="... of the displaced twin (default 64)")
    p.add_argument("--size", type=b.positive_float, default=1.0, help="teapot scale (default 1)")
    p.add_argument("--samples", type=b.int_in(1, 4096), default=32, help="render samples (default 32)")
    p.add_argument("--width", type=b.int_in(16, 8192), default=640, help="image width in pixels")
    p.add_argument("--height", type=b.int_in(16, 8192), default=480, help="image height in pixels")
    b.source_options().add_height_flags(p, mapping=True)  # the add-on's flags for the height settings
    p.add_argument("--twin-mode", type=str.upper, choices=("UNIFORM", "ADAPTIVE"), default="UNIFORM",
                   help="displacement modes: a uniform twin at --twin-resolution, or one planned for the camera")
    p.add_argument("--pixel-size", type=b.positive_float, default=1.0,
                   help="ADAPTIVE twin: the most its triangles may stray from p + h n on screen, in pixels "
                        "(default 1)")
    p.add_argument("--replan", choices=("each", "union"), default=None,
                   help="ADAPTIVE twin with --frames: plan it for every frame (the default), or once for the "
                        "union of all of them")
    p.add_argument("--frame", "--tangent-frame", dest="frame", type=str.upper, choices=("MESH", "PATCH"),
                   default=None, help="the bump's frame: MESH (interpolated attributes) or PATCH (exact); "
                                      "--tangent-frame is the old name")
    p.add_argument("--bump-model", type=str.upper, choices=("FIRST_ORDER", "EXACT"), default=None,
                   help="the bump model (default FIRST_ORDER; --mode bump_exact is EXACT)")
    p.add_argument("--blend", metavar="FILE.blend", default=None,
                   help="render this saved file's own scene and settings instead (only --out and --frames apply)")
    return p


# Flags that set the height pattern: given without --pattern, they apply to DEFAULT_PATTERN.
PATTERN_FLAGS = ("amplitude", "scale", "rotation", "shear", "matrix", "offset", "period_min", "period_max",
                 "pole_fade", "param", "expression", "expression_params", "frame", "bump_model", "key")
DEFAULT_PATTERN = "SCALES"
# What each mode does not read (a warning each when given).
_TWIN_FLAGS = ("twin_resolution", "twin_mode", "pixel_size", "replan")
IGNORED = {
    "bump": _TWIN_FLAGS,
    "bump_exact": _TWIN_FLAGS,
    "displacement": ("frame", "bump_model"),  # the twin shades with its own normals
    "displacement_analytic": ("frame", "bump_model"),  # the exact model on the patch's frame, always
    "compare": ("engine", "frames", "key", "frame", "bump_model", "twin_mode", "pixel_size", "replan"),
    "bake": ("engine", "frames", "key", "height", *_TWIN_FLAGS),  # the atlas is --width wide, 2:1
}


def config_args(path) -> list[str]:
    """The JSON file as flags (so a config and the same flags are the same run)."""
    try:
        with open(path) as fh:
            data = json.load(fh)
    except OSError as exc:
        _config_error(f"cannot read {path}: {exc.strerror}")
    except json.JSONDecodeError as exc:
        _config_error(f"{path} is not JSON: {exc.msg} (line {exc.lineno})")
    if not isinstance(data, dict):
        _config_error(f"{path} must hold a JSON object of flag names")
    known = {opt[2:].replace("-", "_"): a for a in parser()._actions if a.dest not in ("help", "config")
             for opt in a.option_strings}  # by each of its names: old ones (tangent-frame) too
    argv = []
    for key, value in data.items():
        dest = str(key).replace("-", "_")
        action = known.get(dest)
        if action is None:
            _config_error(f"unknown key {key!r} in {path}")
        flag = action.option_strings[0]
        if dest == "param":
            if not isinstance(value, dict):
                _config_error(f"'param' in {path} must be an object of NAME: VALUE")
            argv += [x for k, v in value.items() for x in (flag, f"{k}={v}")]
        elif dest == "key":
            if not isinstance(value, dict) or not all(isinstance(v, dict) for v in value.values()):
                _config_error(f"'key' in {path} must be an object of NAME: {{FRAME: VALUE}}")
            argv += [x for k, v in value.items()
                     for x in (flag, f"{k}=" + ",".join(f"{f}:{val}" for f, val in v.items()))]
        elif isinstance(value, list):
            argv += [flag, " ".join(str(v) for v in value)]
        elif isinstance(value, (bool, dict)) or value is None:
            _config_error(f"{key!r} in {path}: expected a number, string or list")
        else:
            argv += [flag, str(value)]
    return argv


def _config_error(message):
    sys.stderr.write(f"render.py: error: --config: {message}\n")
    _bootstrap._exit(2)
    raise SystemExit(2)  # not reached


def parse(argv):
    p = parser()
    args = p.parse_args(argv)
    from_file = config_args(args.config) if args.config else []
    if from_file:
        args = p.parse_args(from_file + list(argv))  # flags after the file's: they win
    args.given = _bootstrap.given_flags(p, [*from_file, *argv])  # written, not defaulted: see IGNORED
    return args


def apply_settings(args, ob, addon):
    """The flags into ``ob.analytic_bump`` (via the operator's properties, as the panel does)."""
    s = ob.analytic_bump
    try:
        kw = addon.core.options.height_keywords(args)
    except ValueError as exc:
        raise _bootstrap.ScriptError(str(exc)) from None
    props = addon.bump.properties
    for name, number in kw.pop("params").items():
        prop = props.param_property_name(args.pattern, name)
        if not hasattr(s, prop):
            given = f"{name}={number:g}"
            raise _bootstrap.ScriptError(f"--param {given!r}: {args.pattern.title()} has no parameter {name!r}")
        if s.bl_rna.properties[prop].type == "INT":
            if number != int(number):
                raise _bootstrap.ScriptError(f"--param {name}: expected a whole number, got {number:g}")
            number = int(number)
        kw[prop] = number
    if args.mode == "bump_exact":
        kw["bump_model"] = "EXACT"
    if args.bump_model is not None:
        kw["bump_model"] = args.bump_model
    if args.frame is not None:
        kw["frame"] = args.frame
    return kw


def main(argv=None) -> int:
    argv = _bootstrap.script_args() if argv is None else argv
    args = parse(argv)
    if args.blend is not None:
        return _render_blend(args)
    compare = args.mode == "compare"
    folder = compare or args.mode == "bake"  # bake: <teapot>_normal.png, <teapot>_height.exr there
    out = _bootstrap.output_dir(args.out) if folder else _bootstrap.output_file(args.out, ".png")
    if args.key and args.frames is None:
        parser().error("--key needs --frames (an animation)")
    if args.mode == "bump_exact" and args.bump_model == "FIRST_ORDER":
        parser().error("--bump-model FIRST_ORDER contradicts --mode bump_exact")
    _bootstrap.warn_ignored("render.py", args.given, IGNORED[args.mode], f"by --mode {args.mode}")
    if args.twin_mode != "ADAPTIVE" and args.mode.startswith("displacement"):
        _bootstrap.warn_ignored("render.py", args.given, ("pixel_size",), "without --twin-mode ADAPTIVE")
    if args.pattern is None and args.mode == "bump" and args.given & set(PATTERN_FLAGS):
        sys.stderr.write(f"render.py: warning: no --pattern: {', '.join(sorted(args.given & set(PATTERN_FLAGS)))} "
                         f"set on the default pattern, {DEFAULT_PATTERN}\n")
    if args.pattern is None and (args.mode != "bump" or args.given & set(PATTERN_FLAGS)):
        args.pattern = DEFAULT_PATTERN
    addon = _bootstrap.enable_addon()
    _bootstrap.check_settings(parser(), args, addon.core.options, pattern=args.pattern, rotation_degrees=True)
    import bpy

    studio = addon.studio
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    check_frames(scene, args.frames)
    if bpy.ops.mesh.primitive_bezier_teapot_add(resolution=args.resolution, size=args.size) != {"FINISHED"}:
        raise _bootstrap.ScriptError("could not add the teapot")
    teapot = bpy.context.active_object
    shown = [teapot]
    if args.pattern is None:
        teapot.data.materials.append(addon.bump.twin.plain_material())
    else:
        kw = apply_settings(args, teapot, addon)
        try:
            result = bpy.ops.analytic_bump.add_bump_material(**{k: v for k, v in kw.items() if v is not None})
        except (RuntimeError, TypeError) as exc:
            raise _bootstrap.ScriptError(str(exc).removeprefix("Error: ").strip()) from None
        if result != {"FINISHED"}:
            raise _bootstrap.ScriptError("could not add the bump material")
        s = teapot.analytic_bump
        if args.matrix is not None:
            s.use_raw_matrix = True
        else:
            if args.scale is not None:
                s.scale = args.scale
            if args.rotation is not None:
                s.rotation = args.rotation * 3.141592653589793 / 180.0
            if args.shear is not None:
                s.shear = args.shear
        if s.error:
            raise _bootstrap.ScriptError(s.error)
        if args.mode.startswith("displacement"):
            shown = [_add_twin(args, teapot, scene, studio)]
        for name, index, keys in args.key:
            if name not in s.bl_rna.properties or not s.bl_rna.properties[name].is_animatable:
                raise _bootstrap.ScriptError(f"--key: no animatable setting {name!r}")
            for frame, value in keys:
                if index >= 0:
                    getattr(s, name)[index] = value
                else:
                    setattr(s, name, value)
                s.keyframe_insert(name, index=index, frame=frame)
    if compare:
        return _compare(args, addon, teapot, out)
    if args.mode == "bake":
        return _bake(args, addon, teapot, out)
    if not args.mode.startswith("displacement"):
        _set_up_shot(args, scene, studio, shown)
    frames = range(args.frames[0], args.frames[1] + 1) if args.frames else None
    if frames is None:
        _render(studio, scene, out)
        print(f"wrote {out}")
        return 0
    scene.frame_start, scene.frame_end = frames[0], frames[-1]
    # An adaptive twin is planned for each frame's camera and settings unless asked for the union
    # (planned once at set-up, it would hold for none of them once anything is animated).
    twin = shown[0] if args.mode.startswith("displacement") and args.twin_mode == "ADAPTIVE" else None
    if twin is not None and args.replan == "union":
        _replan(addon, twin, scene, list(frames))
    for i, frame in enumerate(frames):
        t0 = time.perf_counter()
        scene.frame_set(frame)
        if twin is not None and args.replan != "union":
            _replan(addon, twin, scene, None)
        path = frame_path(out, frame)
        _render(studio, scene, path)
        planned = f", adaptive twin {addon.bump.twin_plan.summary(twin)['triangles']:,} triangles" if twin else ""
        print(f"frame {frame} ({i + 1}/{len(frames)}): wrote {path} in {time.perf_counter() - t0:.2f} s{planned}",
              flush=True)
    return 0


def _set_up_shot(args, scene, studio, shown):
    studio.stage.set_output(scene, args.width, args.height)
    if args.engine == "eevee":
        studio.engines.use_eevee(scene, samples=args.samples)
    else:
        studio.engines.use_cycles_cpu(scene, samples=args.samples)
    studio.engines.use_standard_view(scene)
    studio.stage.add_camera(scene, shown)
    studio.stage.add_lights(scene)


def _add_twin(args, teapot, scene, studio):
    """The displaced twin in the teapot's place (the camera first: an adaptive twin is planned
    for it); the teapot itself is hidden from the render."""
    import bpy

    _set_up_shot(args, scene, studio, [teapot])
    if args.replan and args.twin_mode != "ADAPTIVE":
        raise _bootstrap.ScriptError("--replan needs --twin-mode ADAPTIVE")
    shading = "ANALYTIC" if args.mode == "displacement_analytic" else "MESH"
    kw = dict(resolution=args.twin_resolution, spacing=0.0, shading=shading)
    if args.twin_mode == "ADAPTIVE":
        kw.update(resolution_mode="ADAPTIVE", pixel_size=args.pixel_size)
    bpy.context.view_layer.objects.active = teapot
    try:
        bpy.ops.analytic_bump.add_displaced_twin(**kw)
    except (RuntimeError, TypeError) as exc:
        raise _bootstrap.ScriptError(str(exc).removeprefix("Error: ").strip()) from None
    teapot.hide_render = True
    return next(o for o in bpy.data.objects if o.analytic_bump.source == teapot)


def _replan(addon, twin, scene, frames):
    replan = getattr(addon.bump.twin, "replan", None)
    if replan is None:
        raise _bootstrap.ScriptError("this build of the add-on cannot re-plan adaptive twins")
    try:
        replan(twin, scene, frames)
    except ValueError as exc:
        raise _bootstrap.ScriptError(str(exc)) from None


def frame_path(out: str, frame: int) -> str:
    head, tail = os.path.split(out)
    m = re.search(r"#+", tail)
    if m:
        return os.path.join(head, tail[:m.start()] + f"{frame:0{len(m.group())}d}" + tail[m.end():])
    stem, ext = os.path.splitext(tail)
    return os.path.join(head, f"{stem}_{frame:04d}{ext}")


def _render(studio, scene, path):
    try:
        studio.stage.render_still(scene, path)
    except RuntimeError as exc:
        raise _bootstrap.ScriptError(f"{scene.render.engine} cannot render here: "
                                     f"{str(exc).strip().splitlines()[-1]}") from None


def _compare(args, addon, teapot, out):
    settings = addon.bump.sync.height_settings(teapot)
    options = addon.compare.run.Options(out_dir=out, settings=settings, resolution=args.resolution,
                                        twin_resolution=args.twin_resolution, size=args.size,
                                        width=args.width, height=args.height, samples=args.samples)
    try:
        metrics = addon.compare.run.run(options)
    except (ValueError, MemoryError, OSError) as exc:
        raise _bootstrap.ScriptError(str(exc)) from None
    print(addon.compare.report.table(metrics))
    return 0


def check_frames(scene, frames):
    """--frames within the frames a Blender scene can be set to (frame_set would clamp silently)."""
    if frames is None:
        return
    prop = scene.bl_rna.properties["frame_current"]
    if frames[0] < prop.hard_min or frames[1] > prop.hard_max:
        span = f"{frames[0]}" if frames[0] == frames[1] else f"{frames[0]}-{frames[1]}"
        raise _bootstrap.ScriptError(f"--frames {span}: Blender's frames run from {prop.hard_min} to {prop.hard_max}")


def _render_blend(args) -> int:
    """--blend FILE: the file's own scene, camera and settings, each frame to a PNG."""
    p = parser()
    own = {"help", "out", "frames", "blend"}
    given = [a.option_strings[0] for a in p._actions
             if a.option_strings and a.dest not in own and getattr(args, a.dest) != a.default]
    if given:
        p.error(f"--blend renders the file's own scene and settings: {', '.join(given)} cannot be combined with it")
    blend = os.path.abspath(args.blend)
    if not os.path.isfile(blend):
        raise _bootstrap.ScriptError(f"--blend {blend}: no such file")
    out = _bootstrap.output_file(args.out, ".png")
    bpy = _bootstrap.import_bpy()
    try:
        bpy.ops.wm.open_mainfile(filepath=blend, load_ui=False)
    except RuntimeError as exc:
        raise _bootstrap.ScriptError(f"--blend {blend}: {str(exc).strip().splitlines()[-1]}") from None
    scene = bpy.context.scene
    if scene.camera is None:
        raise _bootstrap.ScriptError(f"--blend {blend}: its scene {scene.name!r} has no camera")
    check_frames(scene, args.frames)
    scene.render.image_settings.file_format = "PNG"
    frames = range(args.frames[0], args.frames[1] + 1) if args.frames else [scene.frame_current]
    for i, frame in enumerate(frames):
        t0 = time.perf_counter()
        scene.frame_set(frame)
        path = frame_path(out, frame) if args.frames else out
        scene.render.filepath = path
        try:
            bpy.ops.render.render(write_still=True, scene=scene.name)
        except RuntimeError as exc:
            raise _bootstrap.ScriptError(f"{scene.render.engine} cannot render here: "
                                         f"{str(exc).strip().splitlines()[-1]}") from None
        print(f"frame {frame} ({i + 1}/{len(frames)}): wrote {path} in {time.perf_counter() - t0:.2f} s", flush=True)
    return 0


def _bake(args, addon, teapot, out):
    """--mode bake: the normal map (tangent space) and the height map, --width texels wide."""
    try:
        paths = addon.bump.bake.bake(teapot, args.width, out, samples=args.samples)
    except (ValueError, RuntimeError, OSError) as exc:
        raise _bootstrap.ScriptError(str(exc)) from None
    for path in paths.values():
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    _bootstrap.run(main)
