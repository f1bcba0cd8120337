# SPDX-License-Identifier: GPL-3.0-or-later
"""Emit an expression graph (``core.expr.graph``) into a Blender node tree.

One ``ShaderNodeMath`` per operation node.  The Math node exists, with the same evaluation
rules, in shader trees (Cycles SVM, EEVEE GLSL) and geometry trees (multi-functions), so one
emitter serves both.  Constants do not become nodes: they are written into the default value of
the input they feed.  Variables are not nodes either: they are read from ``sources``, sockets
the caller provides (Group Input outputs, Separate XYZ outputs, ...), possibly one per stage.

The graph's operations map one to one onto Math operations (each record's ``math`` in
``core.expr.ops``; neg is MULTIPLY by the record's constant -1), except ``hash3`` -> Combine
XYZ + White Noise Texture (3D, Value) and ``call`` -> a group node of the function's own group
(``function_group``); the edge cases the graph (and ``numpy_eval``) assume are Blender's own:
x/0 = 0, sqrt(x<0) = 0, pow(x<0, non-integer) = 0, fract(x) = x - floor(x) (also for x < 0),
sign(0) = 0, lt(a, a) = 0.  Verified against the sources (Cycles ``svm_math``, the
multi-function ``NOD_math_functions.hh``, GLSL ``gpu_shader_common_math.glsl``) and by tests
in geometry nodes and Cycles.  Two differences no pattern relies on: EEVEE's POWER rounds an
exponent within 0.001 of an integer for a negative base (numpy gives 0), and on the GPU
(EEVEE, Cycles GPU) pow(0, negative) is 0 where the CPU and numpy give inf.  All backends
compute in float32 (constants are stored as float32 in the sockets), numpy in float64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..core.expr.graph import function_of, topological
from ..core.expr.ops import OPS

MATH_NODE = "ShaderNodeMath"
VALUE_NODE = "ShaderNodeValue"
COMBINE_NODE = "ShaderNodeCombineXYZ"
WHITE_NOISE_NODE = "ShaderNodeTexWhiteNoise"  # in shader and geometry trees alike
GROUP_NODES = {"ShaderNodeTree": "ShaderNodeGroup", "GeometryNodeTree": "GeometryNodeGroup"}

# graph op -> Math node operation (the records' ``math``; the others have emitters of their own)
OPERATIONS = {op.name: op.math for op in OPS.values() if op.math is not None}

# identifiers of the Math node's first two inputs (all three are *named* "Value")
_INPUT_IDS = ("Value", "Value_001")

_MAX_LABEL = 63  # Blender keeps 64 bytes including the terminator


@dataclass
class Emission:
    """What ``emit`` made: output sockets by name, and every node it created.

    ``nodes`` pairs each created Blender node with the graph node it computes (``None`` for the
    Value node of a constant output), in creation order -- which is a topological order.
    """

    sockets: dict = field(default_factory=dict)
    nodes: list = field(default_factory=list)


def format_number(x: float) -> str:
    """Short, readable text for a constant: 0.5, -1, 2π, 1e-05."""
    if x != 0.0:
        k = x / math.pi
        if abs(k - round(k)) < 1e-12 and abs(round(k)) <= 16:
            k = int(round(k))
            return {1: "π", -1: "−π"}.get(k, f"{k}π")
    text = f"{x:.4g}"
    return text.replace("-", "−")


def _operand(n) -> str:
    if n.op == "const":
        return format_number(n.value)
    if n.op == "var":
        return n.name
    return "…"


def label(n) -> str:
    """The node label: the operation with its named or constant operands, e.g. ``L11 × u``."""
    text = OPS[n.op].label.format(*(_operand(a) for a in n.args))
    if len(text.encode()) > _MAX_LABEL:
        text = text.encode()[:_MAX_LABEL].decode(errors="ignore")
    return text


def socket_by_identifier(sockets, identifier: str):
    """The socket of ``sockets`` with this identifier (names can repeat, identifiers cannot)."""
    for sock in sockets:
        if sock.identifier == identifier:
            return sock
    raise KeyError(f"no socket {identifier!r}")


def input_socket(node, identifier: str):
    """``node``'s input with this identifier.  Needed where several inputs share a name (the
    Math node's three inputs are all called "Value": identifiers Value, Value_001, Value_002;
    Vector Math's Vector, Vector_001, ...), which name lookup cannot tell apart."""
    try:
        return socket_by_identifier(node.inputs, identifier)
    except KeyError:
        raise KeyError(f"{node.bl_idname} has no input {identifier!r}") from None


RENAME_FROM = 256  # nodes in the tree from which a new node is renamed at once (see below)


def _operation_values():
    """Math operation identifier -> its RNA enum value (what ``foreach_set`` writes)."""
    import bpy

    items = bpy.types.ShaderNodeMath.bl_rna.properties["operation"].enum_items
    return {item.identifier: item.value for item in items}


def _math_arguments(n):
    args = list(n.args)
    if OPS[n.op].math_constant is not None:
        args.append(None)  # the record's constant (neg: x × −1)
    return list(zip(_INPUT_IDS, args))


def _new_math_node(tree, n, set_operation: bool):
    """A Math node for ``n`` with its label and constant inputs, not yet linked.

    Every RNA edit that changes a node tree (a new node, a link, a name, an operation, one
    socket value) re-runs the tree's update, which is linear in the tree: that is why building
    through the Python API is quadratic.  So only what cannot be batched is set per node; the
    operation is set for all Math nodes at once by ``foreach_set`` (``set_operation=False``),
    constants by one ``foreach_set`` per node (no update), labels cost no update.  Blender
    finds a free default name "Math.NNN" by trying numbers in turn, quadratic per node in a
    large tree; there a node is renamed at once (one more update, cheaper from about
    RENAME_FROM nodes on)."""
    node = tree.nodes.new(MATH_NODE)
    if len(tree.nodes) >= RENAME_FROM:
        node.name = f"{n.op} {n.id}"
    if set_operation and node.operation != OPERATIONS[n.op]:
        node.operation = OPERATIONS[n.op]
    if node.use_clamp:
        node.use_clamp = False
    node.label = label(n)
    constants = {}
    for identifier, a in _math_arguments(n):
        if a is None:
            constants[identifier] = OPS[n.op].math_constant
        elif a.op == "const":
            constants[identifier] = a.value
    if constants:
        node.inputs.foreach_set(
            "default_value", [constants.get(s.identifier, s.default_value) for s in node.inputs])
    return node


def _link_math_node(tree, node, n, socket_of):
    for identifier, a in _math_arguments(n):
        if a is not None and a.op != "const":
            tree.links.new(socket_of(a, n.stage), input_socket(node, identifier))


def _set_or_link(tree, node, identifier, a, socket_of, stage, constants):
    if a.op == "const":
        constants[identifier] = a.value
    else:
        tree.links.new(socket_of(a, stage), input_socket(node, identifier))


def _white_noise(tree, n, socket_of):
    """hash3(a, b, c): Combine XYZ -> White Noise Texture (3D) -> Value.  Two nodes; returns
    them and the output socket."""
    comb = tree.nodes.new(COMBINE_NODE)
    comb.name = f"hash3 {n.id} xyz"
    constants = {}
    for axis, a in zip("XYZ", n.args):
        _set_or_link(tree, comb, axis, a, socket_of, n.stage, constants)
    for axis, value in constants.items():
        comb.inputs[axis].default_value = value
    noise = tree.nodes.new(WHITE_NOISE_NODE)
    noise.name = f"hash3 {n.id}"
    noise.label = "hash(i, j, salt)"
    if noise.noise_dimensions != "3D":
        noise.noise_dimensions = "3D"
    tree.links.new(comb.outputs["Vector"], noise.inputs["Vector"])
    return [comb, noise], noise.outputs["Value"]


# the emitters of the operations with no Math node operation (``Op.math`` None):
# (tree, graph node, socket_of) -> (the nodes made, the output socket)
NODE_EMITTERS = {"hash3": _white_noise}


def _group_call(tree, n, socket_of, function_tree):
    """The group node of a call site: the function's node group, its inputs linked or set."""
    fn, _ = function_of(n)
    if function_tree is None:
        raise ValueError(f"the graph calls {fn.label}, but no function_tree was given")
    node = tree.nodes.new(GROUP_NODES[tree.bl_idname])
    node.name = f"call {n.id}"
    node.label = fn.label
    node.node_tree = function_tree(fn)
    constants = {}
    for param, a in zip(fn.params, n.args):
        identifier = node.inputs[param].identifier
        _set_or_link(tree, node, identifier, a, socket_of, n.stage, constants)
    for identifier, value in constants.items():
        input_socket(node, identifier).default_value = value
    return node


def emit(tree, outputs: dict, sources, function_tree=None) -> Emission:
    """Add the nodes computing ``outputs`` (name -> graph Node) to ``tree``.

    ``sources`` gives the Blender socket of every variable the outputs depend on: either a
    dict {variable name: socket}, or a callable ``sources(name, stage)`` called with the stage
    of the node that reads the variable (so a caller can give each stage its own input nodes;
    'output' for an output that is a variable).  A missing variable raises KeyError naming it.
    An output that is a constant gets a Value node (the only case where a constant becomes a
    node).  ``hash3`` becomes a Combine XYZ and a White Noise Texture; a ``call`` becomes one
    group node per call site (function and arguments), whose node group
    ``function_tree(fn)`` gives (built once per function, see ``function_group``).
    """
    if callable(sources):
        lookup = sources
    else:
        def lookup(name, stage):
            return sources[name]
    resolved: dict[tuple, object] = {}

    def source(name, stage):
        key = (name, stage)
        if key not in resolved:
            try:
                resolved[key] = lookup(name, stage)
            except KeyError:
                raise KeyError(f"no source socket for graph input {name!r}") from None
        return resolved[key]

    emission = Emission()
    sockets: dict[int, object] = {}

    def socket_of(a, stage):
        return source(a.name, stage) if a.op == "var" else sockets[a.id]

    order = [n for n in topological(list(outputs.values())) if n.op not in ("const", "var")]
    # Pass 1: every Math node, before any other node exists (so that one foreach_set over the
    # tree's nodes can set all operations); pass 2: the other nodes and all links.
    batch = all(node.bl_idname == MATH_NODE for node in tree.nodes)
    before = len(tree.nodes)
    maths = {n.id: _new_math_node(tree, n, set_operation=not batch)
             for n in order if n.op in OPERATIONS}
    if batch and maths:
        values = _operation_values()
        current = [0] * len(tree.nodes)
        tree.nodes.foreach_get("operation", current)
        for k, n in enumerate(n for n in order if n.op in OPERATIONS):
            current[before + k] = values[OPERATIONS[n.op]]
        tree.nodes.foreach_set("operation", current)
    sites: dict[tuple, object] = {}  # (function, argument ids) -> its group node
    for n in order:
        if n.op in NODE_EMITTERS:
            made, sockets[n.id] = NODE_EMITTERS[n.op](tree, n, socket_of)
            emission.nodes += [(n, node) for node in made]
            continue
        if n.op == "call":
            fn, k = function_of(n)
            site = (fn.key, tuple(a.id for a in n.args))
            node = sites.get(site)
            if node is None:
                node = sites[site] = _group_call(tree, n, socket_of, function_tree)
                emission.nodes.append((n, node))
            sockets[n.id] = node.outputs[fn.names[k]]
            continue
        node = maths[n.id]
        _link_math_node(tree, node, n, socket_of)
        sockets[n.id] = node.outputs["Value"]
        emission.nodes.append((n, node))
    for name, n in outputs.items():
        if n.op == "const":
            node = tree.nodes.new(VALUE_NODE)
            node.label = f"{name} = {format_number(n.value)}"
            node.outputs["Value"].default_value = n.value
            emission.nodes.append((None, node))
            emission.sockets[name] = node.outputs["Value"]
        else:
            emission.sockets[name] = socket_of(n, "output")
    return emission


def emit_graph(tree, outputs: dict, sources: dict, function_tree=None) -> dict:
    """``emit`` returning only the output sockets: {output name: NodeSocket}."""
    return emit(tree, outputs, sources, function_tree).sockets


__all__ = ["OPERATIONS", "NODE_EMITTERS", "Emission", "emit", "emit_graph", "input_socket", "label", "format_number"]
