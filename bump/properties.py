# SPDX-License-Identifier: GPL-3.0-or-later
"""bpy property definitions of the height settings, shared by the settings PropertyGroup and the
operators (so both offer the same names, ranges and defaults, taken from core.height)."""

from __future__ import annotations

import bpy

from ..core import height, options, patterns

EXPRESSION = "EXPRESSION"
_DEFAULTS = height.HeightSettings()


def pattern_items():
    items = [(p.id, p.label, p.description) for p in patterns.LIBRARY.values()]
    items.append((EXPRESSION, "Expression", "Your own expression in x, y (coordinates in B) and named parameters"))
    return items


param_property_name = options.param_property_name  # e.g. ``scales_rows``


def pattern_param_properties():
    """(property name, pattern id, Param) for every library pattern parameter."""
    for p in patterns.LIBRARY.values():
        for param in p.params:
            yield param_property_name(p.id, param.name), p.id, param


STRUCTURE_PROPERTY_NAMES = ("pattern", "expression", "expression_params")  # change the groups


def _limits(name: str) -> dict:
    """The soft limits of a setting from ``core.options``: the sliders stop there, but there is
    no hard limit (Blender would clamp a value beyond it silently); the settings and the
    operators refuse what is outside ``core.options`` instead (``bump.guard``)."""
    option = options.OPTIONS[name]
    if option.integer:
        return {"soft_min": int(option.min), "soft_max": int(option.max)}
    return {"soft_min": option.min, "soft_max": option.max}


def annotations(update=None, value_update=None, offset_update=None, guard=None) -> dict:
    """The height-setting properties as class annotations.  ``update`` is called when a
    property in ``STRUCTURE_PROPERTY_NAMES`` changes (the node groups may change),
    ``value_update`` (default ``update``) when a value changes (only socket values move),
    ``offset_update`` (default ``value_update``) when t changes.  ``guard(name, callback)``,
    if given, wraps each numeric property's callback (``bump.guard``: a value outside
    ``core.options`` is refused).  No hard limits: see ``_limits``."""
    def kw(callback, name=None):
        if guard is not None and name is not None:
            callback = guard(name, callback)
        return {"update": callback} if callback else {}

    value_cb = value_update or update
    offset_cb = offset_update or value_cb
    ann = {
        "pattern": bpy.props.EnumProperty(name="Pattern", items=pattern_items(), default=_DEFAULTS.pattern,
                                          description="Height pattern d̃", **kw(update)),
        "expression": bpy.props.StringProperty(
            name="Expression", default=_DEFAULTS.expression or "0.5*sin(2*pi*x)*cos(2*pi*y)",
            description="d̃(x, y) for the Expression pattern, e.g. 0.5*sin(2*pi*x)*cos(4*pi*y)", **kw(update)),
        "expression_params": bpy.props.StringProperty(
            name="Parameters", default="", description="Named parameters of the expression, e.g. 'k=3, a=0.5' (a name the expression uses goes here)",
            **kw(update)),
        "amplitude": bpy.props.FloatProperty(
            name="Amplitude", default=_DEFAULTS.amplitude, soft_min=-1.0, soft_max=1.0, precision=4,
            step=0.1, subtype="DISTANCE",
            description=f"d = amplitude · d̃(f(q(u, v))), in object units; within "
                        f"{options.OPTIONS['amplitude'].range_text}", **kw(value_cb, "amplitude")),
        "matrix": bpy.props.FloatVectorProperty(
            name="Matrix L", size=4, default=_DEFAULTS.matrix, soft_min=-64, soft_max=64,
            description="q(u, v) = L (u, v) + t; L row-major (m0 m1 / m2 m3). Larger entries: finer pattern",
            **kw(value_cb, "matrix")),
        "offset": bpy.props.FloatVectorProperty(
            name="Offset t", size=2, default=_DEFAULTS.offset, precision=4,
            description="q(u, v) = L (u, v) + t. Stored in float32 (about 7 digits): the panel wraps it into "
                        "one period when you edit it, so the fraction is kept", **kw(offset_cb, "offset")),
        "period_min": bpy.props.FloatVectorProperty(
            name="Period Min", size=2, default=_DEFAULTS.period_min, **_limits("period_min"),
            description="Corner (a, c) of the period rectangle B", **kw(value_cb, "period_min")),
        "period_max": bpy.props.FloatVectorProperty(
            name="Period Max", size=2, default=_DEFAULTS.period_max, **_limits("period_max"),
            description="Corner (b, d) of the period rectangle B", **kw(value_cb, "period_max")),
        "pole_fade": bpy.props.FloatProperty(
            name="Pole Fade", default=_DEFAULTS.pole_fade, **_limits("pole_fade"), precision=3, subtype="FACTOR",
            description="Fade d to 0 within this parameter distance of a collapsed patch edge (knob top, bottom "
                        "centre), identically for bump and displacement; 0 = off", **kw(value_cb, "pole_fade")),
    }
    for prop_name, _pid, param in pattern_param_properties():
        if param.integer:
            ann[prop_name] = bpy.props.IntProperty(
                name=param.label, default=int(round(param.default)), **_limits(prop_name),
                description=param.description, **kw(value_cb, prop_name))
        else:
            unit = {"subtype": "FACTOR"} if (param.min, param.max) == (0.0, 1.0) else {}
            ann[prop_name] = bpy.props.FloatProperty(
                name=param.label, default=param.default, **_limits(prop_name),
                description=param.description, **unit, **kw(value_cb, prop_name))
    return ann


HEIGHT_PROPERTY_NAMES = tuple(annotations().keys())

# How the bump shades (nodes.bump_group models; bump.material frames), on the settings and on
# add_bump_material.
SHADING_PROPERTY_NAMES = ("bump_model", "frame")
BUMP_MODEL_ITEMS = (
    ("FIRST_ORDER", "First Order", "The classic bump formula: drops the term d·Dn (fastest)"),
    ("EXACT", "Exact", "The exact normal of p + d·n: keeps d·Dn, from the mesh's dn_du, dn_dv"),
)
FRAME_ITEMS = (
    ("MESH", "Mesh (fast)", "The mesh's interpolated tangents and normal"),
    ("PATCH", "Patch (exact)", "The patch's own frame at each shading point, from its control points"),
)


def shading_annotations(update=None) -> dict:
    """``bump_model`` and ``frame`` as class annotations; ``update`` is called on change."""
    kw = {"update": update} if update else {}
    return {
        "bump_model": bpy.props.EnumProperty(
            name="Bump Model", items=BUMP_MODEL_ITEMS, default="FIRST_ORDER",
            description="How the bump normal is computed from the height", **kw),
        "frame": bpy.props.EnumProperty(
            name="Frame", items=FRAME_ITEMS, default="MESH",
            description="Where the bump's tangent frame (p_u, p_v, n, and n_u, n_v) comes from", **kw),
    }


def copy_shading_properties(source, target) -> None:
    for name in SHADING_PROPERTY_NAMES:
        if hasattr(source, name) and getattr(target, name) != getattr(source, name):
            setattr(target, name, getattr(source, name))
VALUE_PROPERTY_NAMES = tuple(n for n in HEIGHT_PROPERTY_NAMES if n not in STRUCTURE_PROPERTY_NAMES)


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


def plain_value(value):
    """A property's value as plain Python: a tuple for a vector, else the value itself."""
    return tuple(value) if hasattr(value, "__len__") and not isinstance(value, str) else value


def copy_height_properties(source, target) -> None:
    for name in HEIGHT_PROPERTY_NAMES:
        value = getattr(source, name)
        if hasattr(value, "__len__") and not isinstance(value, str):
            value = tuple(value)
        if getattr(target, name) != value:
            setattr(target, name, value)


def draw_pattern_properties(layout, owner) -> None:
    """Pattern, its parameters and the amplitude (the Height Pattern panel's top)."""
    layout.prop(owner, "pattern")
    if owner.pattern == EXPRESSION:
        layout.prop(owner, "expression", text="d̃")
        layout.prop(owner, "expression_params")
    else:
        for prop, pid, _param in pattern_param_properties():
            if pid == owner.pattern:
                layout.prop(owner, prop)
    layout.prop(owner, "amplitude")


def draw_matrix(layout, owner) -> None:
    col = layout.column(align=True)
    col.label(text="q(u, v) = L (u, v) + t")
    for first in (0, 2):
        row = col.row(align=True)
        row.prop(owner, "matrix", index=first, text=f"m{first}")
        row.prop(owner, "matrix", index=first + 1, text=f"m{first + 1}")


def draw_period_properties(layout, owner) -> None:
    """t, B and the pole fade (the Mapping sub-panel)."""
    layout.prop(owner, "offset")
    col = layout.column(align=True)
    col.prop(owner, "period_min")
    col.prop(owner, "period_max")
    layout.prop(owner, "pole_fade")


def draw_height_properties(layout, owner) -> None:
    """The height settings, drawn for the operator redo panel (raw L, as scripts pass it)."""
    draw_pattern_properties(layout, owner)
    draw_matrix(layout, owner)
    draw_period_properties(layout, owner)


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
