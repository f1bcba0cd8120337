# SPDX-License-Identifier: GPL-3.0-or-later
"""The "AB Patch Frame" shader groups: the bump's frame evaluated at the shading point's own
(u, v) from the patch's 16 control points (12 four-float face attributes ``patch_net_kk``,
``core.patch_frame.packed_slot``; constant per face),
instead of the mesh's linearly interpolated ``dp_du``, ``dp_dv``, ``patch_normal``.

The nodes are generated from ``core.patch_frame.frame`` -- the same code that is the numpy
reference -- through ``NodeArithmetic``, a backend that adds one Math or Vector Math node per
operation (constants go into socket values, never into nodes).

* "AB Patch Frame" (exact): input UV; outputs (object space) Tangent U, Tangent V, Normal,
  Normal U, Normal V (n_u, n_v: for the exact bump model).  The pole rule needs no pole axis: it
  is ``bezier.unit_normal``'s, from the derivatives (one attribute read fewer: reads are what a
  shading point pays for here, the arithmetic is nearly free -- see ``bench/shading_bench.py
  --frame-cost --floor``).
* "AB Patch Frame (First Order)": the same without Normal U/V, so without p_uu and p_vv --
  about a third fewer nodes, for the first-order model.

Both are reused by content hash (``groups.get_or_create_group``).
"""

from __future__ import annotations

import hashlib

from ..core import patch_frame
from .emit import input_socket, socket_by_identifier
from .groups import get_or_create_group

NAME = "AB Patch Frame"
FIRST_ORDER_NAME = "AB Patch Frame (First Order)"
UV = "UV"
# Bump when the emitted tree changes for the same definition (layout, interface).
VERSION = 3

_X_STEP, _Y_STEP = 190.0, 160.0  # layout grid (node width and height, with room)


class NodeArithmetic:
    """``core.patch_frame``'s arithmetic as shader nodes: values are output sockets, or Python
    floats (constants, written into the consuming input).  Nodes are laid out in columns by
    depth (a node's column is one more than its deepest input's)."""

    def __init__(self, tree, column0: int = 0, origin=(0.0, 0.0)):
        self.tree = tree
        self.column0 = column0
        self.origin = origin
        self._column = {}  # socket pointer -> column
        self._rows = {}  # column -> nodes placed there
        self.nodes = []

    def place(self, node, inputs=(), column=None):
        if column is None:
            column = 1 + max((self._column.get(s.as_pointer(), self.column0) for s in inputs
                              if not isinstance(s, float)), default=self.column0)
        row = self._rows.get(column, 0)
        self._rows[column] = row + 1
        node.location = (self.origin[0] + column * _X_STEP, self.origin[1] - row * _Y_STEP)
        for out in node.outputs:
            self._column[out.as_pointer()] = column
        self.nodes.append(node)
        return node

    def source(self, socket, column=None):
        """Register an existing socket (an input) at ``column`` (default: the first)."""
        self._column[socket.as_pointer()] = self.column0 if column is None else column
        return socket

    def _feed(self, socket, value):
        if isinstance(value, float):
            if socket.type == "VECTOR":
                socket.default_value = (value, value, value)
            else:
                socket.default_value = value
        else:
            self.tree.links.new(value, socket)

    def _node(self, bl_idname, operation, label, args, ids, output):
        node = self.tree.nodes.new(bl_idname)
        node.operation = operation
        node.label = label
        for identifier, value in zip(ids, args):
            self._feed(input_socket(node, identifier), value)
        self.place(node, args)
        return node.outputs[output]

    def _math(self, op, *args):
        return self._node("ShaderNodeMath", op, op.title().replace("_", " "), args,
                          ("Value", "Value_001", "Value_002"), "Value")

    def _vmath(self, op, *args, output="Vector"):
        ids = ("Vector", "Scale") if op == "SCALE" else ("Vector", "Vector_001", "Vector_002")
        return self._node("ShaderNodeVectorMath", op, op.title().replace("_", " "), args, ids, output)

    # scalars
    def mul(self, a, b):
        return self._math("MULTIPLY", a, b)

    def sub(self, a, b):
        return self._math("SUBTRACT", a, b)

    def madd(self, a, b, c):
        return self._math("MULTIPLY_ADD", a, b, c)

    def div(self, a, b):
        return self._math("DIVIDE", a, b)

    def maximum(self, a, b):
        return self._math("MAXIMUM", a, b)

    def less_than(self, a, b):
        return self._math("LESS_THAN", a, b)

    # vectors
    def vadd(self, a, b):
        return self._vmath("ADD", a, b)

    def vsub(self, a, b):
        return self._vmath("SUBTRACT", a, b)

    def vscale(self, a, s):
        return self._vmath("SCALE", a, s)

    def vmadd(self, a, s, c):
        return self._vmath("MULTIPLY_ADD", a, s, c)  # s (a float) converts to (s, s, s)

    def vmix(self, a, b, t):
        node = self.tree.nodes.new("ShaderNodeMix")
        node.data_type = "VECTOR"
        node.clamp_factor = False
        node.label = "Mix"
        # The Mix node's inputs of every data type share names: address them by identifier.
        self._feed(input_socket(node, "Factor_Float"), t)
        self._feed(input_socket(node, "A_Vector"), a)
        self._feed(input_socket(node, "B_Vector"), b)
        self.place(node, (a, b, t))
        return socket_by_identifier(node.outputs, "Result_Vector")

    def cross(self, a, b):
        return self._vmath("CROSS_PRODUCT", a, b)

    def dot(self, a, b):
        return self._vmath("DOT_PRODUCT", a, b, output="Value")

    def length(self, a):
        return self._vmath("LENGTH", a, output="Value")

    def normalize(self, a):
        return self._vmath("NORMALIZE", a)


def emit_frame(tree, uv, exact: bool, origin=(0.0, 0.0)) -> dict:
    """Add the frame's nodes to ``tree`` (a shader tree: a group or a material) and return its
    sockets: the outputs of ``core.patch_frame.frame`` by name (Tangent U ..., and the
    derivatives dp_du, d2p_du2, ...).  ``uv`` is a vector socket giving the patch (u, v); the
    control points are read here from the face attributes."""
    ar = NodeArithmetic(tree, column0=1, origin=origin)
    components = []  # per packed attribute: its four float outputs (R, G, B, Alpha)
    for k, name in enumerate(patch_frame.CONTROL_POINT_NAMES):
        node = tree.nodes.new("ShaderNodeAttribute")
        node.attribute_type = "GEOMETRY"
        node.attribute_name = name
        node.label = f"Net {k}"
        ar.place(node, column=-1)
        rgb = tree.nodes.new("ShaderNodeSeparateXYZ")
        rgb.label = f"Net {k} RGB"
        tree.links.new(node.outputs["Color"], rgb.inputs["Vector"])
        ar.place(rgb, column=0)
        components.append((rgb.outputs["X"], rgb.outputs["Y"], rgb.outputs["Z"], node.outputs["Alpha"]))
    P = [[None] * 4 for _ in range(4)]
    for i in range(4):
        for j in range(4):
            point = tree.nodes.new("ShaderNodeCombineXYZ")
            point.label = f"P{i}{j}"
            for c, axis in enumerate("XYZ"):
                attribute, component = patch_frame.packed_slot(i, j, c)
                tree.links.new(components[attribute][component], point.inputs[axis])
            ar.place(point, column=1)
            P[i][j] = point.outputs["Vector"]
    sep = tree.nodes.new("ShaderNodeSeparateXYZ")
    sep.label = "(u, v)"
    tree.links.new(uv, sep.inputs["Vector"])
    ar.place(sep, column=0)
    return patch_frame.frame(ar, P, sep.outputs["X"], sep.outputs["Y"], exact)


def _build(tree, exact: bool) -> None:
    s = tree.interface.new_socket(UV, in_out="INPUT", socket_type="NodeSocketVector")
    s.description = "The patch parameters (u, v): the UV map UVMap"
    names = patch_frame.EXACT_OUTPUTS if exact else patch_frame.FIRST_ORDER_OUTPUTS
    descriptions = {
        patch_frame.TANGENT_U: "dp/du at the shading point, object space",
        patch_frame.TANGENT_V: "dp/dv at the shading point, object space",
        patch_frame.NORMAL: "Unit normal (its limit at a collapsed edge), object space",
        patch_frame.NORMAL_U: "dn/du, object space",
        patch_frame.NORMAL_V: "dn/dv, object space",
    }
    for name in names:
        s = tree.interface.new_socket(name, in_out="OUTPUT", socket_type="NodeSocketVector")
        s.description = descriptions[name]
    gi = tree.nodes.new("NodeGroupInput")
    gi.location = (-2 * _X_STEP, 0.0)
    out = emit_frame(tree, gi.outputs[UV], exact)
    go = tree.nodes.new("NodeGroupOutput")
    columns = [n.location.x for n in tree.nodes]
    go.location = (max(columns) + _X_STEP, 0.0)
    for name in names:
        tree.links.new(out[name], go.inputs[name])


def content_hash(exact: bool) -> str:
    text = f"ab-patch-frame-{VERSION}-{exact}\n{patch_frame.structural_key(exact)}"
    return hashlib.sha256(text.encode()).hexdigest()


def patch_frame_group(exact: bool = True):
    """The AB Patch Frame shader group (``exact``: with Normal U/V), reused when unedited."""
    return get_or_create_group(NAME if exact else FIRST_ORDER_NAME, "ShaderNodeTree", content_hash(exact),
                               lambda tree: _build(tree, exact))


__all__ = ["NAME", "FIRST_ORDER_NAME", "UV", "NodeArithmetic", "emit_frame", "patch_frame_group",
           "content_hash"]
