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

PATTERNS = ("WAVES", "DIMPLES", "SCALES", "TILES", "SCRATCHES", "ROUGH", "EXPRESSION")


def floats(count):
    def parse(text):
        parts = [p for p in text.replace(",", " ").split() if p]
        if len(parts) != count:
            raise _bootstrap.argparse.ArgumentTypeError(f"expected {count} numbers, got {text!r}")
        return tuple(_bootstrap.finite_float(p) for p in parts)

    return parse


def parser():
    p = _bootstrap.ArgumentParser(prog="compare.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="output folder (created)")
    p.add_argument("--pattern", type=str.upper, choices=PATTERNS, default="SCALES", help="height pattern (default SCALES)")
    p.add_argument("--expression", default="", help="d̃(x, y) for --pattern EXPRESSION")
    p.add_argument("--expression-params", default="", help="its named parameters, e.g. 'k=3, a=0.5'")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="a pattern parameter (repeatable), e.g. --param rows=6")
    p.add_argument("--amplitude", type=_bootstrap.finite_float, default=None, help="height amplitude in object units")
    p.add_argument("--matrix", type=floats(4), default=None, metavar="'m0 m1 m2 m3'", help="pattern matrix L, row-major")
    p.add_argument("--offset", type=floats(2), default=None, metavar="'t0 t1'", help="pattern offset t")
    p.add_argument("--period-min", type=floats(2), default=None, metavar="'a c'")
    p.add_argument("--period-max", type=floats(2), default=None, metavar="'b d'")
    p.add_argument("--pole-fade", type=_bootstrap.finite_float, default=None, help="fade width at collapsed edges (0 = off)")
    p.add_argument("--resolution", type=_bootstrap.int_in(1, 256), default=32, help="segments per patch edge of the bump teapots")
    p.add_argument("--twin-resolution", type=_bootstrap.int_in(1, 256), default=None,
                   help="... of the displaced twin (default 128; with --object segments per face edge, default 8)")
    p.add_argument("--size", type=_bootstrap.positive_float, default=1.0, help="teapot scale")
    p.add_argument("--width", type=_bootstrap.int_in(64, 8192), default=1536)
    p.add_argument("--height", type=_bootstrap.int_in(32, 8192), default=320)
    p.add_argument("--samples", type=_bootstrap.int_in(1, 4096), default=32)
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


def height_settings(args, core_height):
    kw = {"pattern": args.pattern}
    for name in ("amplitude", "matrix", "offset", "period_min", "period_max", "pole_fade"):
        value = getattr(args, name)
        if value is not None:
            kw[name] = value
    if args.pattern == "EXPRESSION":
        if not args.expression.strip():
            raise _bootstrap.ScriptError("--pattern EXPRESSION needs --expression")
        kw["expression"] = args.expression
    params = {}
    for item in args.param:
        name, sep, value = item.partition("=")
        if not sep:
            raise _bootstrap.ScriptError(f"--param expects NAME=VALUE, got {item!r}")
        try:
            params[name.strip()] = _bootstrap.finite_float(value)
        except _bootstrap.argparse.ArgumentTypeError as exc:
            raise _bootstrap.ScriptError(f"--param {name.strip()}: {exc}") from None
    kw["params"] = params
    return kw


def main(argv=None) -> int:
    args = parser().parse_args(_bootstrap.script_args() if argv is None else argv)
    blend, template = object_options(args)
    out = _bootstrap.output_dir(args.out)
    addon = _bootstrap.enable_addon()
    _bootstrap.check_settings(parser(), args, addon.core.options, pattern=args.pattern)
    import bpy

    core_height = addon.core.height
    kw = height_settings(args, core_height)
    try:
        if args.pattern == "EXPRESSION" and args.expression_params.strip():
            kw["expression_params"] = addon.core.expr.parse.parse_parameters(args.expression_params)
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
    twin_resolution = args.twin_resolution or (8 if template else 128)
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
