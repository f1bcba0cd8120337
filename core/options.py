# SPDX-License-Identifier: GPL-3.0-or-later
"""Every numeric setting a user can give, once: its name (the property on
``Object.analytic_bump`` and on the operators), its label, how many numbers, the range it is
accepted in, and its command-line flag with the older names kept as aliases.

The settings (``bump.properties``), ``add_bump_material`` and the scripts (``scripts/render.py``,
``scripts/compare.py``) all check values here, so an entry point never accepts what another
refuses.  A value outside its range, NaN or ±inf, is refused with a message (``check``), never
clamped: the panel's sliders stop at the soft limits, which are only a guide.  docs/settings.md
says what each entry point does with a refusal.
"""

from __future__ import annotations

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


__all__ = ["Option", "OPTIONS", "HEIGHT_OPTIONS", "MAPPING_OPTIONS", "TEAPOT_OPTIONS", "SHEAR_LIMIT",
           "ROTATION_LIMIT", "SIZE_LIMIT", "check", "check_mapping", "check_size", "param_options",
           "param_property_name"]
