# SPDX-License-Identifier: GPL-3.0-or-later
"""The "AB Bump" shader groups: the perturbed normal from the analytic gradient, in two models
built by one builder (``build(tree, model)``; no second copy of the frame logic).

Inputs are object-space quantities read from the mesh (dp_du, dp_dv, the exact normal n; for
EXACT also dn_du, dn_dv) and the height group's Gradient (g1, g2) = (dh/du, dh/dv) (and Height
h for EXACT).  In object space (core.bump):

    n_b = normalize( a n + n x (g1 P_v - g2 P_u) ),   a = max(a0, GUARD (|P_u|^2 + |P_v|^2), |t| cot 85deg)

* FIRST_ORDER ("AB Bump"): P = p, a0 = |p_u x p_v| -- the seed's (p_u + g1 n) x (p_v + g2 n)
  with |m| n for p_u x p_v, so g = 0 gives n exactly, also at a collapsed edge;
* EXACT ("AB Bump · Exact"): P_u = p_u + h n_u, P_v = p_v + h n_v (the parallel surface's
  tangents), a0 = n . (P_u x P_v) -- the exact normal of p + h n, no term dropped; a0 <= 0 where
  the surface folds, and the guard then caps the tilt instead of flipping the normal.

n x (g1 P_v - g2 P_u) is g1 (n x P_v) + g2 (P_u x n) with one cross product.  n is used as
interpolated (not normalised) by FIRST_ORDER: a n + t scales with |n|, so its direction does not
depend on it.  EXACT normalises it first: its a0 = n . (P_u x P_v) scales with |n| too, so a0 n
would go as |n|^2 against t's |n| (between a coarse mesh's smooth corner normals |n| drops to
cos of half their angle: 0.92 across 45 degrees, a tenth of the tilt lost).
Blender's Bump-node conventions: Distance scales the gradient (and, for EXACT, h itself: the
surface shaded is p + Distance h n), Invert negates both, Strength mixes with n.  The finished
normal is normalised once, transformed once as a normal (the inverse transpose: right under
non-uniform and negative scale) to world space, and flipped on back faces like Blender's own
normals, for the BSDF's Normal input.
"""

from __future__ import annotations

import bpy

from ..core import bump as bump_math
from .emit import input_socket, socket_by_identifier
from .groups import get_or_create_group

FIRST_ORDER = "FIRST_ORDER"
EXACT = "EXACT"
MODELS = (FIRST_ORDER, EXACT)
NAMES = {FIRST_ORDER: "AB Bump", EXACT: "AB Bump · Exact"}
NAME = NAMES[FIRST_ORDER]
INPUTS = (
    # name, socket type, default, min, max, description
    ("Tangent U", "NodeSocketVector", (1.0, 0.0, 0.0), None, None, "dp/du in object space (attribute dp_du)"),
    ("Tangent V", "NodeSocketVector", (0.0, 1.0, 0.0), None, None, "dp/dv in object space (attribute dp_dv)"),
    ("Normal", "NodeSocketVector", (0.0, 0.0, 1.0), None, None, "Exact unit normal in object space (attribute patch_normal)"),
    ("Gradient", "NodeSocketVector", (0.0, 0.0, 0.0), None, None, "(dd/du, dd/dv), the height's gradient, from an AB Height group"),
    ("Strength", "NodeSocketFloat", 1.0, 0.0, 1.0, "Mix between the surface normal (0) and the bumped normal (1), as the Bump node"),
    ("Distance", "NodeSocketFloat", 1.0, -1000.0, 1000.0, "Multiplier of the height, as the Bump node's Distance"),
    ("Invert", "NodeSocketFloat", 0.0, 0.0, 1.0, "1 inverts the bump (as the Bump node's Invert)"),
)
# The exact model's extra inputs.
EXACT_INPUTS = (
    ("Normal U", "NodeSocketVector", (0.0, 0.0, 0.0), None, None, "dn/du in object space (attribute dn_du)"),
    ("Normal V", "NodeSocketVector", (0.0, 0.0, 0.0), None, None, "dn/dv in object space (attribute dn_dv)"),
    ("Height", "NodeSocketFloat", 0.0, None, None, "d from the AB Height group (the exact model moves p by d·n)"),
)
# Bump this when the group's content changes (its hash makes old files keep their own copy).
VERSION = 4


def inputs_of(model: str):
    """The group inputs of a model (FIRST_ORDER's, plus EXACT_INPUTS for EXACT)."""
    return INPUTS + (EXACT_INPUTS if model == EXACT else ())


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

    def vmath(self, op, column, row, a, b=None, c=None, label=""):
        n = self.node("ShaderNodeVectorMath", column, row, label, operation=op)
        # Vector Math's inputs share the name "Vector": address them by identifier.
        self.feed(input_socket(n, "Vector"), a)
        if b is not None:
            self.feed(input_socket(n, "Scale" if op == "SCALE" else "Vector_001"), b)
        if c is not None:
            self.feed(input_socket(n, "Vector_002"), c)
        out = "Value" if op in ("LENGTH", "DOT_PRODUCT", "DISTANCE") else "Vector"
        return n.outputs[out]

    def math(self, op, column, row, a, b=None, c=None, label=""):
        n = self.node("ShaderNodeMath", column, row, label, operation=op)
        for identifier, value in (("Value", a), ("Value_001", b), ("Value_002", c)):
            if value is not None:
                self.feed(input_socket(n, identifier), value)
        return n.outputs["Value"]


def build(tree, model: str = FIRST_ORDER) -> None:
    if model not in MODELS:
        raise ValueError(f"bump model must be one of {MODELS}, not {model!r}")
    for name, socket_type, default, lo, hi, description in inputs_of(model):
        s = tree.interface.new_socket(name, in_out="INPUT", socket_type=socket_type)
        s.default_value = default
        s.description = description
        if lo is not None:
            s.min_value, s.max_value = lo, hi
    out = tree.interface.new_socket("Normal", in_out="OUTPUT", socket_type="NodeSocketVector")
    out.description = "Bumped normal in world space, for a BSDF's Normal input"

    b = _Builder(tree)
    gi = b.node("NodeGroupInput", 0, 2)
    n = gi.outputs["Normal"]
    if model == EXACT:
        n = b.vmath("NORMALIZE", 1, 2, n, label="unit n (a0 scales with it)")
    # signed scale: Distance, negated by Invert
    sign = b.math("MULTIPLY_ADD", 1, 6, gi.outputs["Invert"], -2.0, 1.0, label="1 − 2·invert")
    scale = b.math("MULTIPLY", 2, 6, gi.outputs["Distance"], sign, label="distance")
    pu, pv = gi.outputs["Tangent U"], gi.outputs["Tangent V"]
    if model == EXACT:
        # the parallel surface's tangents P = p + h n_u (h scaled like the gradient)
        h = b.math("MULTIPLY", 3, 7, gi.outputs["Height"], scale, label="h")
        pu = b.vmath("MULTIPLY_ADD", 4, 0, gi.outputs["Normal U"], h, pu, label="P_u = p_u + h n_u")
        pv = b.vmath("MULTIPLY_ADD", 4, 1, gi.outputs["Normal V"], h, pv, label="P_v = p_v + h n_v")
    g = b.node("ShaderNodeSeparateXYZ", 3, 5, "g")
    b.feed(g.inputs["Vector"], b.vmath("SCALE", 3, 6, gi.outputs["Gradient"], scale, label="scaled gradient"))
    w = b.vmath("SUBTRACT", 5, 4, b.vmath("SCALE", 4, 3, pv, g.outputs["X"], label="g1 P_v"),
                b.vmath("SCALE", 4, 4, pu, g.outputs["Y"], label="g2 P_u"))
    t = b.vmath("CROSS_PRODUCT", 6, 4, n, w, label="t = n × (g1 P_v − g2 P_u)")
    tilt = b.math("MULTIPLY", 7, 3, b.vmath("LENGTH", 7, 4, t), bump_math.COT_MAX_TILT, label="|t| cot(max tilt)")
    m = b.vmath("CROSS_PRODUCT", 5, 0, pu, pv, label="P_u × P_v")
    if model == EXACT:
        a0 = b.vmath("DOT_PRODUCT", 6, 0, n, m, label="n · (P_u × P_v)")
    else:
        a0 = b.vmath("LENGTH", 6, 0, m, label="|m|")
    # the guard GUARD (|P_u|^2 + |P_v|^2)  (core.bump.GUARD)
    tangent2 = b.math("ADD", 6, 1, b.vmath("DOT_PRODUCT", 5, 1, pu, pu), b.vmath("DOT_PRODUCT", 5, 2, pv, pv))
    floor = b.math("MULTIPLY", 7, 1, tangent2, bump_math.GUARD, label="guard")
    a = b.math("MAXIMUM", 8, 1, b.math("MAXIMUM", 8, 0, a0, floor), tilt, label="normal component a")
    bumped = b.vmath("NORMALIZE", 10, 3, b.vmath("MULTIPLY_ADD", 9, 3, n, a, t, label="a n + t"), label="n_b")
    # Strength mixes with n, as the Bump node: normalize(s n_b + (1 - s) n), s clamped to [0, 1]
    mix = b.node("ShaderNodeMix", 11, 4, "strength", data_type="VECTOR", clamp_factor=True)
    b.feed(input_socket(mix, "Factor_Float"), gi.outputs["Strength"])
    b.feed(input_socket(mix, "A_Vector"), n)
    b.feed(input_socket(mix, "B_Vector"), bumped)
    xf = b.node("ShaderNodeVectorTransform", 12, 4, "to world (as a normal)",
                vector_type="NORMAL", convert_from="OBJECT", convert_to="WORLD")
    b.feed(xf.inputs["Vector"], socket_by_identifier(mix.outputs, "Result_Vector"))
    world = b.vmath("NORMALIZE", 13, 4, xf.outputs["Vector"], label="normalise once")
    geo = b.node("ShaderNodeNewGeometry", 12, 6, "back faces")
    flip = b.math("MULTIPLY_ADD", 13, 6, geo.outputs["Backfacing"], -2.0, 1.0, label="±1")
    final = b.vmath("SCALE", 14, 4, world, flip, label="flip on back faces")
    go = b.node("NodeGroupOutput", 15, 4)
    b.feed(go.inputs["Normal"], final)


def bump_group(model: str = FIRST_ORDER):
    """The (shared, pattern-independent) AB Bump shader group of ``model``, reused when unedited."""
    if model not in MODELS:
        raise ValueError(f"bump model must be one of {MODELS}, not {model!r}")
    key = f"ab-bump-{VERSION}-{model}-{bump_math.GUARD!r}-{bump_math.MAX_TILT_DEG!r}"
    return get_or_create_group(NAMES[model], "ShaderNodeTree", key, lambda tree: build(tree, model))
