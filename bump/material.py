# SPDX-License-Identifier: GPL-3.0-or-later
"""Materials that shade the teapot with a height pattern.

``ANALYTIC``: Principled BSDF whose Normal is the AB Bump group fed by the mesh's exact
tangents and normal and the AB Height group's analytic gradient.  ``BUMP_NODE``: the same
height (the group's Height output) through Blender's own Bump node, Distance 1 -- what an
artist would otherwise use; kept for the comparison.  ``HEIGHT_ONLY``: the height group beside
the BSDF, which shades with the surface's own normal -- a material that takes the height
elsewhere (the benchmarks feed it to Cycles' own displacement: bench/cycles_dicing.py).

Nodes the add-on manages are found again by name (``AB Height``, ``AB Bump`` ...), so a material
is rebuilt in place rather than duplicated, and anything else the user added is left alone.
"""

from __future__ import annotations

import bpy

from ..nodes import groups as node_groups
from ..nodes.bump_group import EXACT, FIRST_ORDER, MODELS, bump_group
from ..nodes.height_group import GRADIENT, HEIGHT, height_group
from ..core import patch_frame
from ..nodes.patch_frame_group import patch_frame_group
from ..mesh.build import CONTROL_POINTS, upgrade_control_points
from ..studio import compat

ANALYTIC = "ANALYTIC"
BUMP_NODE = "BUMP_NODE"
HEIGHT_ONLY = "HEIGHT_ONLY"  # the height group, no bump on the BSDF's normal
METHODS = (ANALYTIC, BUMP_NODE, HEIGHT_ONLY)

HEIGHT_NODE = "AB Height"
BUMP_NODE_NAME = "AB Bump"
BSDF_NODE = "AB BSDF"
OUTPUT_NODE = "AB Output"
MESH_ATTRIBUTES = ("UVMap", "dp_du", "dp_dv", "patch_normal", "pole_axis")  # what the MESH frame reads
# What the PATCH frame reads: its frame comes from the control points, not dp_du, dp_dv,
# patch_normal (14 names: EEVEE reads at most 15 per material, Blender's GPU_ATTR_MAX).
PATCH_ATTRIBUTES = ("UVMap", "pole_axis") + CONTROL_POINTS
METHOD_KEY = "analytic_bump_method"
# The bump model of an ANALYTIC material ('FIRST_ORDER' | 'EXACT', nodes.bump_group): the
# source's setting for its own material, always 'EXACT' for an analytic twin's.
MODEL_KEY = "analytic_bump_model"
EXACT_ATTRIBUTES = ("dn_du", "dn_dv")  # what the exact model reads besides MESH_ATTRIBUTES

# Where the bump's frame (p_u, p_v, n and, for the exact model, n_u, n_v) comes from: 'MESH' the
# mesh's interpolated attributes (fast), 'PATCH' the AB Patch Frame group evaluating the patch
# at the shading point's (u, v) from the control-point face attributes (exact).
FRAME_MESH = "MESH"
FRAME_PATCH = "PATCH"
FRAMES = (FRAME_MESH, FRAME_PATCH)
PATCH_FRAME_NODE = "AB Patch Frame"
# Frame socket name -> the mesh attribute the MESH frame reads it from.
MESH_FRAME_ATTRIBUTES = {"Tangent U": "dp_du", "Tangent V": "dp_dv", "Normal": "patch_normal",
                         "Normal U": "dn_du", "Normal V": "dn_dv"}

# Custom property of a user's own material that the bump was put into (``adopt``): the add-on
# manages only its own "AB ..." nodes there, and wires the bump into the user's shaders' Normal
# inputs (as Node Wrangler does), never touching their settings or the output's links.
USER_KEY = "analytic_bump_user_material"

BASE_COLOR = (0.80, 0.78, 0.72, 1.0)  # glazed porcelain
ROUGHNESS = 0.3


def missing_attributes(mesh, frame: str = FRAME_MESH, bump_model: str = FIRST_ORDER) -> list[str]:
    """Names the bump material needs that ``mesh`` lacks (an empty list when all are there);
    with ``frame='PATCH'`` also the control points, with ``bump_model='EXACT'`` and the MESH
    frame also dn_du, dn_dv (a teapot built before they existed)."""
    have = set(mesh.attributes.keys()) | set(mesh.uv_layers.keys())
    needed = PATCH_ATTRIBUTES if frame == FRAME_PATCH else MESH_ATTRIBUTES
    if bump_model == EXACT and frame != FRAME_PATCH:
        needed += EXACT_ATTRIBUTES
    missing = [name for name in needed if name not in have]
    if len(missing) > 4:
        missing = missing[:3] + [f"and {len(missing) - 3} more"]
    return missing


def twin_frame(mesh) -> str:
    """The frame an analytic twin's material reads: its patches' (PATCH) where the twin mesh
    carries control points, else its interpolated attributes (MESH: a prepared mesh's twin)."""
    return FRAME_PATCH if CONTROL_POINTS[0] in mesh.attributes else FRAME_MESH


def new_material(name: str, method: str = ANALYTIC):
    material = bpy.data.materials.new(name)
    compat.node_tree(material)  # a new 4.x material has none until asked
    material[METHOD_KEY] = method
    return material


def is_users(material) -> bool:
    """Whether ``material`` is the user's own (the add-on did not make it)."""
    return material is not None and (material.get(METHOD_KEY) is None or bool(material.get(USER_KEY)))


def _managed(node) -> bool:
    return node.name.startswith("AB ")


def bumpable_normals(material) -> list:
    """The Normal inputs of the user's shader nodes in ``material`` that the bump may take: on a
    node with a shader output, not linked, or linked from the bump already (a normal map the user
    wired there is theirs)."""
    tree = material.node_tree if material is not None else None
    if tree is None:
        return []
    out = []
    for node in tree.nodes:
        if _managed(node) or not any(o.type == "SHADER" for o in node.outputs):
            continue
        sock = node.inputs.get("Normal")
        if sock is None or sock.hide:
            continue
        if not sock.is_linked or sock.links[0].from_node.name == BUMP_NODE_NAME:
            out.append(sock)
    return out


def check_takes_bump(material) -> None:
    """ValueError with a message if the user's ``material`` has no shader whose Normal input the
    bump could take (``bumpable_normals``)."""
    if material.node_tree is None or not bumpable_normals(material):
        raise ValueError(f"{material.name!r} has no shader with a free Normal input to take the bump: add a "
                         "Principled BSDF to it, or empty the teapot's first material slot")


def adopt(material):
    """Make the user's ``material`` take the bump (``USER_KEY``; ``check_takes_bump`` first)."""
    check_takes_bump(material)
    material[USER_KEY] = True
    material[METHOD_KEY] = ANALYTIC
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


def frame_socket_names(second_order: bool) -> tuple:
    """The frame's sockets: p_u, p_v, n, and n_u, n_v for the exact model."""
    return ("Tangent U", "Tangent V", "Normal") + (("Normal U", "Normal V") if second_order else ())


def frame_sockets(tree, frame: str, second_order: bool) -> dict:
    """Output sockets (object space) of the bump's frame in material ``tree``: "Tangent U",
    "Tangent V", "Normal" and, if ``second_order``, "Normal U", "Normal V".  'MESH': Attribute
    nodes of the mesh's interpolated dp_du, dp_dv, patch_normal (dn_du, dn_dv); 'PATCH': the AB
    Patch Frame group (first-order variant unless ``second_order``), fed by the UV map, so the
    frame is the patch's own at each shading point, at any mesh resolution."""
    if frame not in FRAMES:
        raise ValueError(f"frame must be one of {FRAMES}, not {frame!r}")
    names = frame_socket_names(second_order)
    if frame == FRAME_MESH:
        return {name: _attribute(tree, MESH_FRAME_ATTRIBUTES[name], (-600, 450 - 150 * k)).outputs["Vector"]
                for k, name in enumerate(names)}
    uv = _node(tree, "ShaderNodeUVMap", "AB UV", (-900, 0), "UVMap")
    uv.uv_map = "UVMap"
    node = _node(tree, "ShaderNodeGroup", PATCH_FRAME_NODE, (-600, 500), "AB Patch Frame")
    group = patch_frame_group(exact=second_order)
    if node.node_tree != group:
        node.node_tree = group
    tree.links.new(uv.outputs["UV"], node.inputs["UV"])
    return {name: node.outputs[name] for name in names}


def build(material, hg, method: str = ANALYTIC, frame: str = FRAME_MESH, bump_model: str | None = None):
    """(Re)build the managed nodes of ``material`` for the height graph ``hg``; returns the
    AB Height group node (whose inputs the settings drive).  ``bump_model`` (ANALYTIC only):
    'FIRST_ORDER' or 'EXACT'; None keeps the material's own (``MODEL_KEY``, default
    first order)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}")
    if bump_model is None:
        bump_model = material.get(MODEL_KEY, FIRST_ORDER)
    if bump_model not in MODELS:
        raise ValueError(f"bump model must be one of {MODELS}, not {bump_model!r}")
    tree = material.node_tree
    links = tree.links
    users = bool(material.get(USER_KEY))
    before = {n.name for n in tree.nodes}
    uv = _node(tree, "ShaderNodeUVMap", "AB UV", (-900, 0), "UVMap")
    uv.uv_map = "UVMap"  # the patch parameters (u, v)
    pole = _attribute(tree, "pole_axis", (-900, -200))
    height = _node(tree, "ShaderNodeGroup", HEIGHT_NODE, (-600, 0), "AB Height")
    group = height_group(hg, "SHADER", keep=height.node_tree)  # the user's edit of it stays
    if height.node_tree != group:
        node_groups.keep_or_let_go(height.node_tree, group)
        height.node_tree = group
    links.new(uv.outputs["UV"], height.inputs["UV"])
    links.new(pole.outputs["Vector"], height.inputs["Pole Axis"])
    if users:  # only the analytic bump goes into a user's material
        _bump_users_material(material, tree, height, frame, bump_model, before)
        return height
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
        bump = _analytic_bump(tree, height, frame, bump_model)
        links.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
        material[MODEL_KEY] = bump_model
    elif method == BUMP_NODE:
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
    if method == HEIGHT_ONLY:
        for link in list(bsdf.inputs["Normal"].links):
            tree.links.remove(link)
    material[METHOD_KEY] = method
    return height


def _analytic_bump(tree, height, frame: str, bump_model: str):
    """The AB Bump group node fed by the frame and the height group; returns it."""
    links = tree.links
    exact = bump_model == EXACT
    bump = _node(tree, "ShaderNodeGroup", BUMP_NODE_NAME, (-250, 0), "AB Bump")
    group = bump_group(bump_model)
    if bump.node_tree != group:
        bump.node_tree = group
    bump.label = group.name
    for socket, source in frame_sockets(tree, frame, second_order=exact).items():
        links.new(source, bump.inputs[socket])
    links.new(height.outputs[GRADIENT], bump.inputs["Gradient"])
    if exact:
        links.new(height.outputs[HEIGHT], bump.inputs["Height"])
    _remove_unused_frame_nodes(tree, frame, exact)
    return bump


def _bump_users_material(material, tree, height, frame: str, bump_model: str, before: set) -> None:
    """The bump in the user's own material: the managed nodes, placed left of the user's
    (where they were made now), the bump's Normal into each of ``bumpable_normals``."""
    bump = _analytic_bump(tree, height, frame, bump_model)
    for sock in bumpable_normals(material):
        tree.links.new(bump.outputs["Normal"], sock)
    material[MODEL_KEY] = bump_model
    material[METHOD_KEY] = ANALYTIC
    made = [n for n in tree.nodes if _managed(n) and n.name not in before]
    theirs = [n for n in tree.nodes if not _managed(n)]
    if made and theirs:
        dx = min(n.location.x for n in theirs) - 250.0 - max(n.location.x for n in made)
        for n in made:
            n.location.x += dx


def _remove_unused_frame_nodes(tree, frame: str, second_order: bool) -> None:
    """Managed frame nodes the current frame and model do not read (after a switch of either):
    the MESH frame's Attribute nodes, or the PATCH frame's group node."""
    wanted = set()
    if frame == FRAME_MESH:
        wanted = {MESH_FRAME_ATTRIBUTES[name] for name in frame_socket_names(second_order)}
    for attribute in MESH_FRAME_ATTRIBUTES.values():
        node = tree.nodes.get(f"AB Attribute {attribute}")
        if node is not None and attribute not in wanted:
            tree.nodes.remove(node)
    node = tree.nodes.get(PATCH_FRAME_NODE)
    if node is not None and frame != FRAME_PATCH:
        tree.nodes.remove(node)


def upgrade_legacy_control_points() -> int:
    """A file saved before the control points were packed (``core.patch_frame``): its meshes'
    16 three-float control-point attributes become the 12 packed ones, and its AB Patch Frame
    groups that read the old names are replaced, wherever they are used, by today's (an edit of
    such a group cannot read the new names: the old group stays in the file, unused, until it is
    saved).  Without this the PATCH frame would read nothing and shade wrongly without a word.
    Returns the number of meshes upgraded."""
    upgraded = sum(upgrade_control_points(mesh) for mesh in bpy.data.meshes if mesh.library is None)  # linked: read-only
    legacy = set(patch_frame.LEGACY_CONTROL_POINT_NAMES)
    for group in list(bpy.data.node_groups):
        if group.bl_idname != "ShaderNodeTree" or not any(
                n.bl_idname == "ShaderNodeAttribute" and n.attribute_name in legacy for n in group.nodes):
            continue
        exact = any(item.item_type == "SOCKET" and item.in_out == "OUTPUT" and item.name == "Normal U"
                    for item in group.interface.items_tree)
        group.user_remap(patch_frame_group(exact=exact))
    return upgraded


def height_node(material):
    """The managed AB Height group node of a material, or None."""
    if material is None or material.node_tree is None:
        return None
    node = material.node_tree.nodes.get(HEIGHT_NODE)
    return node if node is not None and node.bl_idname == "ShaderNodeGroup" else None
