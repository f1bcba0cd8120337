# SPDX-License-Identifier: GPL-3.0-or-later
"""Emit an expression graph (``core.expr.graph``) into a Blender node tree.

One ``ShaderNodeMath`` per operation node.  The Math node exists, with the same evaluation
rules, in shader trees (Cycles SVM, EEVEE GLSL) and geometry trees (multi-functions), so one
emitter serves both.  Constants do not become nodes: they are written into the default value of
the input they feed.  Variables are not nodes either: they are read from ``sources``, sockets
the caller provides (Group Input outputs, Separate XYZ outputs, ...), possibly one per stage.

The graph's operators map one to one onto Math operations:

    add ADD   sub SUBTRACT   mul MULTIPLY   div DIVIDE   pow POWER   min MINIMUM   max MAXIMUM
    lt LESS_THAN   sin SINE   cos COSINE   exp EXPONENT   sqrt SQRT   abs ABSOLUTE
    floor FLOOR   fract FRACT   sign SIGN   neg -> MULTIPLY by -1

and the edge cases the graph (and ``numpy_eval``) assume are Blender's own: x/0 = 0,
sqrt(x<0) = 0, pow(x<0, non-integer) = 0, fract(x) = x - floor(x) (also for x < 0),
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

from ..core.expr.graph import topological

MATH_NODE = "ShaderNodeMath"
VALUE_NODE = "ShaderNodeValue"

# graph op -> Math node operation
OPERATIONS = {
    "add": "ADD",
    "sub": "SUBTRACT",
    "mul": "MULTIPLY",
    "div": "DIVIDE",
    "pow": "POWER",
    "min": "MINIMUM",
    "max": "MAXIMUM",
    "lt": "LESS_THAN",
    "neg": "MULTIPLY",  # x * -1
    "sin": "SINE",
    "cos": "COSINE",
    "exp": "EXPONENT",
    "sqrt": "SQRT",
    "abs": "ABSOLUTE",
    "floor": "FLOOR",
    "fract": "FRACT",
    "sign": "SIGN",
}

# identifiers of the Math node's first two inputs (all three are *named* "Value")
_INPUT_IDS = ("Value", "Value_001")

_LABEL_FORMATS = {
    "add": "{0} + {1}",
    "sub": "{0} − {1}",
    "mul": "{0} × {1}",
    "div": "{0} ÷ {1}",
    "pow": "{0} ^ {1}",
    "min": "min({0}, {1})",
    "max": "max({0}, {1})",
    "lt": "{0} < {1}",
    "neg": "−{0}",
    "sin": "sin {0}",
    "cos": "cos {0}",
    "exp": "exp {0}",
    "sqrt": "√{0}",
    "abs": "|{0}|",
    "floor": "floor {0}",
    "fract": "fract {0}",
    "sign": "sign {0}",
}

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
    text = _LABEL_FORMATS[n.op].format(*(_operand(a) for a in n.args))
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


def _math_node(tree, n, socket_of):
    node = tree.nodes.new(MATH_NODE)
    # Rename at once: Blender finds a free "Math.NNN" by scanning every node for every
    # candidate number, quadratic per new node once thousands exist; with each node renamed,
    # "Math" is always free.  (Every RNA edit re-runs the tree update, linear in the tree, so
    # only what differs from the new node's defaults is set, and values go in by foreach_set.)
    node.name = f"{n.op} {n.id}"
    operation = OPERATIONS[n.op]
    if node.operation != operation:
        node.operation = operation
    if node.use_clamp:
        node.use_clamp = False
    node.label = label(n)
    args = list(n.args)
    if n.op == "neg":
        args.append(None)  # the constant -1
    constants = {}
    for identifier, a in zip(_INPUT_IDS, args):
        if a is None:
            constants[identifier] = -1.0
        elif a.op == "const":
            constants[identifier] = a.value
        else:
            tree.links.new(socket_of(a, n.stage), input_socket(node, identifier))
    if constants:
        node.inputs.foreach_set(
            "default_value", [constants.get(s.identifier, s.default_value) for s in node.inputs])
    return node


def emit(tree, outputs: dict, sources) -> Emission:
    """Add the nodes computing ``outputs`` (name -> graph Node) to ``tree``.

    ``sources`` gives the Blender socket of every variable the outputs depend on: either a
    dict {variable name: socket}, or a callable ``sources(name, stage)`` called with the stage
    of the node that reads the variable (so a caller can give each stage its own input nodes;
    'output' for an output that is a variable).  A missing variable raises KeyError naming it.
    An output that is a constant gets a Value node (the only case where a constant becomes a
    node).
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

    for n in topological(list(outputs.values())):
        if n.op in ("const", "var"):
            continue
        node = _math_node(tree, n, socket_of)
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


def emit_graph(tree, outputs: dict, sources: dict) -> dict:
    """``emit`` returning only the output sockets: {output name: NodeSocket}."""
    return emit(tree, outputs, sources).sockets


__all__ = ["OPERATIONS", "Emission", "emit", "emit_graph", "input_socket", "label", "format_number"]
