"""The side-by-side comparison: analytic bump (first-order and exact), true displacement (mesh-
and analytically shaded), Blender's Bump node.

    blender -b --python-exit-code 1 -P scripts/compare.py -- --out out/
    python scripts/compare.py --out out/          # with the bpy module

Writes compare.png, error.png and metrics.json into --out, and prints the metrics table and
the seam report.  Bad arguments: a one-line error and exit status 2.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import _bootstrap  # noqa: E402  (sibling module; works under blender -P and python)


def parser():
    options = _bootstrap.source_options()  # the add-on's flags, ranges and defaults
    p = _bootstrap.ArgumentParser(prog="compare.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="output folder (created)")
    options.add_height_flags(p, pattern_default=options.DEFAULT_PATTERN)
    options.add_comparison_flag(p, "resolution", help="segments per patch edge of the bump teapots")
    twin = options.COMPARISON["twin_resolution"].default
    options.add_comparison_flag(p, "twin_resolution", default=0,  # 0: the default for what is compared
                                help=f"... of the displaced twin (default {twin}; with --object segments per "
                                     f"face edge, default {options.OBJECT_TWIN_RESOLUTION})")
    p.add_argument("--size", type=_bootstrap.positive_float, default=1.0, help="teapot scale")
    for name in ("width", "height", "samples"):
        options.add_comparison_flag(p, name)
    p.add_argument("--methods", default=None, metavar="a,b,c",
                   help="which teapots, comma-separated, from bump, bump_exact, displacement, "
                        "displacement_analytic, bump_node, twin_adaptive (default: all)")
    p.add_argument("--object", default=None, metavar="NAME",
                   help="compare on this mesh object of --blend instead of the teapot (prepared first "
                        "if it is not; needs a UV map; without twin_adaptive)")
    p.add_argument("--blend", default=None, metavar="FILE", help="the .blend file --object is in")
    p.add_argument("--model", type=str.upper, choices=("TEAPOT", "TEACUP", "TEASPOON"), default="TEAPOT",
                   help="the patches compared (default TEAPOT; Newell's teacup and teaspoon too)")
    return p


def object_options(args):
    """(blend path or None, object name or '') from --object / --blend; a one-line error (exit 2)
    when one comes without the other or the file is not a readable .blend."""
    if (args.object is None) != (args.blend is None):
        parser().error("--object and --blend go together")
    if args.object is not None and args.model != "TEAPOT":
        parser().error("--model and --object each say what is compared: give one")
    if args.blend is None:
        return None, ""
    path = os.path.abspath(args.blend)
    if not path.lower().endswith(".blend") or not os.path.isfile(path):
        parser().error(f"--blend: not a .blend file: {args.blend}")
    if not args.object.strip():
        parser().error("--object: empty name")
    return path, args.object


def height_settings(args, options, parse_parameters):
    """HeightSettings keywords from the flags (``options.height_keywords``), the expression's
    parameters parsed."""
    try:
        kw = options.height_keywords(args)
    except ValueError as exc:
        raise _bootstrap.ScriptError(str(exc)) from None
    text = kw.pop("expression_params", "")
    if text.strip():
        kw["expression_params"] = parse_parameters(text)
    return kw


def main(argv=None) -> int:
    args = parser().parse_args(_bootstrap.script_args() if argv is None else argv)
    blend, template = object_options(args)
    out = _bootstrap.output_dir(args.out)
    addon = _bootstrap.enable_addon()
    _bootstrap.check_settings(parser(), args, addon.core.options, pattern=args.pattern)
    import bpy

    core_height = addon.core.height
    try:
        kw = height_settings(args, addon.core.options, addon.core.expr.parse.parse_parameters)
        settings = core_height.HeightSettings(**kw)
        settings.validate()
        settings.pattern_obj()
    except ValueError as exc:
        raise _bootstrap.ScriptError(str(exc)) from None
    warning = addon.core.seams.period_warning(settings)
    if warning:
        print(f"compare.py: warning: {warning}", file=sys.stderr)
    methods = addon.compare.scene.OBJECT_METHODS if template else addon.compare.scene.METHODS
    if args.methods is not None:
        try:
            methods = addon.compare.scene.check_methods(args.methods)
        except ValueError as exc:
            parser().error(f"--methods: {exc}")
    if blend is None:
        bpy.ops.wm.read_homefile(use_empty=True)
    else:
        try:
            bpy.ops.wm.open_mainfile(filepath=blend, load_ui=False)
        except RuntimeError as exc:
            raise _bootstrap.ScriptError(f"--blend {args.blend}: {str(exc).strip().splitlines()[-1]}") from None
    options = addon.core.options
    twin_resolution = args.twin_resolution or (options.OBJECT_TWIN_RESOLUTION if template
                                                else options.COMPARISON["twin_resolution"].default)
    options = addon.compare.run.Options(out_dir=out, settings=settings, resolution=args.resolution,
                                        twin_resolution=twin_resolution, size=args.size,
                                        width=args.width, height=args.height, samples=args.samples,
                                        methods=methods, template=template,
                                        patch_set=None if args.model == "TEAPOT" else addon.core.tea_set.patch_set(args.model))
    try:
        metrics = addon.compare.run.run(options)
    except (ValueError, MemoryError) as exc:
        raise _bootstrap.ScriptError(str(exc)) from None
    print(addon.compare.report.table(metrics))
    for line in metrics.get("seams", {}).get("summary", []):  # the teapot's patch edges
        print(line)
    print(f"wrote {', '.join(os.path.join(out, f) for f in addon.compare.run.FILES)}")
    return 0


if __name__ == "__main__":
    _bootstrap.run(main)
