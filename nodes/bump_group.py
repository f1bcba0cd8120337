# SPDX-License-Identifier: GPL-3.0-or-later
"""The "AB Bump" shader group: the perturbed normal from the analytic gradient.

Inputs are object-space quantities read from the mesh (dp_du, dp_dv, the exact normal) and the
height group's Gradient (g1, g2) = (dh/du, dh/dv).  In object space (core.bump):

    n_b = normalize( max(|p_u x p_v|, GUARD (|p_u|^2 + |p_v|^2)) n + g1 (n x p_v) + g2 (p_u x n) )

the seed's (p_u + g1 n) x (p_v + g2 n) with |m| n for p_u x p_v (so g = 0 gives n exactly) and
a guarded normal component (so at a collapsed patch edge, where |m| -> 0, the result stays
finite and n_b . n > 0).  Blender's Bump-node conventions: Distance scales the gradient, Invert
negates it, Strength mixes with n.  The finished normal is transformed once, as a normal (the
inverse transpose: right under non-uniform and negative scale), to world space, and flipped on
back faces like Blender's own normals, for the BSDF's Normal input.
"""

from __future__ import annotations

import bpy

from ..core import bump as bump_math
from .emit import input_socket
from .groups import get_or_create_group

NAME = "AB Bump"
INPUTS = (
    # name, socket type, default, min, max, description
    ("Tangent U", "NodeSocketVector", (1.0, 0.0, 0.0), None, None, "dp/du in object space (attribute dp_du)"),
    ("Tangent V", "NodeSocketVector", (0.0, 1.0, 0.0), None, None, "dp/dv in object space (attribute dp_dv)"),
    ("Normal", "NodeSocketVector", (0.0, 0.0, 1.0), None, None, "Exact unit normal in object space (attribute patch_normal)"),
    ("Gradient", "NodeSocketVector", (0.0, 0.0, 0.0), None, None, "(dh/du, dh/dv) from an AB Height group"),
    ("Strength", "NodeSocketFloat", 1.0, 0.0, 1.0, "Mix between the surface normal (0) and the bumped normal (1), as the Bump node"),
    ("Distance", "NodeSocketFloat", 1.0, -1000.0, 1000.0, "Multiplier of the height, as the Bump node's Distance"),
    ("Invert", "NodeSocketFloat", 0.0, 0.0, 1.0, "1 inverts the bump (as the Bump node's Invert)"),
)
# Bump this when the group's content changes (its hash makes old files keep their own copy).
VERSION = 2


class _Builder:
    """Tiny helpers to place and wire nodes in a column layout."""

    def __init__(self, tree):
        self.tree = tree
        self.column = 0

    def node(self, bl_idname, column, row, label="", **props):
        n = self.tree.nodes.new(bl_idname)
        n.location = (column * 200.0, -row * 170.0)
        if label:
            n.label = label
        for k, v in props.items():
            setattr(n, k, v)
        return n

    def feed(self, socket, value):
        if isinstance(value, bpy.types.NodeSocket):
            self.tree.links.new(value, socket)
        else:
            socket.default_value = value

    def vmath(self, op, column, row, a, b=None, label=""):
        n = self.node("ShaderNodeVectorMath", column, row, label, operation=op)
        # Vector Math's inputs share the name "Vector": address them by identifier.
        self.feed(input_socket(n, "Vector"), a)
        if b is not None:
            self.feed(input_socket(n, "Scale" if op == "SCALE" else "Vector_001"), b)
        out = "Value" if op in ("LENGTH", "DOT_PRODUCT", "DISTANCE") else "Vector"
        return n.outputs[out]

    def math(self, op, column, row, a, b=None, c=None, label=""):
        n = self.node("ShaderNodeMath", column, row, label, operation=op)
        for identifier, value in (("Value", a), ("Value_001", b), ("Value_002", c)):
            if value is not None:
                self.feed(input_socket(n, identifier), value)
        return n.outputs["Value"]


def build(tree) -> None:
    for name, socket_type, default, lo, hi, description in INPUTS:
        s = tree.interface.new_socket(name, in_out="INPUT", socket_type=socket_type)
        s.default_value = default
        s.description = description
        if lo is not None:
            s.min_value, s.max_value = lo, hi
    out = tree.interface.new_socket("Normal", in_out="OUTPUT", socket_type="NodeSocketVector")
    out.description = "Bumped normal in world space, for a BSDF's Normal input"

    b = _Builder(tree)
    gi = b.node("NodeGroupInput", 0, 2)
    pu, pv = gi.outputs["Tangent U"], gi.outputs["Tangent V"]
    n = b.vmath("NORMALIZE", 1, 4, gi.outputs["Normal"], label="n")
    # |m| and its guard GUARD (|p_u|^2 + |p_v|^2)  (core.bump.GUARD)
    m_len = b.vmath("LENGTH", 2, 0, b.vmath("CROSS_PRODUCT", 1, 0, pu, pv, label="m = p_u × p_v"), label="|m|")
    tangent2 = b.math("ADD", 2, 1, b.vmath("DOT_PRODUCT", 1, 1, pu, pu), b.vmath("DOT_PRODUCT", 1, 2, pv, pv))
    floor = b.math("MULTIPLY", 3, 1, tangent2, bump_math.GUARD, label="guard")
    a_len = b.math("MAXIMUM", 4, 0, m_len, floor, label="max(|m|, guard)")
    # signed scale: Distance, negated by Invert
    sign = b.math("MULTIPLY_ADD", 1, 6, gi.outputs["Invert"], -2.0, 1.0, label="1 − 2·invert")
    scale = b.math("MULTIPLY", 2, 6, gi.outputs["Distance"], sign, label="distance")
    g = b.node("ShaderNodeSeparateXYZ", 1, 5, "g")
    b.feed(g.inputs["Vector"], gi.outputs["Gradient"])
    g1 = b.math("MULTIPLY", 3, 5, g.outputs["X"], scale, label="g1")
    g2 = b.math("MULTIPLY", 3, 6, g.outputs["Y"], scale, label="g2")
    t1 = b.vmath("SCALE", 4, 3, b.vmath("CROSS_PRODUCT", 2, 3, n, pv, label="n × p_v"), g1, label="g1 (n × p_v)")
    t2 = b.vmath("SCALE", 4, 4, b.vmath("CROSS_PRODUCT", 2, 4, pu, n, label="p_u × n"), g2, label="g2 (p_u × n)")
    t = b.vmath("ADD", 5, 3, t1, t2, label="t")
    tilt = b.math("MULTIPLY", 6, 1, b.vmath("LENGTH", 6, 2, t), bump_math.COT_MAX_TILT, label="|t| cot(max tilt)")
    a = b.math("MAXIMUM", 7, 0, a_len, tilt, label="normal component")
    base = b.vmath("SCALE", 8, 2, n, a, label="a n")
    bumped = b.vmath("NORMALIZE", 9, 3, b.vmath("ADD", 9, 2, base, t), label="n_b")
    # Strength mixes with n, as the Bump node: normalize(s n_b + (1 - s) n)
    s = b.math("MAXIMUM", 6, 7, gi.outputs["Strength"], 0.0, label="strength")
    one_minus = b.math("SUBTRACT", 7, 7, 1.0, s)
    mixed = b.vmath("ADD", 11, 4, b.vmath("SCALE", 10, 4, bumped, s), b.vmath("SCALE", 10, 5, n, one_minus))
    obj_normal = b.vmath("NORMALIZE", 12, 4, mixed, label="object-space normal")
    xf = b.node("ShaderNodeVectorTransform", 13, 4, "to world (as a normal)",
                vector_type="NORMAL", convert_from="OBJECT", convert_to="WORLD")
    b.feed(xf.inputs["Vector"], obj_normal)
    world = b.vmath("NORMALIZE", 14, 4, xf.outputs["Vector"])
    geo = b.node("ShaderNodeNewGeometry", 13, 6, "back faces")
    flip = b.math("MULTIPLY_ADD", 14, 6, geo.outputs["Backfacing"], -2.0, 1.0, label="±1")
    final = b.vmath("SCALE", 15, 4, world, flip, label="flip on back faces")
    go = b.node("NodeGroupOutput", 16, 4)
    b.feed(go.inputs["Normal"], final)


def bump_group():
    """The (shared, pattern-independent) AB Bump shader group, reused when unedited."""
    return get_or_create_group(NAME, "ShaderNodeTree", f"ab-bump-{VERSION}-{bump_math.GUARD!r}-{bump_math.MAX_TILT_DEG!r}", build)
