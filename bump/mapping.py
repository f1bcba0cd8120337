# SPDX-License-Identifier: GPL-3.0-or-later
"""Scale (u, v), Rotation and Shear: the settings' artist-facing form of the pattern matrix L
(``core.mapping``), kept in step with the raw ``matrix`` both ways.

Edit Scale/Rotation/Shear and ``matrix`` is recomposed; edit ``matrix`` (the Advanced toggle,
or a script, or the operator's ``matrix`` property) and they are decomposed again.  Which one
animation follows is ``use_raw_matrix``: off, the node inputs are driven from Scale/Rotation/
Shear; on, from the four entries of L (see ``animation``).
"""

from __future__ import annotations

import math

import bpy

from ..core import mapping, options

_composing = False
SHEAR_LIMIT = options.SHEAR_LIMIT  # |Shear|: beyond it an L is shown (and driven) as its raw matrix
_F32 = 1e-6  # relative float32 rounding of a stored matrix entry (2^-23 ≈ 1.2e-7, with margin)


MAPPING_NAMES = ("scale", "rotation", "shear")


def _mapping_properties(update=None, guard=None) -> dict:
    """No hard limits (Blender would clamp silently): ``bump.guard`` refuses what is outside
    ``core.options``, and an L outside its range."""
    def kw(name):
        if update is None:
            return {}
        return {"update": guard(name, update) if guard is not None else update}

    return {
        "scale": bpy.props.FloatVectorProperty(
            name="Scale", size=2, default=(1.0, 1.0), soft_min=0.01, soft_max=64.0, precision=3,
            description="Periods of the pattern along a patch's u and v (larger: finer)", **kw("scale")),
        "rotation": bpy.props.FloatProperty(
            name="Rotation", default=0.0, subtype="ANGLE",
            description="Turn the pattern in the (u, v) plane", **kw("rotation")),
        "shear": bpy.props.FloatProperty(
            name="Shear", default=0.0, soft_min=-4.0, soft_max=4.0,
            description=f"Slant the pattern's v direction along u; within ±{SHEAR_LIMIT:g}", **kw("shear")),
    }


def operator_annotations() -> dict:
    """Scale, Rotation and Shear as operator arguments (``add_bump_material``)."""
    return _mapping_properties()


def set_mapping(s, scale, rotation, shear) -> None:
    """Scale/Rotation/Shear of the settings ``s`` (L follows)."""
    s.scale = tuple(scale)
    s.rotation = rotation
    s.shear = shear


def annotations(value_update, structure_update, guard=None) -> dict:
    """The mapping properties of ``Object.analytic_bump``; ``value_update`` is the settings'
    value callback (it pushes socket values), ``structure_update`` the full one (the Advanced
    toggle changes what the drivers read)."""

    def on_mapping(self, context):
        compose_into_matrix(self)
        value_update(self, context)

    return {
        **_mapping_properties(on_mapping, guard),
        "use_raw_matrix": bpy.props.BoolProperty(
            name="Advanced: Matrix L", default=False, update=structure_update,
            description="Edit (and animate) the four entries of L directly instead of Scale, Rotation "
                        "and Shear; both stay in step"),
    }


def is_composing() -> bool:
    """Whether L and Scale/Rotation/Shear are being brought in step (their writes are derived)."""
    return _composing


def composed(s) -> tuple:
    """L(Scale, Rotation, Shear) of the settings ``s`` (ValueError where it leaves the range of
    ``core.options``)."""
    return options.check_mapping(tuple(s.scale), s.rotation, s.shear)


def compose_into_matrix(s) -> None:
    """matrix := L(Scale, Rotation, Shear) (``bump.guard`` has checked it is in range)."""
    global _composing
    if _composing:
        return
    _composing = True
    try:
        s.matrix = mapping.compose(s.scale[0], s.scale[1], s.rotation, s.shear)
    finally:
        _composing = False


def _holds(s, m) -> bool:
    """Whether the stored Scale/Rotation/Shear compose to ``m`` within float32 rounding."""
    composed = mapping.compose(s.scale[0], s.scale[1], s.rotation, s.shear)
    scale = max(1.0, *(abs(v) for v in m))
    return all(abs(a - b) <= _F32 * scale for a, b in zip(m, composed))


def follow_matrix(s) -> None:
    """Scale/Rotation/Shear := decompose(matrix), if the matrix no longer is what they compose
    (within float32 rounding, so the two never drift by round trips).  An L they cannot hold
    (singular, as stripes are, or so near it that Shear leaves its range) turns Advanced on:
    the drivers then read the four entries of L, so the nodes get L exactly as set."""
    global _composing
    if _composing:
        return
    m = tuple(s.matrix)
    if _holds(s, m):
        return
    su, sv, r, k = mapping.decompose(m)
    _composing = True
    try:
        s.scale = (su, sv)
        s.rotation = r
        s.shear = max(-SHEAR_LIMIT, min(SHEAR_LIMIT, k))
    finally:
        _composing = False
    if not s.use_raw_matrix and not _holds(s, m):
        s.use_raw_matrix = True


def wrap_offset(s) -> None:
    """Offset t into one period [a, a + (b − a)) when it has left it: the same pattern, and a
    float32 property keeps the fraction (10⁷ + 0.3 cannot be stored, 0.3 can)."""
    lo, hi, t = tuple(s.period_min), tuple(s.period_max), tuple(s.offset)
    out = []
    for ti, a, b in zip(t, lo, hi):
        w = b - a
        if not (w > 0 and math.isfinite(ti)) or 0.0 <= ti < w:
            out.append(ti)
            continue
        r = math.fmod(ti, w)
        out.append(r + w if r < 0 else r)
    if tuple(out) != t:
        s.offset = out


def draw(layout, s) -> None:
    """Scale/Rotation/Shear, or the raw matrix when Advanced is on."""
    if s.use_raw_matrix:
        from .properties import draw_matrix

        draw_matrix(layout, s)
        return
    col = layout.column(align=True)
    col.prop(s, "scale")
    col.prop(s, "rotation")
    col.prop(s, "shear")


__all__ = ["MAPPING_NAMES", "annotations", "operator_annotations", "set_mapping", "is_composing", "composed",
           "compose_into_matrix", "follow_matrix", "wrap_offset", "draw"]
