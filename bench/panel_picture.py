"""Draw the add-on's 3D View sidebar panels ("Analytic Bump" tab) into a picture, as the panels'
own code draws them for a freshly added teapot with a bump material (the README's panel.png).

    python bench/panel_picture.py [--out docs/images/panel.png] [--width 320] [--scale 2] [--twin adaptive]
    blender -b --factory-startup --python-exit-code 1 -P bench/panel_picture.py -- --out docs/images/panel.png

Headless Blender has no window, so nothing can be screenshot.  Instead the scene is built with the
add-on's own operators (installed from its zip, as the other scripts do), and each registered
sidebar panel of the add-on is drawn the way Blender draws it: ``poll()`` asked, ``bl_parent_id``
and registration order followed, DEFAULT_CLOSED panels shown closed, and the panel's own
``draw_header``/``draw_header_preset``/``draw`` called with a recording stand-in for
``self.layout``.  Every ``prop()`` is looked up in RNA (the property's UI name, type, subtype,
enum item names and its current value), every ``operator()`` gets the operator's own label and
poll, every ``menu()`` the menu's label.  The recorded layout is then drawn with matplotlib in
the running Blender's theme colours and roundness, at Blender's sizes (a 20 px unit at scale 1),
in DejaVu Sans (Blender's Inter ships as WOFF2, which matplotlib cannot read).  The picture is
not pixel-exact and icons are stand-in glyphs; its order, words and values are the panels' own.
Layout calls the recorder does not know are drawn as a grey placeholder naming the call and
listed on stderr, so a new kind of call never stops the script.

``--width`` is the sidebar's width in Blender's pixels at scale 1, tab strip included; the PNG
is ``--scale`` times that wide (two sidebars side by side with ``--twin``: the teapot selected,
then its displaced twin, adaptive by default so that its own sub-panel shows).  ``--outline``
prints what was recorded as text.

A panel whose draw raises is drawn up to the failing call (as Blender does), and the script then
exits 1 with a one-line error.
"""

from __future__ import annotations

import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(os.path.dirname(HERE), "scripts")]  # bench/, and scripts/ for _bootstrap

import _bootstrap  # noqa: E402

CATEGORY = "Analytic Bump"
DEFAULT_OUT = os.path.join(_bootstrap.REPO, "docs", "images", "panel.png")


# ---------------------------------------------------------------------------------------------
# Recording: a stand-in for bpy.types.UILayout
# ---------------------------------------------------------------------------------------------

# Layout flags that sub-layouts and items take from their layout when they are created
# (Blender copies them the same way: setting one later changes only what comes after).
_INHERITED = {"active": True, "alert": False, "enabled": True, "use_property_split": False,
              "use_property_decorate": True, "emboss": "NORMAL", "scale_x": 1.0, "scale_y": 1.0}
_OWN = {"alignment": "EXPAND", "operator_context": "INVOKE_DEFAULT", "activate_init": False,
        "active_default": False, "ui_units_x": 0.0, "ui_units_y": 0.0}


class OperatorProperties:
    """What ``layout.operator()`` returns: any property may be set (and read back)."""

    def __init__(self, idname):
        object.__setattr__(self, "_idname", idname)
        object.__setattr__(self, "_values", {})

    def __setattr__(self, name, value):
        self._values[name] = value

    def __getattr__(self, name):
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(name) from None


def _tolerant(method):
    """A recorder method whose own reading of RNA fails records a placeholder, never raises
    (a wrong argument from the panel still raises, as it does in Blender)."""
    import functools
    import inspect

    signature = inspect.signature(method)

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        signature.bind(self, *args, **kwargs)  # the panel's own mistake: a TypeError, as in Blender
        try:
            return method(self, *args, **kwargs)
        except Exception as exc:  # noqa: BLE001
            name = method.__name__
            self.unknown.append(f"{name} ({_one_line(exc)})")
            self._add("unknown", call=name, text=f"{name}: {_one_line(exc)}")
            return OperatorProperties(name) if name == "operator" else None

    return wrapper


class Item:
    """One recorded button (label, field, button, menu, separator, unknown call)."""

    def __init__(self, kind, flags, **info):
        self.kind = kind
        self.flags = flags
        self.info = info

    def __repr__(self):
        return f"Item({self.kind}, {self.info})"


class Layout:
    """Records what a panel draws.  Sub-layouts and items keep the order of the calls."""

    def __init__(self, kind, parent=None, **info):
        d = self.__dict__
        d["kind"] = kind
        d["info"] = info
        d["children"] = []
        d["unknown"] = parent.unknown if parent is not None else []  # names of calls drawn as placeholders
        flags = {k: getattr(parent, k) for k in _INHERITED} if parent is not None else dict(_INHERITED)
        d.update(flags)
        d.update(_OWN)
        d["align"] = bool(info.get("align", False))

    # attributes --------------------------------------------------------------------------
    def __setattr__(self, name, value):
        self.__dict__[name] = value  # a flag Blender does not have is kept too (and ignored)

    def _flags(self):
        return {k: self.__dict__[k] for k in _INHERITED} | {"alignment": self.alignment}

    def _add(self, kind, **info):
        if self.info.get("heading") and not self.__dict__.get("_heading_given"):
            info["heading"] = self.info["heading"]  # Blender puts a heading beside the first item
            self.__dict__["_heading_given"] = True
        item = Item(kind, self._flags(), **info)
        self.children.append(item)
        return item

    def _sub(self, kind, **info):
        sub = Layout(kind, self, **info)
        self.children.append(sub)
        return sub

    # sub-layouts -------------------------------------------------------------------------
    def row(self, align=False, heading="", heading_ctxt="", translate=True, **_more):
        return self._sub("row", align=align, heading=heading)

    def column(self, align=False, heading="", heading_ctxt="", translate=True, **_more):
        return self._sub("column", align=align, heading=heading)

    def box(self, **_more):
        return self._sub("box")

    def split(self, factor=0.0, align=False, **_more):
        return self._sub("split", factor=factor, align=align)

    def column_flow(self, columns=0, align=False, **_more):
        return self._sub("column", align=align)

    def grid_flow(self, row_major=False, columns=0, even_columns=False, even_rows=False, align=False, **_more):
        return self._sub("grid", align=align, columns=columns, row_major=row_major)

    def panel(self, idname, default_closed=False, **_more):
        sub = self._sub("subpanel", closed=bool(default_closed))
        header = Layout("row", sub)
        sub.info["header"] = header
        if default_closed:
            return header, None
        body = Layout("column", sub)
        sub.info["body"] = body
        return header, body

    @_tolerant
    def panel_prop(self, data, property):
        opened = bool(getattr(data, property, False))
        sub = self._sub("subpanel", closed=not opened)
        header = Layout("row", sub)
        sub.info["header"] = header
        if not opened:
            return header, None
        body = Layout("column", sub)
        sub.info["body"] = body
        return header, body

    def menu_pie(self):
        return self._sub("column")

    # items -------------------------------------------------------------------------------
    def label(self, text="", text_ctxt="", translate=True, icon="NONE", icon_value=0, **_more):
        self._add("label", text=str(text), icon=_icon(icon, icon_value))

    def separator(self, factor=1.0, type="AUTO", **_more):
        self._add("separator", factor=float(factor), line=(type == "LINE"))

    def separator_spacer(self):
        self._add("spacer")

    @_tolerant
    def prop(self, data, property, text=None, text_ctxt="", translate=True, icon="NONE", placeholder="",
             expand=False, slider=False, toggle=-1, icon_only=False, event=False, full_event=False,
             emboss=True, index=-1, icon_value=0, invert_checkbox=False, **_more):
        try:
            field = resolve_prop(data, property, index=index, expand=expand, slider=slider, toggle=toggle,
                                 icon_only=icon_only, invert=invert_checkbox, placeholder=placeholder)
        except Exception as exc:  # noqa: BLE001 (a property this script cannot read: said, not fatal)
            self.unknown.append(f"prop({property!r}): {_one_line(exc)}")
            field = {"kind": "error", "text": f"{property}: {_one_line(exc)}"}
        self._add("prop", field=field, text=text, icon=_icon(icon, icon_value), emboss=bool(emboss))

    @_tolerant
    def prop_enum(self, data, property, value, text=None, text_ctxt="", translate=True, icon="NONE", icon_value=0,
                  **_more):
        field = resolve_prop(data, property)
        name = value
        for ident, item_name, _icon_name in field.get("items", ()):
            if ident == value:
                name = item_name
        selected = value == field.get("ident") or value in field.get("idents", ())
        self._add("button", text=name if text is None else str(text), icon=_icon(icon, icon_value),
                  depressed=selected, style="radio", enabled_by_poll=True)

    @_tolerant
    def prop_menu_enum(self, data, property, text=None, text_ctxt="", translate=True, icon="NONE", **_more):
        field = resolve_prop(data, property)
        self._add("menu", text=field.get("name", property) if text is None else str(text), icon=_icon(icon, 0))

    def prop_with_popover(self, data, property, text=None, panel="", **kw):
        self.prop(data, property, text=text, **{k: v for k, v in kw.items() if k in ("icon", "icon_only")})

    def prop_with_menu(self, data, property, text=None, menu="", **kw):
        self.prop(data, property, text=text, **{k: v for k, v in kw.items() if k in ("icon", "icon_only")})

    @_tolerant
    def operator(self, operator, text=None, text_ctxt="", translate=True, icon="NONE", emboss=True,
                 depress=False, icon_value=0, **_more):
        label, ok, known = operator_label(operator)
        if not known:
            self._add("label", text=f"unknown operator '{operator}'", icon="ERROR", error=True)
            return OperatorProperties(operator)
        self._add("button", text=label if text is None else str(text), icon=_icon(icon, icon_value),
                  depressed=bool(depress), style="tool", enabled_by_poll=ok, emboss=bool(emboss))
        return OperatorProperties(operator)

    @_tolerant
    def menu(self, menu, text=None, text_ctxt="", translate=True, icon="NONE", icon_value=0, **_more):
        cls = getattr(_bpy().types, menu, None)
        label = getattr(cls, "bl_label", menu) if cls is not None else menu
        self._add("menu", text=label if text is None else str(text), icon=_icon(icon, icon_value))

    @_tolerant
    def popover(self, panel, text=None, text_ctxt="", translate=True, icon="NONE", icon_value=0, **_more):
        cls = getattr(_bpy().types, panel, None)
        label = getattr(cls, "bl_label", panel) if cls is not None else panel
        self._add("menu", text=label if text is None else str(text), icon=_icon(icon, icon_value))

    def context_pointer_set(self, name, data):
        pass

    def context_string_set(self, name, value):
        pass

    # anything else: recorded by name, drawn as a placeholder --------------------------------
    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)

        def unknown_call(*args, **kwargs):
            self.unknown.append(name)
            self._add("unknown", call=name, text=_unknown_text(name, args, kwargs))
            return Layout("column", self)  # a throw-away layout: chained calls are recorded nowhere

        return unknown_call


def _unknown_text(name, args, kwargs):
    text = kwargs.get("text")
    if isinstance(text, str) and text:
        return f"{name}: {text}"
    for a in args:
        if isinstance(a, str) and a:
            return f"{name}({a})"
    return name


def _icon(icon, icon_value):
    if icon_value:
        return "CUSTOM"
    return icon if isinstance(icon, str) and icon != "NONE" else None


def _bpy():
    import bpy

    return bpy


# ---------------------------------------------------------------------------------------------
# RNA: the real names and values of what prop() shows
# ---------------------------------------------------------------------------------------------

_ITEM_CHARS = {
    **{s: "XYZW" for s in ("XYZ", "XYZ_LENGTH", "TRANSLATION", "DIRECTION", "VELOCITY", "ACCELERATION",
                           "EULER", "COORDINATES")},
    **{s: "RGBA" for s in ("COLOR", "COLOR_GAMMA")},
    **{s: "WXYZ" for s in ("QUATERNION", "AXISANGLE")},
}


def resolve_prop(data, name, index=-1, expand=False, slider=False, toggle=-1, icon_only=False,
                 invert=False, placeholder=""):
    """What Blender would show for ``prop(data, name)``: a dict with the kind of widget, the
    property's UI name and its current value as text."""
    if data is None:
        return {"kind": "none"}
    rna_struct = getattr(data, "bl_rna", None)
    prop = rna_struct.properties.get(name) if rna_struct is not None else None
    if prop is None:
        struct = getattr(rna_struct, "identifier", type(data).__name__)
        return {"kind": "error", "text": f"property not found: {struct}.{name}"}
    field = {"name": prop.name, "animatable": bool(getattr(prop, "is_animatable", False)),
             "readonly": bool(getattr(prop, "is_readonly", False))}
    value = getattr(data, name)
    kind = prop.type
    if kind == "ENUM":
        items = _enum_items(data, name, prop)
        field["items"] = items
        if prop.is_enum_flag:
            field["idents"] = set(value)
            field["kind"] = "enum_row" if expand else "dropdown"
            field["text"] = ", ".join(n for i, n, _ic in items if i in value)
        else:
            field["ident"] = value
            field["kind"] = "enum_row" if expand else "dropdown"
            field["text"] = _enum_name(data, name, value, items)
            field["icon"] = next((ic for i, _n, ic in items if i == value and ic not in ("NONE", "", 0)), None)
        return field
    if kind == "BOOLEAN":
        values = list(value) if prop.array_length else [value]
        values = [bool(v) != bool(invert) for v in values]
        style = "toggle" if toggle is True or toggle == 1 or icon_only else "checkbox"
        field["icon_only"] = bool(icon_only)
        return _array_or_one(field, prop, index, [{"kind": style, "checked": v} for v in values])
    if kind == "FLOAT" and prop.subtype in ("COLOR", "COLOR_GAMMA") and prop.array_length and index < 0:
        rgba = [float(v) for v in value] + [1.0] * (4 - prop.array_length)
        if prop.subtype == "COLOR":  # scene linear: shown as the display (sRGB) colour
            rgba[:3] = [_srgb(c) for c in rgba[:3]]
        field.update(kind="color", rgba=tuple(min(1.0, max(0.0, c)) for c in rgba))
        return field
    if kind in ("INT", "FLOAT"):
        values = list(value) if prop.array_length else [value]
        slide = bool(slider) or prop.subtype in ("FACTOR", "PERCENTAGE")
        parts = []
        for v in values:
            part = {"kind": "number", "value": format_number(prop, v), "slider": slide}
            if slide:
                lo, hi = prop.soft_min, prop.soft_max
                part["fill"] = 0.0 if hi <= lo else min(1.0, max(0.0, (v - lo) / (hi - lo)))
            parts.append(part)
        return _array_or_one(field, prop, index, parts)
    if kind == "STRING":
        field.update(kind="text", value=str(value), placeholder=placeholder)
        return field
    if kind == "POINTER":
        field.update(kind="text", value=getattr(value, "name", "") if value is not None else "",
                     placeholder=placeholder, search=True)
        return field
    field.update(kind="text", value=f"{len(value)} items" if kind == "COLLECTION" else str(value))
    return field


def _srgb(linear):
    return 12.92 * linear if linear <= 0.0031308 else 1.055 * linear ** (1 / 2.4) - 0.055


def _array_or_one(field, prop, index, parts):
    if prop.array_length and index < 0:
        chars = _ITEM_CHARS.get(prop.subtype, "")
        field.update(kind="array", parts=parts, chars=[chars[i] if i < len(chars) else "" for i in range(len(parts))])
        return field
    field.update(parts[index if prop.array_length else 0])
    return field


def _enum_items(data, name, prop):
    """(identifier, UI name, icon) of every item, also of enums whose items a function makes
    (RNA's static list is then empty or partial: the items are asked of Blender itself)."""
    static = [(i.identifier, i.name, i.icon) for i in prop.enum_items]
    idents = _dynamic_enum_identifiers(data, name, prop.is_enum_flag)
    if not idents:
        return static
    known = {i: (n, ic) for i, n, ic in static}
    bpy = _bpy()
    result = []
    for ident in idents:
        label, icon = known.get(ident, (None, None))
        if label is None:
            try:
                label = bpy.types.UILayout.enum_item_name(data, name, ident)
                icon = bpy.types.UILayout.enum_item_icon(data, name, ident)
            except Exception:  # noqa: BLE001
                label, icon = ident, None
        result.append((ident, label or ident, icon if isinstance(icon, str) else None))
    return result


def _dynamic_enum_identifiers(data, name, is_flag):
    """The identifiers Blender accepts now, from its refusal of a value that is none of them
    (nothing is set: the assignment fails before any change or update)."""
    try:
        setattr(data, name, {"\x01not an item"} if is_flag else "\x01not an item")
    except TypeError as exc:
        text = str(exc)
        if " not found in (" in text:
            inside = text[text.rindex(" not found in (") + len(" not found in ("):text.rindex(")")]
            return [s.strip().strip("'\"") for s in inside.split(",") if s.strip().strip("'\"")]
    except Exception:  # noqa: BLE001 (read-only or other: the static items are all there is)
        pass
    return []


def _enum_name(data, name, value, items):
    for ident, item_name, _icon_name in items:
        if ident == value:
            return item_name
    try:
        return _bpy().types.UILayout.enum_item_name(data, name, value) or str(value)
    except Exception:  # noqa: BLE001
        return str(value)


# Scene length units that are not ADAPTIVE: (units per metre, suffix).
_LENGTH_UNITS = {"KILOMETERS": (1e-3, " km"), "METERS": (1.0, " m"), "CENTIMETERS": (1e2, " cm"),
                 "MILLIMETERS": (1e3, " mm"), "MICROMETERS": (1e6, " µm"), "MILES": (1 / 1609.344, " mi"),
                 "FEET": (1 / 0.3048, "'"), "INCHES": (1 / 0.0254, '"'), "THOU": (1 / 0.0000254, " thou")}
_PRECISION_MAX = 6  # Blender's UI_PRECISION_FLOAT_MAX


def format_number(prop, value):
    """The value as Blender's field prints it.  Plain floats: the property's precision in
    decimals, more for a small value (up to three significant digits, trailing zeros of the
    extra ones cut).  Units (length, rotation): precision counts significant digits and
    trailing zeros are cut, in the scene's unit system (Blender's unit formatting)."""
    if prop.type == "INT":
        return f"{int(value)}{'%' if prop.subtype == 'PERCENTAGE' else ''}"
    value = float(value)
    precision = min(_PRECISION_MAX, max(0, int(getattr(prop, "precision", 3))))
    scene = _bpy().context.scene
    units = scene.unit_settings if scene is not None else None
    system = units.system if units is not None else "NONE"
    if prop.unit == "ROTATION" and (units is None or units.system_rotation == "DEGREES"):
        return _significant(math.degrees(value), precision) + "°"
    if prop.unit == "LENGTH" and system != "NONE":
        scaled = value * units.scale_length
        if units.length_unit in _LENGTH_UNITS:
            factor, suffix = _LENGTH_UNITS[units.length_unit]
            return _significant(scaled * factor, precision) + suffix
        return _bpy().utils.units.to_string(system, "LENGTH", scaled, precision=precision)
    if value != 0 and abs(value) < 10.0 ** -precision:
        first = -math.floor(math.log10(abs(value)))  # the first significant decimal
        text = f"{value:.{min(_PRECISION_MAX, first + 2)}f}"
        keep = len(text.split(".")[0]) + 1 + min(_PRECISION_MAX, first)
        text = text[:keep] + text[keep:].rstrip("0")
    else:
        text = f"{value:.{precision}f}"
    if prop.subtype == "PERCENTAGE":
        text += "%"
    return text[1:] if text.startswith("-") and float(text.rstrip("%")) == 0 else text


def _significant(value, precision):
    """``precision`` significant digits (at most 6 decimals), trailing zeros cut."""
    digits = 0 if value == 0 else math.floor(math.log10(abs(value))) + 1
    return _cut(value, min(_PRECISION_MAX, max(0, precision - digits)))


def _cut(value, precision):
    text = f"{value:.{precision}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def operator_label(idname):
    """(label, poll, known) of an operator, from its RNA type as bpy.ops has it."""
    bpy = _bpy()
    try:
        module, name = idname.split(".", 1)
        op = getattr(getattr(bpy.ops, module), name)
        label = op.get_rna_type().name
    except (ValueError, AttributeError, KeyError):
        return idname, False, False
    try:
        ok = bool(op.poll())
    except Exception:  # noqa: BLE001 (a poll that needs a window: drawn enabled, as it would be there)
        ok = True
    return label, ok, True


# ---------------------------------------------------------------------------------------------
# Panels: which are shown, in which order, and what they draw
# ---------------------------------------------------------------------------------------------

class PanelRecord:
    def __init__(self, cls, closed, header, preset, body, error=None):
        self.cls = cls
        self.label = getattr(cls, "bl_label", cls.__name__)
        self.closed = closed
        self.header = header
        self.preset = preset
        self.body = body
        self.error = error
        self.hide_header = "HIDE_HEADER" in getattr(cls, "bl_options", set())
        self.children = []


class _PanelSelf:
    """``self`` for a panel's draw: the recording layout, the rest from the panel class."""

    def __init__(self, cls, layout):
        self.__dict__["_cls"] = cls
        self.__dict__["layout"] = layout

    is_popover = False
    use_pin = False

    def __getattr__(self, name):
        return getattr(self._cls, name)


def addon_panels(addon):
    """The add-on's registered panels of the sidebar's Analytic Bump tab, in Blender's order
    (bl_order, then registration order)."""
    bpy = _bpy()
    registered = list(getattr(getattr(addon, "ui", None), "CLASSES", ()))  # the panels register in this order
    found, seen = [], set()
    stack = list(bpy.types.Panel.__subclasses__())
    while stack:
        cls = stack.pop(0)
        stack.extend(cls.__subclasses__())
        if cls in seen or not cls.__module__.startswith(addon.__name__):
            continue
        seen.add(cls)
        if not getattr(cls, "is_registered", False) or "INSTANCED" in getattr(cls, "bl_options", set()):
            continue  # an instanced panel (a modifier's, a popover's) is not in the sidebar's list
        if (getattr(cls, "bl_space_type", "") == "VIEW_3D" and getattr(cls, "bl_region_type", "") == "UI"
                and getattr(cls, "bl_category", "") == CATEGORY) or getattr(cls, "bl_parent_id", ""):
            found.append(cls)

    def order(cls):
        where = registered.index(cls) if cls in registered else len(registered) + found.index(cls)
        return getattr(cls, "bl_order", 0), where

    found.sort(key=order)
    ids = {getattr(c, "bl_idname", c.__name__): c for c in found}
    # a child belongs to the tab through its parent
    return [c for c in found if _root_of(c, ids) is not None]


def _root_of(cls, ids):
    seen = set()
    while getattr(cls, "bl_parent_id", ""):
        if cls in seen:
            return None
        seen.add(cls)
        cls = ids.get(cls.bl_parent_id)
        if cls is None:
            return None
    return cls if getattr(cls, "bl_category", "") == CATEGORY else None


def record_panels(classes, context):
    """Call each shown panel's draw functions; a tree of PanelRecord (top-level panels)."""
    by_id = {getattr(c, "bl_idname", c.__name__): c for c in classes}
    children = {}
    for c in classes:
        children.setdefault(getattr(c, "bl_parent_id", "") or None, []).append(c)

    def one(cls):
        if getattr(cls, "bl_context", "") not in ("", "objectmode"):  # the scene is in Object Mode
            return None
        try:
            if hasattr(cls, "poll") and not cls.poll(context):
                return None
        except Exception as exc:  # noqa: BLE001 (Blender hides a panel whose poll raises)
            return PanelRecord(cls, True, Layout("row"), None, None, error=f"{cls.__name__}.poll: {_one_line(exc)}")
        closed = "DEFAULT_CLOSED" in getattr(cls, "bl_options", set())
        header, preset, body = Layout("row"), None, None
        error = None
        try:
            if hasattr(cls, "draw_header"):
                cls.draw_header(_PanelSelf(cls, header), context)
            if hasattr(cls, "draw_header_preset"):
                preset = Layout("row")
                cls.draw_header_preset(_PanelSelf(cls, preset), context)
            if not closed and hasattr(cls, "draw"):
                body = Layout("column")
                cls.draw(_PanelSelf(cls, body), context)
        except Exception as exc:  # noqa: BLE001 (drawn up to the failing call, as in Blender)
            error = f"{cls.__name__}: {_one_line(exc)}"
        record = PanelRecord(cls, closed, header, preset, body, error)
        if not closed:
            for child in children.get(getattr(cls, "bl_idname", cls.__name__), ()):
                sub = one(child)
                if sub is not None:
                    record.children.append(sub)
        return record

    roots = [c for c in classes if not getattr(c, "bl_parent_id", "") or c.bl_parent_id not in by_id]
    return [r for r in (one(c) for c in roots) if r is not None]


def _one_line(exc):
    return f"{type(exc).__name__}: {exc}".replace("\n", " ")


def panel_errors(records):
    out = []
    for r in records:
        if r.error:
            out.append(r.error)
        out += panel_errors(r.children)
    return out


def unknown_calls(records):
    out = []
    for r in records:
        for layout in (r.header, r.preset, r.body):
            if layout is not None:
                out += layout.unknown
        out += unknown_calls(r.children)
    return out


def outline(records, depth=0):
    """The recorded panels as text, one line per header and button (``--outline``): what the
    picture shows, in the same order."""
    lines = []
    for r in records:
        lines.append(f"{'    ' * depth}{'>' if r.closed else 'v'} {r.label}")
        for tag, layout in (("header", r.header), ("preset", r.preset)):
            if layout is not None and layout.children:
                lines += [f"{'    ' * depth}  {tag}: {line.strip()}" for line in _layout_lines(layout, 0)]
        if r.body is not None:
            lines += _layout_lines(r.body, depth + 1)
        lines += outline(r.children, depth + 1)
    return lines


def _layout_lines(layout, depth):
    pad = "    " * depth
    lines = []
    for c in layout.children:
        if isinstance(c, Layout):
            if c.kind == "subpanel":
                lines.append(f"{pad}{'>' if c.info.get('closed') else 'v'} (layout.panel)")
                for part in ("header", "body"):
                    if c.info.get(part) is not None:
                        lines += _layout_lines(c.info[part], depth + 1)
            else:
                lines += _layout_lines(c, depth)
            continue
        info, alert = c.info, (" (alert)" if c.flags["alert"] else "")
        if c.kind == "label":
            lines.append(f"{pad}{info['text']}{alert}")
        elif c.kind == "button":
            disabled = "" if info.get("enabled_by_poll", True) else " (disabled)"
            lines.append(f"{pad}({info['text'] or info.get('icon') or ''}){disabled}")
        elif c.kind == "menu":
            lines.append(f"{pad}{info['text']} v")
        elif c.kind == "unknown":
            lines.append(f"{pad}[{info['text']}]")
        elif c.kind == "prop" and info["field"].get("kind") != "none":
            lines.append(f"{pad}{_field_text(info)}{alert}")
    return lines


def _field_text(info):
    f = info["field"]
    kind = f.get("kind")
    if kind in ("error", "none"):
        return f.get("text", "")
    name = f["name"] if info["text"] is None else info["text"]
    if kind == "enum_row":
        on = {f.get("ident"), *f.get("idents", ())}
        return f"{name}: " + " | ".join(f"[{n}]" if i in on else n for i, n, _ic in f["items"])
    if kind == "color":
        return f"{name}: " + "#%02x%02x%02x" % tuple(round(255 * c) for c in f["rgba"][:3])
    if kind == "array":
        return f"{name}: " + ", ".join(p.get("value", "x" if p.get("checked") else "-") for p in f["parts"])
    if kind in ("checkbox", "toggle"):
        return f"[{'x' if f['checked'] else ' '}] {name}"
    value = f.get("text", f.get("value", ""))
    return f"{name}: {value}" if name else value


# ---------------------------------------------------------------------------------------------
# Layout: positions in pixels, Blender's sizes (UI_UNIT = 20 px at scale 1)
# ---------------------------------------------------------------------------------------------

# Blender's default dark theme (4.2-5.3): what the picture falls back to where the running
# Blender's theme lacks a colour; ``apply_theme`` replaces them with the theme's own.
THEME = {
    "region": "#303030", "panel": "#3d3d3d", "sub_back": "#383838",
    "tab": "#282828", "tab_active": "#3d3d3d", "text": "#e6e6e6", "text_hi": "#ffffff", "dim": "#9a9a9a",
    "alert_text": "#ff7a7a", "box": "#333333", "box_outline": "#2a2a2a",
    "tool": "#545454", "num": "#545454", "slider_fill": "#4772b3", "radio": "#545454",
    "radio_on": "#4772b3", "option": "#545454", "option_on": "#4772b3", "menu": "#2c2c2c",
    "text_field": "#1d1d1d", "outline": "#262626", "alert_inner": "#7a2a2a", "decorator": "#8c8c8c",
    "unknown": "#4a4a4a", "check": "#ffffff",
}
ROUNDNESS = {"widget": 0.4, "panel": 0.4}


def apply_theme(addon):
    """The colours and roundness of the running Blender's theme (the scripts run with a fresh
    user folder: its default theme)."""
    theme = _bpy().context.preferences.themes[0]
    ui = theme.user_interface

    def colour(rgba, under=None):
        rgba = tuple(rgba) + (1.0,) * (4 - len(rgba))
        if under is not None and rgba[3] < 1.0:  # blended over what it is drawn on
            base = [int(under[i:i + 2], 16) / 255 for i in (1, 3, 5)]
            rgba = tuple(rgba[3] * c + (1 - rgba[3]) * b for c, b in zip(rgba[:3], base)) + (1.0,)
        return "#%02x%02x%02x" % tuple(round(255 * min(1.0, max(0.0, c))) for c in rgba[:3])

    def widget(name, part, under=None):
        return colour(getattr(getattr(ui, name), part), under)

    sidebar = addon.studio.compat.sidebar_theme_colors(theme)
    THEME["region"] = colour(sidebar["region"][:3])  # its alpha is the viewport showing through: left out
    THEME["panel"] = colour(sidebar["back"], THEME["region"])
    THEME["sub_back"] = colour(sidebar["sub_back"], THEME["panel"])
    THEME["tab"] = colour(sidebar["tab_back"][:3])
    THEME["tab_active"] = colour(sidebar["tab_active"], THEME["tab"])
    THEME["text"], THEME["text_hi"] = widget("wcol_regular", "text"), widget("wcol_regular", "text_sel")
    THEME["tool"] = widget("wcol_tool", "inner", THEME["panel"])
    THEME["num"] = widget("wcol_num", "inner", THEME["panel"])
    THEME["slider_fill"] = widget("wcol_numslider", "item", THEME["panel"])
    THEME["radio"], THEME["radio_on"] = widget("wcol_radio", "inner", THEME["panel"]), widget("wcol_radio", "inner_sel")
    THEME["option"] = widget("wcol_option", "inner", THEME["panel"])
    THEME["option_on"], THEME["check"] = widget("wcol_option", "inner_sel"), widget("wcol_option", "item")
    THEME["menu"] = widget("wcol_menu", "inner", THEME["panel"])
    THEME["text_field"] = widget("wcol_text", "inner", THEME["panel"])
    THEME["box"] = widget("wcol_box", "inner", THEME["panel"])
    THEME["box_outline"] = widget("wcol_box", "outline", THEME["panel"])
    THEME["outline"] = widget("wcol_tool", "outline", THEME["panel"])
    if hasattr(ui.wcol_state, "error"):  # 4.5 on
        THEME["alert_inner"] = colour(ui.wcol_state.error, THEME["panel"])
    ROUNDNESS["widget"] = float(ui.wcol_regular.roundness)
    ROUNDNESS["panel"] = float(getattr(ui, "panel_roundness", ROUNDNESS["panel"]))


class Metrics:
    def __init__(self, scale, measure):
        self.s = scale
        self.unit = 20 * scale
        self.font_px = 11 * scale
        self.vgap = 2 * scale
        self.hgap = 4 * scale
        self.header = round(24 * scale)
        self.margin = 8 * scale          # panel content inset
        self.panel_gap = 4 * scale
        self.radius = ROUNDNESS["widget"] * self.unit  # Blender: roundness × widget unit
        self.panel_radius = ROUNDNESS["panel"] * self.unit / 2
        self.icon = 16 * scale
        self.measure = measure           # text -> width in px

    def text_w(self, text):
        return self.measure(text) if text else 0.0


class Painter:
    """Draw primitives collected by the layout, then painted with matplotlib."""

    def __init__(self):
        self.ops = []
        self.buttons = []  # (rect, group) for aligned corners

    def rect(self, x, y, w, h, color, radius=0.0, outline=None, group=None, alpha=1.0):
        op = {"op": "rect", "x": x, "y": y, "w": w, "h": h, "color": color, "r": radius,
              "outline": outline, "group": group, "alpha": alpha}
        self.ops.append(op)
        return op

    def text(self, x, y, h, text, color, align="left", width=None, alpha=1.0, bold=False):
        self.ops.append({"op": "text", "x": x, "y": y, "h": h, "text": text, "color": color, "align": align,
                         "width": width, "alpha": alpha, "bold": bold})

    def icon(self, x, y, size, name, color, alpha=1.0):
        self.ops.append({"op": "icon", "x": x, "y": y, "size": size, "name": name, "color": color, "alpha": alpha})

    def shape(self, kind, x, y, size, color, alpha=1.0):
        self.ops.append({"op": "shape", "kind": kind, "x": x, "y": y, "size": size, "color": color, "alpha": alpha})


class Placer:
    def __init__(self, metrics, painter):
        self.m = metrics
        self.p = painter
        self._group = 0

    # natural widths (what a row shares out in proportion) ------------------------------------
    def natural(self, node):
        m = self.m
        if isinstance(node, Layout):
            kids = [self.natural(c) for c in node.children] or [0.0]
            return sum(kids) if node.kind == "row" else max(kids)
        k, info = node.kind, node.info
        icon = m.icon + 4 * m.s if info.get("icon") else 0
        if k in ("separator", "spacer"):
            return m.unit * 0.3 * info.get("factor", 1.0)
        if k == "prop":
            f = info["field"]
            text = f.get("name", "") if info["text"] is None else info["text"]
            if f.get("kind") == "enum_row":
                return sum(m.text_w(n) + 12 * m.s for _i, n, _ic in f["items"])
            if f.get("kind") in ("checkbox",):
                return m.unit + (m.text_w(text) + 6 * m.s if text else 0.0)
            return m.text_w(text) + m.text_w(f.get("value", f.get("text", ""))) + 24 * m.s + icon
        text = info.get("text", "")
        if not text and icon:
            return m.unit
        return m.text_w(text) + icon + 12 * m.s

    def fixed(self, node):
        """Icon-only buttons keep one unit of width in a row (Blender's square buttons)."""
        return (isinstance(node, Item) and node.kind in ("button", "menu") and not node.info.get("text")
                and node.info.get("icon"))

    # placement -----------------------------------------------------------------------------
    def layout(self, node, x, y, w, group=None):
        """Place a layout at (x, y) with width w; returns its height."""
        m = self.m
        if node.align and group is None:
            self._group += 1
            group = self._group
        elif not node.align:
            group = None
        kids = node.children
        if node.kind == "box":
            pad = 5 * m.s
            op = self.p.rect(x, y, w, 0, THEME["box"], m.radius, outline=THEME["box_outline"])
            h = self._column(kids, x + pad, y + pad, w - 2 * pad, group) + 2 * pad
            op["h"] = h
            return h
        if node.kind in ("row",):
            return self._row(node, kids, x, y, w, group)
        if node.kind == "split":
            return self._split(node, kids, x, y, w, group)
        if node.kind == "subpanel":
            return self._inline_panel(node, x, y, w)
        if node.kind == "grid" and node.info.get("columns", 0) > 1:
            return self._grid(node, kids, x, y, w, group)
        return self._column(kids, x, y, w, group)

    def _column(self, kids, x, y, w, group):
        m = self.m
        h = 0.0
        gap = 0 if group else m.vgap
        for i, kid in enumerate(kids):
            if i:
                h += gap
            h += self.place(kid, x, y + h, w, group)
        return h

    def _row(self, node, kids, x, y, w, group):
        m = self.m
        if not kids:
            return 0.0
        gap = 0 if group else m.hgap
        avail = w - gap * (len(kids) - 1)
        align = node.alignment
        fixed = [m.unit * (k.flags.get("scale_x", 1.0)) if self.fixed(k) else 0.0 for k in kids]
        nat = [self.natural(k) for k in kids]
        free = avail - sum(fixed)
        flexible = [n for n, f in zip(nat, fixed) if not f]
        total = sum(flexible) or 1.0
        widths = []
        for n, f in zip(nat, fixed):
            if f:
                widths.append(f)
            elif align == "EXPAND" or sum(flexible) > free:
                widths.append(max(0.0, free * n / total))
            else:
                widths.append(n)
        used = sum(widths) + gap * (len(kids) - 1)
        start = x
        if align in ("RIGHT",):
            start = x + w - used
        elif align == "CENTER":
            start = x + (w - used) / 2
        h, cx = 0.0, start
        for kid, kw in zip(kids, widths):
            h = max(h, self.place(kid, cx, y, kw, group))
            cx += kw + gap
        return h

    def _grid(self, node, kids, x, y, w, group):
        """grid_flow with a column count: items in rows of that many, equal widths."""
        m = self.m
        n = int(node.info["columns"])
        gap = 0 if group else m.hgap
        cw = (w - gap * (n - 1)) / n
        count = -(-len(kids) // n)  # rows
        if node.info.get("row_major", False):
            rows = [kids[r * n:(r + 1) * n] for r in range(count)]
        else:  # column-major (Blender's default): down the first column first
            rows = [kids[r::count] for r in range(count)]
        h = 0.0
        for r, row in enumerate(rows):
            if r:
                h += 0 if group else m.vgap
            h += max([self.place(k, x + i * (cw + gap), y + h, cw, group) for i, k in enumerate(row)] or [0.0])
        return h

    def _split(self, node, kids, x, y, w, group):
        m = self.m
        if not kids:
            return 0.0
        factor = node.info.get("factor", 0.0)
        gap = 0 if group else m.hgap
        if factor > 0 and len(kids) > 1:
            first = (w - gap) * factor
            rest = (w - gap * (len(kids) - 1) - first) / (len(kids) - 1)
            widths = [first] + [rest] * (len(kids) - 1)
        else:
            widths = [(w - gap * (len(kids) - 1)) / len(kids)] * len(kids)
        h, cx = 0.0, x
        for kid, kw in zip(kids, widths):
            h = max(h, self.place(kid, cx, y, kw, group))
            cx += kw + gap
        return h

    def place(self, node, x, y, w, group):
        if isinstance(node, Layout):
            return self.layout(node, x, y, w, group)
        return self.item(node, x, y, w, group)

    # items ---------------------------------------------------------------------------------
    def item(self, node, x, y, w, group):
        m, f, info = self.m, node.flags, node.info
        h = m.unit * f.get("scale_y", 1.0)
        alpha = 1.0 if (f["enabled"] and f["active"]) else 0.5
        k = node.kind
        if k == "separator":
            gap = m.unit * 0.3 * info.get("factor", 1.0)
            if info.get("line"):
                self.p.rect(x, y + gap / 2, w, 1 * m.s, THEME["outline"])
            return gap
        if k == "spacer":
            return 0.0
        if k == "label":
            color = THEME["alert_text"] if (f["alert"] or info.get("error")) else THEME["text"]
            self._label(x, y, w, h, info.get("text", ""), info.get("icon"), color, alpha, f.get("alignment"))
            return h
        if k == "unknown":
            self.p.rect(x, y, w, h, THEME["unknown"], m.radius, outline=THEME["outline"], group=group)
            self.p.text(x + 6 * m.s, y, h, f"[{info['text']}]", THEME["dim"], width=w - 12 * m.s, alpha=alpha)
            return h
        if k == "button":
            if not info.get("enabled_by_poll", True):
                alpha = 0.5
            style = info.get("style", "tool")
            color = THEME["radio_on"] if info.get("depressed") else THEME[style if style in THEME else "tool"]
            if f["alert"]:
                color = THEME["alert_inner"]
            if info.get("emboss", True) and f.get("emboss", "NORMAL") not in ("NONE", False):
                self.p.rect(x, y, w, h, color, m.radius, outline=THEME["outline"], group=group, alpha=alpha)
            self._centred(x, y, w, h, info.get("text", ""), info.get("icon"), THEME["text"], alpha)
            return h
        if k == "menu":
            if not info.get("header"):
                self.p.rect(x, y, w, h, THEME["menu"], m.radius, outline=THEME["outline"], group=group, alpha=alpha)
                self._label(x + 4 * m.s, y, w - 4 * m.s - m.unit * 0.8, h, info.get("text", ""), info.get("icon"),
                            THEME["text"], alpha, "LEFT")
                self.p.shape("chevron", x + w - m.unit * 0.55, y + h / 2, m.unit * 0.35, THEME["text"], alpha)
            else:
                self._label(x, y, w, h, info.get("text", ""), info.get("icon"), THEME["text"], alpha, "LEFT")
            return h
        if k == "prop":
            return self._prop(node, x, y, w, group, alpha)
        return h

    def _label(self, x, y, w, h, text, icon, color, alpha, alignment="LEFT"):
        m = self.m
        iw = m.icon + 4 * m.s if icon else 0
        tw = m.text_w(text)
        if alignment == "RIGHT":
            x0 = x + w - min(w, tw + iw) - 2 * m.s
        elif alignment == "CENTER":
            x0 = x + (w - min(w, tw + iw)) / 2
        else:
            x0 = x + 2 * m.s
        if icon:
            self.p.icon(x0, y + (h - m.icon) / 2, m.icon, icon, color, alpha)
        if text:
            self.p.text(x0 + iw, y, h, text, color, width=w - iw - 2 * m.s, alpha=alpha)

    def _centred(self, x, y, w, h, text, icon, color, alpha):
        m = self.m
        iw = m.icon + (4 * m.s if text else 0) if icon else 0
        tw = min(m.text_w(text), w - iw - 8 * m.s)
        x0 = x + (w - tw - iw) / 2
        if icon:
            self.p.icon(x0, y + (h - m.icon) / 2, m.icon, icon, color, alpha)
        if text:
            self.p.text(x0 + iw, y, h, text, color, width=w - iw - 8 * m.s, alpha=alpha)

    def _prop(self, node, x, y, w, group, alpha):
        m, f, info = self.m, node.flags, node.info
        field = info["field"]
        h = m.unit * f.get("scale_y", 1.0)
        kind = field.get("kind")
        if kind == "none":
            return 0.0
        if kind == "error":
            self._label(x, y, w, h, field["text"], "ERROR", THEME["alert_text"], alpha)
            return h
        if field.get("readonly"):
            alpha *= 0.5
        text = field["name"] if info["text"] is None else info["text"]
        if field.get("icon_only"):
            text = ""
        split = f["use_property_split"]
        decorate = split and f["use_property_decorate"]
        if split:
            if decorate:
                w -= m.unit
                if field.get("animatable"):
                    rows = len(field["parts"]) if kind == "array" else 1
                    for i in range(rows):
                        self.p.shape("dot", x + w + m.unit / 2, y + i * h + h / 2, 3 * m.s, THEME["decorator"], alpha)
            label_w = w * 0.4
            right_x, right_w = x + label_w + m.hgap / 2, w - label_w - m.hgap / 2
            if kind == "array":
                gid = group or self._new_group()  # an array's fields are aligned, with their layout's
                for i, (part, ch) in enumerate(zip(field["parts"], field["chars"])):
                    name = f"{text} {ch}".strip() if i == 0 else ch
                    self._label(x, y + i * h, label_w, h, name, None, THEME["text"], alpha, "RIGHT")
                    self._widget(part, "", right_x, y + i * h, right_w, h, gid, alpha, f)
                return h * len(field["parts"])
            if kind in ("checkbox",):
                if info.get("heading"):
                    self._label(x, y, label_w, h, info["heading"], None, THEME["text"], alpha, "RIGHT")
                self._widget(field, text, right_x, y, right_w, h, group, alpha, f)
                return h
            self._label(x, y, label_w, h, text, None, THEME["text"], alpha, "RIGHT")
            self._widget(field, "", right_x, y, right_w, h, group, alpha, f, icon=info.get("icon"))
            return h
        if kind == "array":
            rows = 0
            if text:
                self._label(x, y, w, h, f"{text}:", None, THEME["text"], alpha)
                rows = 1
            gid = group or self._new_group()
            for i, (part, ch) in enumerate(zip(field["parts"], field["chars"])):
                self._widget(part, ch, x, y + (rows + i) * h, w, h, gid, alpha, f)
            return h * (rows + len(field["parts"]))
        if kind in ("dropdown", "text", "color") and text:  # Blender puts the name beside these, not inside
            label_w = min(m.text_w(text) + 10 * m.s, w * 0.4)
            self._label(x, y, label_w, h, text, None, THEME["text"], alpha, "LEFT")
            x, w, text = x + label_w, w - label_w, ""
        self._widget(field, text, x, y, w, h, group, alpha, f, icon=info.get("icon"), emboss=info.get("emboss", True))
        return h

    def _new_group(self):
        self._group += 1
        return self._group

    def _widget(self, field, text, x, y, w, h, group, alpha, flags, icon=None, emboss=True):
        m = self.m
        kind = field["kind"]
        alert = flags["alert"]
        if kind == "enum_row":
            items = field["items"]
            if not items:
                return
            gid = group or self._new_group()
            nat = [m.text_w(n) + 12 * m.s for _i, n, _ic in items]
            total = sum(nat)
            cx = x
            for (ident, name, _ic), n in zip(items, nat):
                iw = w * n / total
                on = ident == field.get("ident") or ident in field.get("idents", ())
                color = THEME["radio_on"] if on else (THEME["alert_inner"] if alert else THEME["radio"])
                self.p.rect(cx, y, iw, h, color, m.radius, outline=THEME["outline"], group=gid, alpha=alpha)
                self._centred(cx, y, iw, h, name, None, THEME["text_hi"] if on else THEME["text"], alpha)
                cx += iw
            return
        if kind == "checkbox":
            box = 14 * m.s
            on = field["checked"]
            by = y + (h - box) / 2
            self.p.rect(x + 2 * m.s, by, box, box, THEME["option_on"] if on else THEME["option"], 3 * m.s,
                        outline=THEME["outline"], alpha=alpha)
            if on:
                self.p.shape("check", x + 2 * m.s + box / 2, by + box / 2, box * 0.7, THEME["check"], alpha)
            if text:
                self.p.text(x + box + 8 * m.s, y, h, text, THEME["text"], width=w - box - 8 * m.s, alpha=alpha)
            return
        if kind == "toggle":
            color = THEME["radio_on"] if field["checked"] else THEME["radio"]
            self.p.rect(x, y, w, h, color, m.radius, outline=THEME["outline"], group=group, alpha=alpha)
            self._centred(x, y, w, h, text, icon, THEME["text"], alpha)
            return
        if kind == "dropdown":
            self.p.rect(x, y, w, h, THEME["alert_inner"] if alert else THEME["menu"], m.radius,
                        outline=THEME["outline"], group=group, alpha=alpha)
            label = field.get("text", "")
            self._label(x + 4 * m.s, y, w - 4 * m.s - m.unit * 0.8, h, label, icon or field.get("icon"),
                        THEME["text"], alpha, "LEFT")
            self.p.shape("chevron", x + w - m.unit * 0.55, y + h / 2, m.unit * 0.35, THEME["text"], alpha)
            return
        if kind == "text":
            self.p.rect(x, y, w, h, THEME["alert_inner"] if alert else THEME["text_field"], m.radius,
                        outline=THEME["outline"], group=group, alpha=alpha)
            value = field.get("value", "")
            shown = value
            if not value and field.get("placeholder"):
                shown = field["placeholder"]
            self._label(x + 4 * m.s, y, w - 8 * m.s, h, shown, icon, THEME["text"] if value else THEME["dim"],
                        alpha, "LEFT")
            return
        if kind == "color":
            self.p.rect(x, y, w, h, "#%02x%02x%02x" % tuple(round(255 * c) for c in field["rgba"][:3]), m.radius,
                        outline=THEME["outline"], group=group, alpha=alpha)
            return
        if kind == "number":
            inner = THEME["alert_inner"] if alert else THEME["num"]
            if emboss:
                self.p.rect(x, y, w, h, inner, m.radius, outline=THEME["outline"], group=group, alpha=alpha)
                if field.get("slider") and field.get("fill", 0) > 0:
                    self.p.rect(x, y, w * field["fill"], h, THEME["slider_fill"], m.radius, group=group,
                                alpha=alpha)["fill_of"] = True
            value = field["value"]
            vw = m.text_w(value)
            if text:
                self.p.text(x + 8 * m.s, y, h, text, THEME["text"], width=w - vw - 20 * m.s, alpha=alpha)
                self.p.text(x + w - 8 * m.s - vw, y, h, value, THEME["text"], width=vw + 1, alpha=alpha)
            else:
                self.p.text(x + (w - vw) / 2, y, h, value, THEME["text"], width=w - 8 * m.s, alpha=alpha)
            return

    def _inline_panel(self, node, x, y, w):
        m = self.m
        closed = node.info.get("closed", False)
        self.p.shape("tri_closed" if closed else "tri_open", x + 8 * m.s, y + m.header / 2, 8 * m.s, THEME["text"])
        header = node.info.get("header")
        hh = m.header
        if header is not None:
            self.layout(header, x + 18 * m.s, y + (hh - m.unit) / 2, w - 18 * m.s)
        body = node.info.get("body")
        if body is None:
            return hh
        return hh + m.vgap + self.layout(body, x, y + hh + m.vgap, w)

    # panels ------------------------------------------------------------------------------
    def panel(self, record, x, y, w, depth=0):
        """A panel with its header, its body and its sub-panels; returns its height."""
        m = self.m
        top = y
        bg = self.p.rect(x, y, w, 0, THEME["panel"] if depth == 0 else THEME["sub_back"],
                         m.panel_radius if depth == 0 else 0)
        if not record.hide_header:
            if depth:
                self.p.rect(x, y, w, 1 * m.s, THEME["outline"])
            tri = "tri_closed" if record.closed else "tri_open"
            self.p.shape(tri, x + 12 * m.s, y + m.header / 2, 8 * m.s, THEME["text"])
            lx = x + 22 * m.s
            header_w = self.natural(record.header) if record.header.children else 0.0
            if header_w:
                self.layout(record.header, lx, y + (m.header - m.unit) / 2, header_w)
                lx += header_w + 4 * m.s
            preset_w = 0.0
            if record.preset is not None and record.preset.children:
                for item in _items(record.preset):
                    if item.kind == "menu":
                        item.info["header"] = True
                preset_w = min(self.natural(record.preset), w * 0.55)
                self.layout(record.preset, x + w - preset_w - 6 * m.s, y + (m.header - m.unit) / 2, preset_w)
            self.p.text(lx, y, m.header, record.label, THEME["text_hi"],
                        width=x + w - preset_w - 10 * m.s - lx)
            y += m.header
        if record.body is not None and (record.body.children or record.children):
            if record.body.children:
                y += m.vgap * 2
                y += self.layout(record.body, x + m.margin, y, w - 2 * m.margin)
                y += m.margin
            for child in record.children:
                y += self.panel(child, x, y, w, depth + 1)
        if record.children and depth == 0:
            y += m.panel_radius
        bg["h"] = y - top
        return y - top


def _items(layout):
    for c in layout.children:
        if isinstance(c, Layout):
            yield from _items(c)
        else:
            yield c


# ---------------------------------------------------------------------------------------------
# Painting with matplotlib
# ---------------------------------------------------------------------------------------------

_ICON_GLYPHS = {
    "ERROR": "⚠", "INFO": "ℹ", "ADD": "+", "REMOVE": "−", "PRESET": "☰", "TIME": "◷", "LINKED": "∞",
    "UNLINKED": "⊘", "FILE_REFRESH": "↻", "MATERIAL": "◕", "MESH_UVSPHERE": "◍", "MOD_DISPLACE": "≋",
    "IMAGE_REFERENCE": "▣", "CHECKMARK": "✓", "CANCEL": "✕", "QUESTION": "?", "PLAY": "▶", "PAUSE": "‖",
    "CAMERA_DATA": "▭", "RENDER_STILL": "▭", "SETTINGS": "⚙", "PREFERENCES": "⚙",
    "HIDE_OFF": "◉", "VIEWZOOM": "⊕", "EXPORT": "⇪", "IMPORT": "⇩", "LOOP_BACK": "↺", "X": "✕",
}


def make_measure(font_px):
    from matplotlib.backends.backend_agg import RendererAgg
    from matplotlib.font_manager import FontProperties

    renderer = RendererAgg(16, 16, 72)
    prop = FontProperties(family="DejaVu Sans", size=font_px)
    cache = {}

    def measure(text):
        if text not in cache:
            cache[text] = renderer.get_text_width_height_descent(text, prop, ismath=False)[0]
        return cache[text]

    return measure


def _rounded(x, y, w, h, r, corners):
    """Path of a rectangle with the given corners (tl, tr, br, bl) rounded by r (y down)."""
    from matplotlib.path import Path

    r = max(0.0, min(r, w / 2, h / 2))
    tl, tr, br, bl = (r if c else 0.0 for c in corners)
    k = 0.5523  # cubic Bézier quarter circle
    verts, codes = [(x + tl, y)], [Path.MOVETO]

    def corner(cx, cy, p0, p1, p2, rad):
        if rad:
            verts.extend([p0, (p0[0] + (p1[0] - p0[0]) * k, p0[1] + (p1[1] - p0[1]) * k),
                          (p2[0] + (p1[0] - p2[0]) * k, p2[1] + (p1[1] - p2[1]) * k), p2])
            codes.extend([Path.LINETO, Path.CURVE4, Path.CURVE4, Path.CURVE4])
        else:
            verts.append(p1)
            codes.append(Path.LINETO)

    corner(0, 0, (x + w - tr, y), (x + w, y), (x + w, y + tr), tr)
    corner(0, 0, (x + w, y + h - br), (x + w, y + h), (x + w - br, y + h), br)
    corner(0, 0, (x + bl, y + h), (x, y + h), (x, y + h - bl), bl)
    corner(0, 0, (x, y + tl), (x, y), (x + tl, y), tl)
    verts.append((x + tl, y))
    codes.append(Path.CLOSEPOLY)
    return Path(verts, codes)


def _corners(op, groups):
    """Rounded corners of a button in an aligned group: those not touching a neighbour."""
    if op.get("group") is None:
        return (True, True, True, True)
    eps = 1.0
    x0, y0, x1, y1 = op["x"], op["y"], op["x"] + op["w"], op["y"] + op["h"]
    left = right = top = bottom = False
    for o in groups.get(op["group"], ()):
        if o is op or o.get("fill_of"):
            continue
        ox0, oy0, ox1, oy1 = o["x"], o["y"], o["x"] + o["w"], o["y"] + o["h"]
        overlap_y = min(y1, oy1) - max(y0, oy0) > eps
        overlap_x = min(x1, ox1) - max(x0, ox0) > eps
        left |= overlap_y and abs(ox1 - x0) < eps
        right |= overlap_y and abs(ox0 - x1) < eps
        top |= overlap_x and abs(oy1 - y0) < eps
        bottom |= overlap_x and abs(oy0 - y1) < eps
    return (not (left or top), not (right or top), not (right or bottom), not (left or bottom))


def paint(ops, width, height, scale, path, font_px):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.font_manager import FontProperties
    from matplotlib.patches import Circle, PathPatch, Polygon

    fig = Figure(figsize=(width / 72, height / 72), dpi=72)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)
    ax.axis("off")
    fig.patch.set_facecolor(THEME["region"])
    font = FontProperties(family="DejaVu Sans", size=font_px)
    measure = make_measure(font_px)
    groups = {}
    for op in ops:
        if op["op"] == "rect" and op.get("group") is not None:
            groups.setdefault(op["group"], []).append(op)
    z = 0
    for op in ops:
        z += 1
        kind = op["op"]
        if kind == "rect":
            if op["w"] <= 0 or op["h"] <= 0:
                continue
            corners = _corners(op, groups)
            if op.get("fill_of"):
                corners = (corners[0], False, False, corners[3])
            path_ = _rounded(op["x"], op["y"], op["w"], op["h"], op["r"], corners)
            ax.add_patch(PathPatch(path_, facecolor=op["color"], edgecolor=op["outline"] or "none",
                                   linewidth=scale * 0.75 if op["outline"] else 0, alpha=op["alpha"], zorder=z))
        elif kind == "text":
            text = _clip(op["text"], op["width"], measure)
            if not text:
                continue
            baseline = op["y"] + op["h"] / 2 + font_px * 0.36
            ax.text(op["x"], baseline, text, fontproperties=font, color=op["color"], alpha=op["alpha"],
                    va="baseline", ha="left", zorder=z, parse_math=False)
        elif kind == "icon":
            glyph = _ICON_GLYPHS.get(op["name"])
            cx, cy, s = op["x"] + op["size"] / 2, op["y"] + op["size"] / 2, op["size"]
            if glyph and _has_glyph(glyph):
                ax.text(cx, cy, glyph, fontproperties=FontProperties(family="DejaVu Sans", size=s * 0.85),
                        color=op["color"], alpha=op["alpha"], ha="center", va="center", zorder=z, parse_math=False)
            else:  # an icon without a stand-in glyph: a small dot where it sits (not a box: no checkbox)
                ax.add_patch(Circle((cx, cy), s * 0.18, facecolor=op["color"], edgecolor="none",
                                    alpha=op["alpha"] * 0.7, zorder=z))
        elif kind == "vtext":  # the sidebar's tab: its name read top to bottom
            ax.text(op["x"], op["y"], op["text"], fontproperties=font, color=op["color"], rotation=-90,
                    rotation_mode="anchor", ha="center", va="center", zorder=z, parse_math=False)
        elif kind == "shape":
            cx, cy, s, c = op["x"], op["y"], op["size"], op["color"]
            if op["kind"] == "tri_open":
                pts = [(cx - s / 2, cy - s / 3.2), (cx + s / 2, cy - s / 3.2), (cx, cy + s / 2.6)]
            elif op["kind"] == "tri_closed":
                pts = [(cx - s / 3.2, cy - s / 2), (cx - s / 3.2, cy + s / 2), (cx + s / 2.6, cy)]
            elif op["kind"] == "chevron":
                ax.plot([cx - s / 2, cx, cx + s / 2], [cy - s / 4, cy + s / 4, cy - s / 4], color=c,
                        linewidth=scale, alpha=op["alpha"], zorder=z, solid_capstyle="round")
                continue
            elif op["kind"] == "check":
                ax.plot([cx - s / 2, cx - s / 8, cx + s / 2], [cy, cy + s / 2.6, cy - s / 2.6], color=c,
                        linewidth=scale * 1.5, alpha=op["alpha"], zorder=z, solid_capstyle="round")
                continue
            else:  # dot: the decorator (keyframe) column
                ax.add_patch(Circle((cx, cy), s, facecolor=c, edgecolor="none", alpha=op["alpha"], zorder=z))
                continue
            ax.add_patch(Polygon(pts, closed=True, facecolor=c, edgecolor="none", alpha=op["alpha"], zorder=z))
    fig.savefig(path, dpi=72, facecolor=THEME["region"])
    _shrink(path)


def _shrink(path, colours=96):
    """Few colours, as a palette PNG: a flat UI picture stays a few tens of kB (Pillow comes with
    matplotlib; without it the full-colour PNG is kept)."""
    try:
        from PIL import Image
    except ImportError:
        return
    with Image.open(path) as im:
        small = im.convert("RGB").quantize(colors=colours, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    small.save(path, optimize=True)


_GLYPHS = {}


def _has_glyph(ch):
    if ch not in _GLYPHS:
        from matplotlib import font_manager
        from matplotlib.ft2font import FT2Font

        font = FT2Font(font_manager.findfont("DejaVu Sans"))
        _GLYPHS[ch] = all(font.get_char_index(ord(c)) for c in ch)
    return _GLYPHS[ch]


def _clip(text, width, measure):
    """Cut a text that does not fit with an ellipsis, as Blender's labels do."""
    if width is None or measure(text) <= width:
        return text
    if width <= measure("…"):
        return ""
    lo, hi = 0, len(text)
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if measure(text[:mid].rstrip() + "…") <= width:
            lo = mid
        else:
            hi = mid - 1
    return text[:lo].rstrip() + "…" if lo else ""


# ---------------------------------------------------------------------------------------------
# The picture
# ---------------------------------------------------------------------------------------------

def draw_sidebar(records, placer, x, y, width):
    """Panels stacked as the sidebar stacks them; the tab strip on the right.  Height used."""
    m = placer.m
    tab_w = m.unit
    region_w = width - tab_w
    cy = y + m.panel_gap
    for record in records:
        cy += placer.panel(record, x + m.panel_gap, cy, region_w - 2 * m.panel_gap) + m.panel_gap
    tab_h = m.text_w(CATEGORY) + 16 * m.s
    strip = placer.p.rect(x + region_w, y, tab_w, max(cy - y, tab_h + 8 * m.s), THEME["tab"])
    strip["strip"] = True
    placer.p.rect(x + region_w, y + 4 * m.s, tab_w - 2 * m.s, tab_h, THEME["tab_active"], m.radius)
    placer.p.ops.append({"op": "vtext", "x": x + region_w + tab_w / 2 - 1 * m.s, "y": y + 4 * m.s + tab_h / 2,
                         "text": CATEGORY, "color": THEME["text_hi"]})
    return max(cy - y, tab_h + 8 * m.s)


def build_scene(addon, twin_mode):
    """A fresh teapot with a bump material (and its displaced twin): the objects whose panels
    are drawn, with a caption each."""
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    if bpy.ops.mesh.primitive_bezier_teapot_add() != {"FINISHED"}:
        raise _bootstrap.ScriptError("Add Bézier Teapot did not finish")
    teapot = bpy.context.active_object
    if bpy.ops.analytic_bump.add_bump_material() != {"FINISHED"}:
        raise _bootstrap.ScriptError("Add Bump Material did not finish: " + teapot.analytic_bump.error)
    shown = [("Teapot selected", teapot)]
    if twin_mode != "none":
        addon.studio.stage.add_camera(scene, [teapot])
        result = bpy.ops.analytic_bump.add_displaced_twin(resolution_mode=twin_mode.upper())
        if result != {"FINISHED"}:
            raise _bootstrap.ScriptError("Add Displaced Twin did not finish")
        twin = addon.bump.twin.find_twin(teapot)
        if twin is None:
            raise _bootstrap.ScriptError("Add Displaced Twin made no twin")
        shown.append((f"Its displaced twin ({twin_mode}) selected", twin))
    return shown


def select(ob):
    import bpy

    for other in bpy.context.view_layer.objects:
        other.select_set(other == ob)
    bpy.context.view_layer.objects.active = ob


def main(argv=None) -> int:
    p = _bootstrap.ArgumentParser(prog="panel_picture.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default=DEFAULT_OUT, help="the PNG to write (default docs/images/panel.png)")
    p.add_argument("--width", type=_bootstrap.int_in(160, 1200), default=320,
                   help="sidebar width in Blender's pixels at scale 1 (tabs included)")
    p.add_argument("--scale", type=_bootstrap.int_in(1, 4), default=2, help="resolution scale (Blender's UI scale)")
    p.add_argument("--twin", choices=("none", "uniform", "adaptive"), default="adaptive",
                   help="also draw the panels with the teapot's displaced twin selected (beside)")
    p.add_argument("--outline", action="store_true", help="also print what the panels drew, as text")
    args = p.parse_args(_bootstrap.script_args() if argv is None else argv)
    out = _bootstrap.output_file(args.out, ".png")
    addon = _bootstrap.enable_addon()
    import bpy

    apply_theme(addon)
    classes = addon_panels(addon)
    if not classes:
        raise _bootstrap.ScriptError(f"the add-on registered no panels in the sidebar's {CATEGORY} tab")
    shown = build_scene(addon, args.twin)
    measure = make_measure(11 * args.scale)
    metrics = Metrics(args.scale, measure)
    painter = Painter()
    placer = Placer(metrics, painter)
    column_w = args.width * args.scale
    caption_h = round(22 * args.scale) if len(shown) > 1 else 0
    gap = 12 * args.scale
    height = 0.0
    errors, unknown = [], []
    for i, (caption, ob) in enumerate(shown):
        select(ob)
        records = record_panels(classes, bpy.context)
        errors += panel_errors(records)
        if args.outline:
            print(f"== {caption}")
            print("\n".join(outline(records)))
        unknown += unknown_calls(records)
        x = i * (column_w + gap)
        if caption_h:
            painter.text(x + 4 * args.scale, 0, caption_h, caption, THEME["dim"])
        height = max(height, caption_h + draw_sidebar(records, placer, x, caption_h, column_w))
    width = len(shown) * column_w + (len(shown) - 1) * gap
    for op in painter.ops:
        if op.get("strip"):  # the tab strip runs down the whole region
            op["h"] = height - op["y"]
    paint(painter.ops, int(math.ceil(width)), int(math.ceil(height)), args.scale, out, 11 * args.scale)
    for name in sorted(set(unknown)):
        print(f"panel_picture.py: note: layout.{name}() is drawn as a placeholder (not known to the recorder)",
              file=sys.stderr)
    print(f"wrote {out} ({int(math.ceil(width))}x{int(math.ceil(height))} px)")
    if errors:
        raise _bootstrap.ScriptError("a panel failed to draw: " + "; ".join(errors))
    return 0


if __name__ == "__main__":
    _bootstrap.run(main)
