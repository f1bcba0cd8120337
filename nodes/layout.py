# SPDX-License-Identifier: GPL-3.0-or-later
"""A readable layout for generated node trees.

* Columns by depth: a node's column is the length of the longest chain of links leading into
  it, so data flows left to right and every link points rightwards; a node is then pulled
  right to just before its first consumer (``columns``), which keeps links short.
* Bands by stage: the nodes of one graph stage (q, f, pattern, fade, gradient, ...) share a
  horizontal band with its own NodeFrame; bands are stacked top to bottom in stage order, so
  frames never overlap.  Nodes with no stage (Group Output, Combine XYZ) form an unframed
  band at the bottom.
* Within a band and column, nodes are stacked; the order follows the mean position of each
  node's inputs (one barycentre pass), which keeps most links short and uncrossed.

Blender computes node sizes only when it draws them (``Node.dimensions`` is zero in the
background), so sizes are estimated from the visible sockets -- generously.  The work is linear
in nodes and links (plus a sort within each stack).
"""

from __future__ import annotations

from collections import defaultdict, deque

from ..core.expr.graph import STAGES

FRAME_LABELS = {
    "input": "inputs",
    "q": "q: L·uv + t",
    "f": "f: wrap into B",
    "pattern": "d̃: pattern",
    "fade": "fade",
    "gradient": "gradient ∇(d∘f∘q)",
    "output": "outputs",
}

ROW = 24.0  # one socket or property row, with room to spare
HEADER = 34.0
GAP_X = 60.0  # between columns
GAP_Y = 24.0  # between stacked nodes
BAND_GAP = 120.0  # between stage bands (room for frame label and padding)
FRAME_PAD = 40.0  # what a frame adds around its children (label included), at most

# rows of buttons (not sockets) a node draws
_PROPERTY_ROWS = {
    "ShaderNodeMath": 2,  # operation, clamp
    "ShaderNodeValue": 1,
    "ShaderNodeTexWhiteNoise": 1,  # dimensions
    "ShaderNodeGroup": 1,
    "GeometryNodeGroup": 1,
}
_EXPANDED_VECTOR = {"VECTOR", "RGBA", "ROTATION"}


def _socket_rows(sock, is_input: bool) -> int:
    if not getattr(sock, "enabled", True) or sock.hide:
        return 0
    if is_input and not sock.is_linked and not sock.hide_value and sock.type in _EXPANDED_VECTOR:
        return 4  # label + one row per component
    return 1


def estimated_size(node) -> tuple[float, float]:
    """(width, height) the node takes when drawn, over-estimated rather than under."""
    if node.bl_idname == "NodeFrame":
        return node.width, node.height
    rows = _PROPERTY_ROWS.get(node.bl_idname, 0)
    rows += sum(_socket_rows(s, False) for s in node.outputs)
    rows += sum(_socket_rows(s, True) for s in node.inputs)
    return float(node.width), HEADER + ROW * rows


def _dag(tree):
    """Node names (frames left out), successors and predecessors by name, topological order."""
    names = [n.name for n in tree.nodes if n.bl_idname != "NodeFrame"]
    preds: dict[str, list[str]] = defaultdict(list)
    succs: dict[str, list[str]] = defaultdict(list)
    indegree = dict.fromkeys(names, 0)
    for link in tree.links:
        a, b = link.from_node.name, link.to_node.name
        if a in indegree and b in indegree:
            preds[b].append(a)
            succs[a].append(b)
            indegree[b] += 1
    order = []
    ready = deque(n for n in names if indegree[n] == 0)
    while ready:
        a = ready.popleft()
        order.append(a)
        for b in succs[a]:
            indegree[b] -= 1
            if indegree[b] == 0:
                ready.append(b)
    order += [n for n in names if indegree[n] > 0]  # cycles cannot be emitted; be safe anyway
    return names, preds, succs, order


def depths(tree) -> dict[str, int]:
    """Longest path (in links) from a node without inputs to each node, by node name."""
    _, preds, _, order = _dag(tree)
    depth: dict[str, int] = {}
    for name in order:
        depth[name] = max((depth.get(p, 0) + 1 for p in preds[name]), default=0)
    return depth


def columns(tree, pull: bool = True) -> dict[str, int]:
    """Each node's column: its depth (longest path from the inputs), then -- with ``pull`` --
    moved right to just before its first consumer, so that a value computed early from the
    parameters alone (2π/(b−a), say) sits next to where it is used, not at the far left.
    Either way every link goes from a lower column to a higher one."""
    _, preds, succs, order = _dag(tree)
    col: dict[str, int] = {}
    for name in order:
        col[name] = max((col[p] + 1 for p in preds[name]), default=0)
    if pull:
        for name in reversed(order):
            if succs[name]:
                col[name] = max(col[name], min(col[s] for s in succs[name]) - 1)
    return col


def arrange(tree, stages: dict[str, str], frame_labels: dict[str, str] | None = None) -> dict:
    """Lay out every node of ``tree``; frame the nodes named in ``stages`` by their stage.

    ``stages`` maps node names to graph stages (``core.expr.graph.STAGES``).  Returns the
    frames made, {stage: NodeFrame}.  Frames stay at the origin, so a child's ``location``
    (relative to its frame before Blender 4.4) equals its absolute location in every version.
    """
    labels = dict(FRAME_LABELS, **(frame_labels or {}))
    nodes = {n.name: n for n in tree.nodes if n.bl_idname != "NodeFrame"}
    depth = columns(tree)
    preds = _dag(tree)[1]
    band_order = [*STAGES, None]
    band_index = {b: i for i, b in enumerate(band_order)}

    def band_of(name):
        stage = stages.get(name)
        return stage if stage in band_index else None

    # column geometry, shared by all bands
    n_cols = max(depth.values(), default=-1) + 1
    col_width = [0.0] * n_cols
    size = {}
    for name, node in nodes.items():
        size[name] = estimated_size(node)
        col_width[depth[name]] = max(col_width[depth[name]], size[name][0])
    col_x = [0.0] * n_cols
    for c in range(1, n_cols):
        col_x[c] = col_x[c - 1] + col_width[c - 1] + GAP_X

    # stack each (band, column) cell, column by column, ordered by the inputs' positions
    cells: dict[tuple, list[str]] = defaultdict(list)
    for name in nodes:  # tree order: creation order
        cells[(band_of(name), depth[name])].append(name)
    local_y: dict[str, float] = {}
    band_height: dict = defaultdict(float)
    for c in range(n_cols):
        for band in band_order:
            cell = cells.get((band, c))
            if not cell:
                continue

            def key(name, _order={n: i for i, n in enumerate(cell)}):  # noqa: B006 -- this cell's order, bound now
                ys = [band_index[band_of(p)] * 1e7 + local_y[p]
                      for p in preds[name] if p in local_y]
                return (sum(ys) / len(ys) if ys else -1.0, _order[name])

            y = 0.0
            for name in sorted(cell, key=key):
                local_y[name] = y
                y += size[name][1] + GAP_Y
            band_height[band] = max(band_height[band], y)

    # frames, then positions (a child is positioned after it is parented)
    frames = {}
    for band in band_order:
        if band is not None and band_height.get(band):
            frame = tree.nodes.new("NodeFrame")
            frame.name = f"AB Frame {band}"
            frame.label = labels.get(band, band)
            frame.label_size = 20
            frame.shrink = True
            frame.location = (0.0, 0.0)
            frames[band] = frame
    top = 0.0
    band_top = {}
    for band in band_order:
        if band_height.get(band):
            band_top[band] = top
            top += band_height[band] + BAND_GAP
    for name, node in nodes.items():
        band = band_of(name)
        if band in frames:
            node.parent = frames[band]
    # one foreach_set instead of an RNA update (a whole-tree update) per node
    flat = []
    for node in tree.nodes:
        name = node.name
        if name in nodes:
            flat += (col_x[depth[name]], -(band_top[band_of(name)] + local_y[name]))
        else:
            flat += tuple(node.location)
    tree.nodes.foreach_set("location", flat)
    tree.update_tag()
    return frames


__all__ = ["FRAME_LABELS", "FRAME_PAD", "arrange", "columns", "depths", "estimated_size"]
