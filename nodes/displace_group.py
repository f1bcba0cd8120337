# SPDX-License-Identifier: GPL-3.0-or-later
"""The "AB Displace · <pattern>" Geometry Nodes group: true displacement p + h n.

It reads the teapot's point attributes -- ``patch_uv`` (the patch parameters, also on loose
vertices), ``pole_axis`` (for the pole fade) and ``patch_normal`` (the exact normal n) -- runs the
pattern's "AB Height · <pattern> (Geometry)" group, moves every point by h n, and drops the
custom normals so the displaced surface is shaded with its own normals.  Its inputs are the
height group's, minus UV and Pole Axis (read from the mesh), so one ``socket_values()`` dict
drives the bump material and this modifier alike.
"""

from __future__ import annotations

from .groups import HASH_KEY, get_or_create_group
from .height_group import HEIGHT, height_group, new_interface_socket, variant_label

NAME_PREFIX = "AB Displace · "
FROM_MESH = {"UV": "patch_uv", "Pole Axis": "pole_axis"}  # height input -> point attribute
NORMAL_ATTRIBUTE = "patch_normal"
VERSION = 1


def group_name(hg) -> str:
    return NAME_PREFIX + variant_label(hg)  # "... · Pole Fade" with the pole-fade stage


def parameter_sockets(hg):
    """The height sockets a user sets (everything but what is read from the mesh)."""
    return tuple(s for s in hg.sockets if s.name not in FROM_MESH)


def build(tree, hg) -> None:
    tree.is_modifier = True  # offered in Add Modifier › Geometry Nodes (GeometryNodeTree, 4.0+)
    tree.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    for sock in parameter_sockets(hg):
        new_interface_socket(tree, sock)
    tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    nodes, links = tree.nodes, tree.links

    def at(node, x, y, label=""):
        node.location = (x, y)
        if label:
            node.label = label
        return node

    gi = at(nodes.new("NodeGroupInput"), -600, 0)
    height = at(nodes.new("GeometryNodeGroup"), -100, 0, "h = d(f(q(u, v)))")
    height.node_tree = height_group(hg, "GEOMETRY")
    for sock in parameter_sockets(hg):
        links.new(gi.outputs[sock.name], height.inputs[sock.name])
    for i, (socket_name, attribute) in enumerate(FROM_MESH.items()):
        read = at(nodes.new("GeometryNodeInputNamedAttribute"), -400, -300 - 150 * i, attribute)
        read.data_type = "FLOAT_VECTOR"
        read.inputs["Name"].default_value = attribute
        links.new(read.outputs["Attribute"], height.inputs[socket_name])
    normal = at(nodes.new("GeometryNodeInputNamedAttribute"), -400, 300, NORMAL_ATTRIBUTE)
    normal.data_type = "FLOAT_VECTOR"
    normal.inputs["Name"].default_value = NORMAL_ATTRIBUTE
    unit = at(nodes.new("ShaderNodeVectorMath"), -200, 300, "n")
    unit.operation = "NORMALIZE"
    links.new(normal.outputs["Attribute"], unit.inputs["Vector"])
    offset = at(nodes.new("ShaderNodeVectorMath"), 100, 200, "d·n")
    offset.operation = "SCALE"
    links.new(unit.outputs["Vector"], offset.inputs["Vector"])
    links.new(height.outputs[HEIGHT], offset.inputs["Scale"])
    move = at(nodes.new("GeometryNodeSetPosition"), 300, 0, "p + d·n")
    links.new(gi.outputs["Geometry"], move.inputs["Geometry"])
    links.new(offset.outputs["Vector"], move.inputs["Offset"])
    # The exact normals of p no longer fit p + h n: drop them, shade with the surface's own.
    drop = at(nodes.new("GeometryNodeRemoveAttribute"), 500, 0, "drop custom normals")
    drop.inputs["Name"].default_value = "custom_normal"
    links.new(move.outputs["Geometry"], drop.inputs["Geometry"])
    smooth = at(nodes.new("GeometryNodeSetShadeSmooth"), 700, 0)
    links.new(drop.outputs["Geometry"], smooth.inputs["Geometry"])
    go = at(nodes.new("NodeGroupOutput"), 900, 0)
    links.new(smooth.outputs["Geometry"], go.inputs["Geometry"])


def displace_group(hg, keep=None):
    """The AB Displace group for ``hg`` (a core.height.HeightGraph), reused when unedited;
    ``keep``: the group in use, kept if it is the user's edit of this one."""
    return get_or_create_group(group_name(hg), "GeometryNodeTree", f"ab-displace-{VERSION}-{hg.key}",
                               lambda tree: build(tree, hg), keep=keep)


def is_displace_group(tree) -> bool:
    """Whether ``tree`` is a generated AB Displace group (or the user's edit of one)."""
    return (tree is not None and tree.bl_idname == "GeometryNodeTree" and tree.get(HASH_KEY) is not None
            and tree.name.startswith(NAME_PREFIX))
