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

from ..core import height, mapping

_composing = False
_F32 = 1e-6  # relative float32 rounding of a stored matrix entry (2^-23 ≈ 1.2e-7, with margin)


def annotations(value_update, structure_update) -> dict:
    """The mapping properties of ``Object.analytic_bump``; ``value_update`` is the settings'
    value callback (it pushes socket values), ``structure_update`` the full one (the Advanced
    toggle changes what the drivers read)."""

    def on_mapping(self, context):
        compose_into_matrix(self)
        value_update(self, context)

    return {
        "scale": bpy.props.FloatVectorProperty(
            name="Scale", size=2, default=(1.0, 1.0), soft_min=0.01, soft_max=64.0,
            min=-height.COORDINATE_LIMIT, max=height.COORDINATE_LIMIT, precision=3, update=on_mapping,
            description="Periods of the pattern along a patch's u and v (larger: finer)"),
        "rotation": bpy.props.FloatProperty(
            name="Rotation", default=0.0, subtype="ANGLE", update=on_mapping,
            description="Turn the pattern in the (u, v) plane"),
        "shear": bpy.props.FloatProperty(
            name="Shear", default=0.0, soft_min=-4.0, soft_max=4.0, min=-1e3, max=1e3, update=on_mapping,
            description="Slant the pattern's v direction along u"),
        "use_raw_matrix": bpy.props.BoolProperty(
            name="Advanced: Matrix L", default=False, update=structure_update,
            description="Edit (and animate) the four entries of L directly instead of Scale, Rotation "
                        "and Shear; both stay in step"),
    }


def _clamped(matrix):
    lim = height.COORDINATE_LIMIT
    return tuple(max(-lim, min(lim, v)) for v in matrix)


def compose_into_matrix(s) -> None:
    """matrix := L(Scale, Rotation, Shear)."""
    global _composing
    if _composing:
        return
    _composing = True
    try:
        s.matrix = _clamped(mapping.compose(s.scale[0], s.scale[1], s.rotation, s.shear))
    finally:
        _composing = False


def follow_matrix(s) -> None:
    """Scale/Rotation/Shear := decompose(matrix), if the matrix no longer is what they compose
    (within float32 rounding, so the two never drift by round trips)."""
    global _composing
    if _composing:
        return
    composed = mapping.compose(s.scale[0], s.scale[1], s.rotation, s.shear)
    m = tuple(s.matrix)
    scale = max(1.0, *(abs(v) for v in m))
    if all(abs(a - b) <= _F32 * scale for a, b in zip(m, composed)):
        return
    su, sv, r, k = mapping.decompose(m)
    _composing = True
    try:
        s.scale = (su, sv)
        s.rotation = r
        s.shear = max(-1e3, min(1e3, k))
    finally:
        _composing = False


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


__all__ = ["annotations", "compose_into_matrix", "follow_matrix", "wrap_offset", "draw"]
