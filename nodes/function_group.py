# SPDX-License-Identifier: GPL-3.0-or-later
"""Node groups for ``core.expr.graph.Function``: a sub-graph built once and instanced.

A pattern that repeats one structure (Rough's noise octave, six times) calls a Function; the
emitter makes one group node per call site and this module builds the function's group once
per content (function key, tree type, outputs in use), reused through
``groups.get_or_create_group`` like every generated group.  Building a few small trees instead
of one large one is also what keeps the first build fast: each node the Python API adds costs
time linear in the size of its tree.

The group's inputs are the function's parameters (FLOAT, by name), its outputs those of the
function's outputs the caller uses (by name): a Geometry Nodes caller needs the values only,
a shader caller the derivatives too.
"""

from __future__ import annotations

import hashlib

from ..core.expr.graph import function_of, topological
from .emit import emit, socket_by_identifier
from .groups import get_or_create_group
from .layout import arrange

NAME_PREFIX = "AB Function · "
SUFFIX = {"ShaderNodeTree": "", "GeometryNodeTree": " (Geometry)"}


def group_name(fn, tree_type: str) -> str:
    return NAME_PREFIX + fn.label + SUFFIX[tree_type]


def used_outputs(nodes) -> dict:
    """{function key: (Function, sorted output indices)} of the calls reachable from ``nodes``."""
    used: dict[str, tuple] = {}
    for n in topological(list(nodes)):
        if n.op == "call":
            fn, k = function_of(n)
            entry = used.setdefault(fn.key, (fn, set()))
            entry[1].add(k)
    return {key: (fn, tuple(sorted(ks))) for key, (fn, ks) in used.items()}


def content_hash(fn, tree_type: str, outputs: tuple) -> str:
    text = f"function\n{tree_type}\n{fn.key}\n{outputs!r}"
    return hashlib.sha256(text.encode()).hexdigest()


def function_group(fn, tree_type: str, outputs: tuple):
    """The node group computing outputs ``outputs`` (indices) of ``fn`` in a ``tree_type``."""
    return get_or_create_group(group_name(fn, tree_type), tree_type,
                               content_hash(fn, tree_type, outputs),
                               lambda tree: build(tree, fn, outputs))


def resolver(nodes, tree_type: str):
    """``function_tree(fn)`` for ``emit``: the group of each function the graph ``nodes``
    calls, with exactly the outputs it uses."""
    used = used_outputs(nodes)
    made: dict[str, object] = {}  # one lookup per function, not one per call site

    def function_tree(fn):
        if fn.key not in made:
            made[fn.key] = function_group(fn, tree_type, used[fn.key][1])
        return made[fn.key]

    return function_tree


def build(tree, fn, outputs: tuple) -> None:
    new_socket = tree.interface.new_socket
    for param in fn.params:
        new_socket(param, in_out="INPUT", socket_type="NodeSocketFloat")
    out_items = {}
    for k in outputs:
        out_items[k] = new_socket(fn.names[k], in_out="OUTPUT", socket_type="NodeSocketFloat")
    made = []  # the Group Input, made on first use: emit adds its Math nodes first

    def sources(name, stage):
        if not made:
            node = tree.nodes.new("NodeGroupInput")
            node.label = "Group Input"
            made.append(node)
        if name not in fn.params:
            raise KeyError(name)
        return made[0].outputs[name]

    graph_outputs = {fn.names[k]: fn.outputs[k] for k in outputs}
    emission = emit(tree, graph_outputs, sources, resolver(graph_outputs.values(), tree.bl_idname))
    if not made:
        sources(fn.params[0], "input")
    group_in = made[0]
    group_out = tree.nodes.new("NodeGroupOutput")
    for k in outputs:
        target = socket_by_identifier(group_out.inputs, out_items[k].identifier)
        tree.links.new(emission.sockets[fn.names[k]], target)
    used = {link.from_socket.identifier for link in tree.links if link.from_node == group_in}
    for out in group_in.outputs:
        if out.identifier not in used:
            out.hide = True
    stages = {group_in.name: "input"}
    for g, node in emission.nodes:
        stages[node.name] = g.stage if g is not None else "output"
    arrange(tree, stages)


__all__ = ["NAME_PREFIX", "group_name", "used_outputs", "function_group", "resolver", "build"]
