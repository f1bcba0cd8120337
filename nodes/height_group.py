# SPDX-License-Identifier: GPL-3.0-or-later
"""The "AB Height" node groups: one pattern's height (and gradient) as a node group.

``height_group(hg, 'SHADER')`` is a shader node group "AB Height · <label>" with the group
inputs of ``hg.sockets`` and the outputs

* Height   (FLOAT)  -- h(u, v), the pattern composed with f and q (and faded);
* Gradient (VECTOR) -- (dh/du, dh/dv, 0), the analytic gradient in patch parameters.

``height_group(hg, 'GEOMETRY')`` is the geometry-nodes twin "AB Height · <label> (Geometry)"
with Height only: true displacement needs the value, never the gradient.

A group holds only the chosen pattern's nodes, with no switch over patterns.  Groups are reused
through ``groups.get_or_create_group``; ``set_inputs`` pushes values (e.g.
``HeightSettings.socket_values()``) into a group node or a Geometry Nodes modifier by socket
name.
"""

from __future__ import annotations

import hashlib

import bpy

from ..core.expr.graph import structural_key
from .emit import emit, socket_by_identifier
from .function_group import resolver
from .groups import get_or_create_group
from .layout import arrange

TREE_TYPES = {"SHADER": "ShaderNodeTree", "GEOMETRY": "GeometryNodeTree"}
SOCKET_TYPES = {"VECTOR": "NodeSocketVector", "FLOAT": "NodeSocketFloat"}
NAME_PREFIX = "AB Height · "
HEIGHT = "Height"
GRADIENT = "Gradient"

_XYZ = ("X", "Y", "Z")


FADE_MARK = " · Pole Fade"  # the name's mark of the variant with the pole-fade stage


def variant_label(hg) -> str:
    """"Scales" for the variant a pole fade of 0 uses (``core.height.height_graph(fade=False)``,
    what a new material gets), "Scales · Pole Fade" for the one with the fade stage."""
    return hg.pattern.label + (FADE_MARK if getattr(hg, "fade", None) is True else "")


def group_name(hg, kind: str) -> str:
    """"AB Height · Scales" (shader) or "AB Height · Scales (Geometry)"; with the pole-fade
    stage "AB Height · Scales · Pole Fade" (see ``variant_label``)."""
    name = NAME_PREFIX + variant_label(hg)
    return name + " (Geometry)" if kind == "GEOMETRY" else name


def has_gradient(kind: str) -> bool:
    return kind == "SHADER"


def _graph_outputs(hg, kind: str) -> dict:
    outputs = {HEIGHT: hg.height}
    if has_gradient(kind):
        outputs["dh/du"], outputs["dh/dv"] = hg.gradient
    return outputs


def content_hash(hg, kind: str) -> str:
    """What the group is generated from: kind, pattern key, sockets and the graph itself."""
    text = "\n".join([
        kind,
        str(hg.key),
        repr(tuple(hg.sockets)),
        structural_key(list(_graph_outputs(hg, kind).values())),
    ])
    return hashlib.sha256(text.encode()).hexdigest()


def height_group(hg, kind: str = "SHADER", keep=None):
    """The node group (``bpy.types.NodeTree``) computing ``hg`` for 'SHADER' or 'GEOMETRY';
    ``keep``: the group in use, kept if it is the user's edit of this one (``get_or_create_group``)."""
    if kind not in TREE_TYPES:
        raise ValueError(f"kind must be one of {sorted(TREE_TYPES)}, not {kind!r}")
    return get_or_create_group(
        group_name(hg, kind), TREE_TYPES[kind], content_hash(hg, kind),
        lambda tree: build(tree, hg, kind), keep=keep,
    )


# -- building --------------------------------------------------------------------------------

def _as_vector(value, length: int = 3) -> tuple:
    if isinstance(value, (int, float)):
        value = (value,) * length
    value = tuple(float(v) for v in value)[:length]
    return value + (0.0,) * (length - len(value))


def new_interface_socket(tree, sock):
    """A group input made from a ``core.height.Socket``: type, default, limits, description."""
    item = tree.interface.new_socket(sock.name, in_out="INPUT",
                                     socket_type=SOCKET_TYPES[sock.type])
    item.description = sock.description
    if sock.type == "VECTOR":
        item.default_value = _as_vector(sock.default, len(item.default_value))
    else:
        item.default_value = float(sock.default)
    item.min_value = sock.min
    item.max_value = sock.max
    return item


class _StageInputs:
    """The group's inputs as graph variables, with a Group Input node (and a Separate XYZ per
    vector socket) for each stage that reads them, made on first use: links stay inside their
    stage's frame instead of all fanning out of one node.  Unused sockets are hidden."""

    def __init__(self, tree, in_items):
        self.tree = tree
        self.by_var = {}
        for item, sock in in_items:
            for axis, comp in zip(_XYZ, sock.components):
                if comp:
                    self.by_var[comp] = (item, sock, axis)
        self.group_inputs: dict[str, object] = {}
        self.separates: dict[tuple, object] = {}
        self.stages: dict[str, str] = {}  # node name -> stage, for the layout
        self.used: dict[str, set] = {}  # node name -> identifiers of the outputs in use

    def _node(self, bl_idname, stage, label):
        node = self.tree.nodes.new(bl_idname)
        node.label = label
        self.stages[node.name] = stage
        self.used[node.name] = set()
        return node

    def _output(self, node, identifier):
        self.used[node.name].add(identifier)
        return socket_by_identifier(node.outputs, identifier)

    def __call__(self, var: str, stage: str):
        item, sock, axis = self.by_var[var]  # KeyError: not an input of the group
        group_in = self.group_inputs.get(stage)
        if group_in is None:
            group_in = self._node("NodeGroupInput", stage, "Group Input")
            group_in.width = 200
            self.group_inputs[stage] = group_in
        out = self._output(group_in, item.identifier)
        if sock.type == "FLOAT":
            return out
        sep = self.separates.get((stage, item.identifier))
        if sep is None:
            sep = self._node("ShaderNodeSeparateXYZ", stage, sock.name)
            self.tree.links.new(out, sep.inputs["Vector"])
            self.separates[(stage, item.identifier)] = sep
        return self._output(sep, axis)

    def hide_unused(self):
        for node in (*self.group_inputs.values(), *self.separates.values()):
            used = self.used[node.name]
            for out in node.outputs:
                if out.identifier not in used:
                    out.hide = True


def build(tree, hg, kind: str) -> None:
    """Fill the empty ``tree`` with the group for ``hg`` (used by ``height_group``)."""
    outputs = _graph_outputs(hg, kind)

    new_socket = tree.interface.new_socket
    out_items = {HEIGHT: new_socket(HEIGHT, in_out="OUTPUT", socket_type="NodeSocketFloat")}
    out_items[HEIGHT].description = "Height d(u, v) of the pattern, in object units"
    if has_gradient(kind):
        item = new_socket(GRADIENT, in_out="OUTPUT", socket_type="NodeSocketVector")
        item.description = "(dd/du, dd/dv, 0): the analytic gradient of the height in patch parameters"
        out_items[GRADIENT] = item
    in_items = [(new_interface_socket(tree, s), s) for s in hg.sockets]

    inputs = _StageInputs(tree, in_items)
    emission = emit(tree, outputs, inputs, resolver(outputs.values(), tree.bl_idname))
    inputs.hide_unused()
    if not inputs.group_inputs:  # a constant pattern: the interface still needs its node
        inputs._node("NodeGroupInput", "input", "Group Input")

    group_out = tree.nodes.new("NodeGroupOutput")

    def output(name):
        return socket_by_identifier(group_out.inputs, out_items[name].identifier)

    tree.links.new(emission.sockets[HEIGHT], output(HEIGHT))
    if has_gradient(kind):
        comb = tree.nodes.new("ShaderNodeCombineXYZ")
        comb.label = "(dd/du, dd/dv, 0)"
        tree.links.new(emission.sockets["dh/du"], comb.inputs["X"])
        tree.links.new(emission.sockets["dh/dv"], comb.inputs["Y"])
        comb.inputs["Z"].default_value = 0.0
        tree.links.new(comb.outputs["Vector"], output(GRADIENT))

    stages = dict(inputs.stages)
    for g, node in emission.nodes:
        stages[node.name] = g.stage if g is not None else "output"
    arrange(tree, stages)


# -- pushing values --------------------------------------------------------------------------

def _missing(names, strict: bool, where: str):
    if names and strict:
        raise KeyError(f"{where} has no input named {', '.join(sorted(names))}")


def set_node_inputs(node, values: dict, strict: bool = True) -> None:
    """Set a group node's input default values by socket name."""
    missing = []
    for name, value in values.items():
        sock = node.inputs.get(name)
        if sock is None or not hasattr(sock, "default_value"):
            missing.append(name)
            continue
        current = sock.default_value
        if isinstance(current, (int, float, bool, str)):
            sock.default_value = type(current)(value)
        else:
            sock.default_value = _as_vector(value, len(current))
    _missing(missing, strict, f"node {node.name!r}")


def _modifier_value(item, value, current):
    socket_type = item.socket_type
    if socket_type.startswith("NodeSocketFloat"):
        return float(value)
    if socket_type.startswith("NodeSocketInt"):
        return int(value)
    if socket_type == "NodeSocketBool":
        return bool(value)
    if socket_type.startswith(("NodeSocketVector", "NodeSocketColor", "NodeSocketRotation")):
        length = len(current) if current is not None else len(item.default_value)
        return _as_vector(value, length)
    return value


def _modifier_slot(modifier, identifier):
    """(get, set) for one modifier input.  Blender 5.2 keeps a modifier's inputs in RNA structs
    (``modifier.properties.inputs.<identifier>.value``), 4.x in ID properties
    (``modifier[identifier]``)."""
    inputs = getattr(getattr(modifier, "properties", None), "inputs", None)
    if inputs is not None:
        slot = getattr(inputs, identifier)
        return (lambda: slot.value), (lambda value: setattr(slot, "value", value))
    return (lambda: modifier.get(identifier)), (
        lambda value: modifier.__setitem__(identifier, value))


def modifier_input_target(modifier, name: str):
    """(struct, data path) of a Geometry Nodes modifier's input called ``name``, for
    ``struct.driver_add``/``keyframe_insert`` (the same 5.2 / 4.x split as ``_modifier_slot``);
    None if the group has no such input."""
    item = next((i for i in modifier.node_group.interface.items_tree if i.item_type == "SOCKET"
                 and i.in_out == "INPUT" and i.name == name), None)
    if item is None:
        return None
    inputs = getattr(getattr(modifier, "properties", None), "inputs", None)
    if inputs is not None:
        return getattr(inputs, item.identifier), "value"
    return modifier, f'["{item.identifier}"]'


def set_modifier_inputs(modifier, values: dict, strict: bool = True) -> None:
    """Set a Geometry Nodes modifier's inputs by socket name.

    The inputs are keyed by interface identifier ("Socket_2"): ``modifier["Socket_2"]`` in
    Blender 4.x, ``modifier.properties.inputs.Socket_2.value`` in 5.2.  The identifier is looked
    up from the name, and the value converted to the socket's type (an int stored into a float
    socket's ID property would change the property's type).
    """
    tree = modifier.node_group
    items = {
        item.name: item
        for item in tree.interface.items_tree
        if item.item_type == "SOCKET" and item.in_out == "INPUT"
    }
    missing = []
    for name, value in values.items():
        item = items.get(name)
        if item is None:
            missing.append(name)
            continue
        get, put = _modifier_slot(modifier, item.identifier)
        put(_modifier_value(item, value, get()))
    _missing(missing, strict, f"modifier {modifier.name!r}")
    modifier.id_data.update_tag()


def set_inputs(target, values: dict, strict: bool = True) -> None:
    """Push ``values`` ({socket name: value}) into a group node or a Geometry Nodes modifier."""
    if isinstance(target, bpy.types.Modifier):
        set_modifier_inputs(target, values, strict)
    else:
        set_node_inputs(target, values, strict)


__all__ = [
    "HEIGHT", "GRADIENT", "FADE_MARK", "variant_label", "group_name", "content_hash", "height_group", "build",
    "new_interface_socket", "set_inputs", "set_node_inputs", "set_modifier_inputs", "modifier_input_target",
]
