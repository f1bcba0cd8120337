# SPDX-License-Identifier: GPL-3.0-or-later
"""bpy property definitions of the height settings, shared by the settings PropertyGroup and the
operators (so both offer the same names, ranges and defaults, taken from core.height)."""

from __future__ import annotations

import bpy

from ..core import height, patterns

EXPRESSION = "EXPRESSION"
_DEFAULTS = height.HeightSettings()


def pattern_items():
    items = [(p.id, p.label, p.description) for p in patterns.LIBRARY.values()]
    items.append((EXPRESSION, "Expression", "Your own expression in x, y (coordinates in B) and named parameters"))
    return items


def param_property_name(pattern_id: str, param_name: str) -> str:
    """Operator/settings property of a pattern parameter, e.g. ``scales_rows``."""
    return f"{pattern_id.lower()}_{param_name}"


def pattern_param_properties():
    """(property name, pattern id, Param) for every library pattern parameter."""
    for p in patterns.LIBRARY.values():
        for param in p.params:
            yield param_property_name(p.id, param.name), p.id, param


def annotations(update=None) -> dict:
    """The height-setting properties as class annotations; ``update`` is called on change."""
    kw = {"update": update} if update else {}
    ann = {
        "pattern": bpy.props.EnumProperty(name="Pattern", items=pattern_items(), default=_DEFAULTS.pattern,
                                          description="Height pattern d̃", **kw),
        "expression": bpy.props.StringProperty(
            name="Expression", default=_DEFAULTS.expression or "0.5*sin(2*pi*x)*cos(2*pi*y)",
            description="d̃(x, y) for the Expression pattern, e.g. 0.5*sin(2*pi*x)*cos(4*pi*y)", **kw),
        "expression_params": bpy.props.StringProperty(
            name="Parameters", default="", description="Named parameters of the expression, e.g. 'k=3, a=0.5'", **kw),
        "amplitude": bpy.props.FloatProperty(
            name="Amplitude", default=_DEFAULTS.amplitude, soft_min=-1.0, soft_max=1.0, precision=4,
            step=0.1, description="d = amplitude · d̃(f(q(u, v))), in object units", **kw),
        "matrix": bpy.props.FloatVectorProperty(
            name="Matrix L", size=4, default=_DEFAULTS.matrix, soft_min=-64, soft_max=64,
            description="q(u, v) = L (u, v) + t; L row-major (m0 m1 / m2 m3). Larger entries: finer pattern", **kw),
        "offset": bpy.props.FloatVectorProperty(
            name="Offset t", size=2, default=_DEFAULTS.offset, description="q(u, v) = L (u, v) + t", **kw),
        "period_min": bpy.props.FloatVectorProperty(
            name="Period Min", size=2, default=_DEFAULTS.period_min, description="Corner (a, c) of the period rectangle B", **kw),
        "period_max": bpy.props.FloatVectorProperty(
            name="Period Max", size=2, default=_DEFAULTS.period_max, description="Corner (b, d) of the period rectangle B", **kw),
        "pole_fade": bpy.props.FloatProperty(
            name="Pole Fade", default=_DEFAULTS.pole_fade, min=0.0, max=1.0, precision=3,
            description="Fade d to 0 within this parameter distance of a collapsed patch edge (knob top, bottom "
                        "centre), identically for bump and displacement; 0 = off", **kw),
    }
    for prop_name, _pid, param in pattern_param_properties():
        if param.integer:
            ann[prop_name] = bpy.props.IntProperty(
                name=param.label, default=int(round(param.default)), min=int(param.min), max=int(param.max),
                description=param.description, **kw)
        else:
            ann[prop_name] = bpy.props.FloatProperty(
                name=param.label, default=param.default, min=param.min, max=param.max,
                description=param.description, **kw)
    return ann


HEIGHT_PROPERTY_NAMES = tuple(annotations().keys())


def to_height_settings(owner) -> height.HeightSettings:
    """A core.height.HeightSettings from any object carrying the annotations above."""
    pid = owner.pattern
    params = {}
    if pid != EXPRESSION:
        params = {param.name: float(getattr(owner, prop)) for prop, p, param in pattern_param_properties() if p == pid}
    expression_params = {}
    if pid == EXPRESSION and owner.expression_params.strip():
        from ..core.expr.parse import parse_parameters

        expression_params = parse_parameters(owner.expression_params)
    return height.HeightSettings(
        pattern=pid, expression=owner.expression if pid == EXPRESSION else "",
        expression_params=expression_params, amplitude=float(owner.amplitude), matrix=tuple(owner.matrix),
        offset=tuple(owner.offset), period_min=tuple(owner.period_min), period_max=tuple(owner.period_max),
        pole_fade=float(owner.pole_fade), params=params)


def copy_height_properties(source, target) -> None:
    for name in HEIGHT_PROPERTY_NAMES:
        value = getattr(source, name)
        if hasattr(value, "__len__") and not isinstance(value, str):
            value = tuple(value)
        if getattr(target, name) != value:
            setattr(target, name, value)


def draw_height_properties(layout, owner) -> None:
    """The height settings, drawn for the operator redo panel and the sidebar."""
    layout.prop(owner, "pattern")
    if owner.pattern == EXPRESSION:
        layout.prop(owner, "expression", text="d̃")
        layout.prop(owner, "expression_params")
    else:
        for prop, pid, _param in pattern_param_properties():
            if pid == owner.pattern:
                layout.prop(owner, prop)
    layout.prop(owner, "amplitude")
    col = layout.column(align=True)
    col.label(text="q(u, v) = L (u, v) + t")
    row = col.row(align=True)
    row.prop(owner, "matrix", index=0, text="m0")
    row.prop(owner, "matrix", index=1, text="m1")
    row = col.row(align=True)
    row.prop(owner, "matrix", index=2, text="m2")
    row.prop(owner, "matrix", index=3, text="m3")
    col.prop(owner, "offset")
    col = layout.column(align=True)
    col.prop(owner, "period_min")
    col.prop(owner, "period_max")
    layout.prop(owner, "pole_fade")


def set_from_height_settings(owner, hs: height.HeightSettings) -> None:
    """The inverse of ``to_height_settings``: write a core HeightSettings into ``owner``."""
    owner.pattern = hs.pattern
    owner.expression = hs.expression or owner.expression
    owner.expression_params = ", ".join(f"{k}={v!r}" for k, v in hs.expression_params.items())
    owner.amplitude = hs.amplitude
    owner.matrix = tuple(hs.matrix)
    owner.offset = tuple(hs.offset)
    owner.period_min = tuple(hs.period_min)
    owner.period_max = tuple(hs.period_max)
    owner.pole_fade = hs.pole_fade
    for prop, pid, param in pattern_param_properties():
        if pid == hs.pattern and param.name in hs.params:
            value = hs.params[param.name]
            setattr(owner, prop, int(round(value)) if param.integer else float(value))
