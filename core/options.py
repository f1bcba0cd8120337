# SPDX-License-Identifier: GPL-3.0-or-later
"""Every numeric setting a user can give, once: its name (the property on
``Object.analytic_bump`` and on the operators), its label, how many numbers, the range it is
accepted in, and its command-line flag with the older names kept as aliases.  Here too: the
pattern ids (``PATTERN_IDS``), the comparison's numbers and their defaults
(``COMPARISON_OPTIONS``), and the scripts' flags for the height settings, declared and mapped
onto ``core.height.HeightSettings`` keywords once (``add_height_flags``, ``height_keywords``).

The settings (``bump.properties``), ``add_bump_material`` and the scripts (``scripts/render.py``,
``scripts/compare.py``) all check values here, so an entry point never accepts what another
refuses.  A value outside its range, NaN or ±inf, is refused with a message (``check``), never
clamped: the panel's sliders stop at the soft limits, which are only a guide.  docs/settings.md
says what each entry point does with a refusal.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

from . import height, mapping, patterns

SHEAR_LIMIT = 1e3  # |Shear| (beyond it, an L is held as its raw matrix: bump.mapping)
FLOAT32_MAX = 3.4028234663852886e38
OFFSET_LIMIT = 1e30  # |t|
ROTATION_LIMIT = 1e4  # |Rotation| in radians: beyond it cos/sin of a float32 angle are noise


@dataclass(frozen=True)
class Option:
    """One numeric setting: ``size`` numbers, each in [min, max]."""

    name: str
    label: str
    min: float
    max: float
    size: int = 1
    integer: bool = False
    flag: str = ""  # its command-line flag ("" = none), e.g. "--amplitude"
    aliases: tuple = ()  # older flags that still work
    default: float | None = None  # where the option has one of its own (the comparison's)

    def check(self, value):
        """``value`` as a float, an int or a tuple of ``size`` floats; ValueError saying what is
        wrong (NaN, ±inf, out of range, the wrong count) otherwise."""
        if self.size > 1:
            try:
                values = tuple(value)
            except TypeError:
                raise ValueError(f"{self.label} must be {self.size} numbers, got {value!r}") from None
            if len(values) != self.size:
                raise ValueError(f"{self.label} must be {self.size} numbers, got {len(values)}")
            return tuple(self._one(v, f"{self.label}[{i}]") for i, v in enumerate(values))
        return self._one(value, self.label)

    def _one(self, value, where):
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{where} must be a number, got {value!r}") from None
        if abs(number) >= FLOAT32_MAX:  # Blender stores ±inf given to a float property as this
            number = math.copysign(math.inf, number)
        if not math.isfinite(number):
            raise ValueError(f"{where} must be a finite number, got {number!r}")
        if not self.min <= number <= self.max:
            raise ValueError(f"{where} = {number:g} is outside [{self.min:g}, {self.max:g}]")
        if self.integer:
            if number != int(number):
                raise ValueError(f"{where} must be a whole number, got {number:g}")
            return int(number)
        return number

    @property
    def range_text(self) -> str:
        return f"[{self.min:g}, {self.max:g}]"


_C = height.COORDINATE_LIMIT
HEIGHT_OPTIONS = (
    Option("amplitude", "Amplitude", -height.AMPLITUDE_LIMIT, height.AMPLITUDE_LIMIT, flag="--amplitude"),
    Option("matrix", "Matrix L", -_C, _C, size=4, flag="--matrix"),
    # t is wrapped into one period (bump.mapping.wrap_offset), so any size means something; the
    # bound only tells an ±inf (which Blender stores as ±3.4e38, the float32 maximum) from a number
    Option("offset", "Offset t", -OFFSET_LIMIT, OFFSET_LIMIT, size=2, flag="--offset"),
    Option("period_min", "Period Min", -_C, _C, size=2, flag="--period-min"),
    Option("period_max", "Period Max", -_C, _C, size=2, flag="--period-max"),
    Option("pole_fade", "Pole Fade", 0.0, 1.0, flag="--pole-fade"),
)
MAPPING_OPTIONS = (
    Option("scale", "Scale", -_C, _C, size=2, flag="--scale"),
    Option("rotation", "Rotation", -ROTATION_LIMIT, ROTATION_LIMIT, flag="--rotation"),
    Option("shear", "Shear", -SHEAR_LIMIT, SHEAR_LIMIT, flag="--shear"),
)


# The teapot (mesh.primitive_bezier_teapot_add, the scripts' --size): any positive size up to
# one at which float32 vertex positions are still far from overflowing.
SIZE_LIMIT = 1e6
TEAPOT_OPTIONS = (
    Option("size", "Size", 0.0, SIZE_LIMIT, flag="--size"),
)


# Every pattern a user can pick: the library's, then the user's own expression.
EXPRESSION = "EXPRESSION"
PATTERN_IDS = (*patterns.LIBRARY, EXPRESSION)
DEFAULT_PATTERN = "SCALES"  # what pattern flags given without a pattern apply to

# The comparison (analytic_bump.compare, compare.run.Options, scripts/compare.py): its numbers,
# each with its default and range.
COMPARISON_OPTIONS = (
    Option("resolution", "Bump Resolution", 1, 256, integer=True, flag="--resolution", default=32),
    Option("twin_resolution", "Twin Resolution", 1, 256, integer=True, flag="--twin-resolution", default=128),
    Option("width", "Width", 64, 8192, integer=True, flag="--width", default=1536),  # six teapots, 256 px each
    Option("height", "Height", 32, 8192, integer=True, flag="--height", default=320),
    Option("samples", "Samples", 1, 4096, integer=True, flag="--samples", default=32),
)
COMPARISON = {o.name: o for o in COMPARISON_OPTIONS}
OBJECT_TWIN_RESOLUTION = 8  # the twin of a user's mesh in the comparison: segments per face edge


def param_property_name(pattern_id: str, param_name: str) -> str:
    """Settings/operator property of a pattern parameter, e.g. ``scales_rows``."""
    return f"{pattern_id.lower()}_{param_name}"


def param_options() -> tuple:
    """An Option per library pattern parameter (set with ``--param NAME=VALUE``)."""
    return tuple(Option(param_property_name(p.id, param.name), f"{p.label} {param.label}", param.min, param.max,
                        integer=param.integer)
                 for p in patterns.LIBRARY.values() for param in p.params)


OPTIONS = {o.name: o for o in (*HEIGHT_OPTIONS, *MAPPING_OPTIONS, *param_options())}  # the settings'


def check_mapping(scale=(1.0, 1.0), rotation=0.0, shear=0.0) -> tuple:
    """L composed of Scale, Rotation and Shear (each checked), or ValueError when that L leaves
    the range of the matrix (Scale and Shear each within theirs can still make too large an L)."""
    scale, rotation, shear = (OPTIONS[n].check(v) for n, v in zip(("scale", "rotation", "shear"),
                                                                 (scale, rotation, shear)))
    try:
        return OPTIONS["matrix"].check(mapping.compose(scale[0], scale[1], rotation, shear))
    except ValueError as exc:
        where = str(exc).removeprefix("Matrix L").replace(" is outside", ", outside")
        raise ValueError(f"Scale, Rotation and Shear would make L{where}") from None


def check_size(size) -> float:
    """The teapot's Size: positive (0 refused), at most ``SIZE_LIMIT``."""
    size = TEAPOT_OPTIONS[0].check(size)
    if size <= 0.0:
        raise ValueError(f"Size must be positive, got {size:g}")
    return size


def check(name: str, value):
    """``OPTIONS[name].check(value)``; a name with no Option passes through unchecked."""
    option = OPTIONS.get(name)
    return value if option is None else option.check(value)


# -- the scripts' flags ---------------------------------------------------------------------------

def finite_number(text) -> float:
    """argparse type: a finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def numbers(count: int):
    """argparse type: ``count`` finite numbers separated by spaces or commas."""
    def parse(text):
        parts = [p for p in str(text).replace(",", " ").split() if p]
        if len(parts) != count:
            raise argparse.ArgumentTypeError(f"expected {count} numbers, got {text!r}")
        return tuple(finite_number(p) for p in parts)

    return parse


def whole_number_in(lo: int, hi: int):
    """argparse type: a whole number in [lo, hi]."""
    def parse(text) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{value} is outside {lo}..{hi}")
        return value

    return parse


def add_comparison_flag(parser, name: str, default=None, **kw) -> None:
    """``COMPARISON[name]``'s flag on ``parser``, in its range, with its default (or ``default``)."""
    option = COMPARISON[name]
    parser.add_argument(option.flag, type=whole_number_in(int(option.min), int(option.max)),
                        default=option.default if default is None else default, **kw)


def add_height_flags(parser, pattern_default=None, mapping: bool = False) -> None:
    """The height settings' flags on ``parser`` (argparse): --pattern (``PATTERN_IDS``, any
    case), --expression, --expression-params, --param NAME=VALUE (repeatable), --amplitude,
    --matrix, --offset, --period-min, --period-max, --pole-fade, and with ``mapping`` --scale,
    --rotation (degrees), --shear.  Values are None where not given (``pattern_default`` for
    --pattern); ``height_keywords`` maps them onto the settings."""
    default = f"default {pattern_default}" if pattern_default else "default: none, plain porcelain; " \
        f"{DEFAULT_PATTERN} for the other modes"
    add = parser.add_argument
    add("--pattern", type=str.upper, choices=PATTERN_IDS, default=pattern_default, help=f"height pattern ({default})")
    add("--expression", default=None, help="d̃(x, y) for --pattern EXPRESSION")
    add("--expression-params", default=None, help="its named parameters, e.g. 'k=3, a=0.5'")
    add("--param", action="append", default=[], metavar="NAME=VALUE",
        help="a pattern parameter (repeatable), e.g. --param rows=6")
    add("--amplitude", type=finite_number, default=None, help="height amplitude in object units")
    if mapping:
        add("--scale", type=numbers(2), default=None, metavar="'su sv'", help="pattern Scale (u, v)")
        add("--rotation", type=finite_number, default=None, help="pattern Rotation in degrees")
        add("--shear", type=finite_number, default=None, help="pattern Shear")
    add("--matrix", type=numbers(4), default=None, metavar="'m0 m1 m2 m3'",
        help="raw pattern matrix L, row-major" + (" (instead of scale/rotation/shear)" if mapping else ""))
    add("--offset", type=numbers(2), default=None, metavar="'t0 t1'", help="pattern offset t")
    add("--period-min", type=numbers(2), default=None, metavar="'a c'")
    add("--period-max", type=numbers(2), default=None, metavar="'b d'")
    add("--pole-fade", type=finite_number, default=None, help="fade width at collapsed edges (0 = off)")


def height_keywords(args) -> dict:
    """The height settings ``add_height_flags``' flags give (``args``: argparse's namespace), as
    keywords of ``core.height.HeightSettings``: 'pattern', each of HEIGHT_OPTIONS given,
    'expression' and 'expression_params' (its text) for an EXPRESSION, 'params' {name: number}
    from --param.  ValueError with a one-line message for an expression pattern without its
    expression or a --param that is not NAME=number."""
    kw = {"pattern": args.pattern}
    for option in HEIGHT_OPTIONS:
        value = getattr(args, option.name)
        if value is not None:
            kw[option.name] = value
    if args.pattern == EXPRESSION:
        if not (args.expression or "").strip():
            raise ValueError("--pattern EXPRESSION needs --expression")
        kw["expression"] = args.expression
        kw["expression_params"] = args.expression_params or ""
    params = {}
    for item in args.param:
        name, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--param expects NAME=VALUE, got {item!r}")
        try:
            params[name.strip()] = finite_number(value)
        except argparse.ArgumentTypeError as exc:
            raise ValueError(f"--param {name.strip()}: {exc}") from None
    kw["params"] = params
    return kw


__all__ = ["Option", "OPTIONS", "HEIGHT_OPTIONS", "MAPPING_OPTIONS", "TEAPOT_OPTIONS", "SHEAR_LIMIT",
           "ROTATION_LIMIT", "SIZE_LIMIT", "check", "check_mapping", "check_size", "param_options",
           "param_property_name", "PATTERN_IDS", "EXPRESSION", "DEFAULT_PATTERN", "COMPARISON_OPTIONS", "COMPARISON",
           "OBJECT_TWIN_RESOLUTION", "add_height_flags", "add_comparison_flag", "height_keywords", "finite_number",
           "numbers", "whole_number_in"]
