# SPDX-License-Identifier: GPL-3.0-or-later
"""Materials that shade the teapot with a height pattern.

``ANALYTIC``: Principled BSDF whose Normal is the AB Bump group fed by the mesh's exact
tangents and normal and the AB Height group's analytic gradient.  ``BUMP_NODE``: the same
height (the group's Height output) through Blender's own Bump node, Distance 1 -- what an
artist would otherwise use; kept for the comparison.

Nodes the add-on manages are found again by name (``AB Height``, ``AB Bump`` ...), so a material
is rebuilt in place rather than duplicated, and anything else the user added is left alone.
"""

from __future__ import annotations

import bpy

from ..nodes.bump_group import bump_group
from ..nodes.height_group import GRADIENT, HEIGHT, height_group

ANALYTIC = "ANALYTIC"
BUMP_NODE = "BUMP_NODE"
METHODS = (ANALYTIC, BUMP_NODE)

HEIGHT_NODE = "AB Height"
BUMP_NODE_NAME = "AB Bump"
BSDF_NODE = "AB BSDF"
OUTPUT_NODE = "AB Output"
MESH_ATTRIBUTES = ("UVMap", "dp_du", "dp_dv", "patch_normal", "pole_axis")  # what the material reads
METHOD_KEY = "analytic_bump_method"

BASE_COLOR = (0.80, 0.78, 0.72, 1.0)  # glazed porcelain
ROUGHNESS = 0.3


def missing_attributes(mesh) -> list[str]:
    """Names the bump material needs that ``mesh`` lacks (an empty list when all are there)."""
    have = set(mesh.attributes.keys()) | set(mesh.uv_layers.keys())
    return [name for name in MESH_ATTRIBUTES if name not in have]


def new_material(name: str, method: str = ANALYTIC):
    material = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        material.use_nodes = True  # a new 4.x material has no node tree until this
    material[METHOD_KEY] = method
    return material


def _node(tree, bl_idname, name, location, label=None, setup=None):
    """The managed node called ``name``, made (placed, labelled, ``setup`` run) if missing.
    An existing one keeps where the user put it and how the user set it."""
    node = tree.nodes.get(name)
    if node is not None and node.bl_idname == bl_idname:
        return node
    if node is not None:
        tree.nodes.remove(node)
    node = tree.nodes.new(bl_idname)
    node.name = name
    node.label = label or name
    node.location = location
    if setup is not None:
        setup(node)
    return node


def _attribute(tree, attribute, location):
    node = _node(tree, "ShaderNodeAttribute", f"AB Attribute {attribute}", location, attribute)
    node.attribute_type = "GEOMETRY"
    node.attribute_name = attribute
    return node


def build(material, hg, method: str = ANALYTIC):
    """(Re)build the managed nodes of ``material`` for the height graph ``hg``; returns the
    AB Height group node (whose inputs the settings drive)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}")
    tree = material.node_tree
    links = tree.links
    uv = _node(tree, "ShaderNodeUVMap", "AB UV", (-900, 0), "UVMap")
    uv.uv_map = "UVMap"  # the patch parameters (u, v)
    pole = _attribute(tree, "pole_axis", (-900, -200))
    height = _node(tree, "ShaderNodeGroup", HEIGHT_NODE, (-600, 0), "AB Height")
    height.node_tree = height_group(hg, "SHADER")
    links.new(uv.outputs["UV"], height.inputs["UV"])
    links.new(pole.outputs["Vector"], height.inputs["Pole Axis"])
    bsdf = tree.nodes.get(BSDF_NODE)
    if bsdf is None:
        # Adopt the material's own Principled BSDF (a new material has one) or make one.
        bsdf = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled"), None)
        if bsdf is None:
            bsdf = tree.nodes.new("ShaderNodeBsdfPrincipled")
        bsdf.name = BSDF_NODE
        bsdf.location = (300, 0)
        bsdf.inputs["Base Color"].default_value = BASE_COLOR
        bsdf.inputs["Roughness"].default_value = ROUGHNESS
    if method == ANALYTIC:
        bump = _node(tree, "ShaderNodeGroup", BUMP_NODE_NAME, (-250, 0), "AB Bump")
        bump.node_tree = bump_group()
        for socket, attribute, y in (("Tangent U", "dp_du", 300), ("Tangent V", "dp_dv", 150),
                                     ("Normal", "patch_normal", 450)):
            links.new(_attribute(tree, attribute, (-600, y)).outputs["Vector"], bump.inputs[socket])
        links.new(height.outputs[GRADIENT], bump.inputs["Gradient"])
        links.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
    else:
        def setup(node):
            node.invert = False
            node.inputs["Strength"].default_value = 1.0
            node.inputs["Distance"].default_value = 1.0  # 5.x defaults to 0.001; h is in object units

        bump = _node(tree, "ShaderNodeBump", BUMP_NODE_NAME, (-250, 0), "Bump (Blender)", setup)
        links.new(height.outputs[HEIGHT], bump.inputs["Height"])
        links.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
    output = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial" and n.is_active_output), None)
    if output is None:
        output = _node(tree, "ShaderNodeOutputMaterial", OUTPUT_NODE, (550, 0), "Material Output")
    links.new(bsdf.outputs["BSDF"], output.inputs["Surface"])
    material[METHOD_KEY] = method
    return height


def height_node(material):
    """The managed AB Height group node of a material, or None."""
    if material is None or material.node_tree is None:
        return None
    node = material.node_tree.nodes.get(HEIGHT_NODE)
    return node if node is not None and node.bl_idname == "ShaderNodeGroup" else None
