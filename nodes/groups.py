# SPDX-License-Identifier: GPL-3.0-or-later
"""Data-block hygiene for generated node groups.

A generated group carries two custom properties:

* ``analytic_bump_hash``        -- what it was generated from: the caller's content hash with
                                   ``EMITTER_VERSION`` folded in;
* ``analytic_bump_fingerprint`` -- a digest of what it contained when generated (nodes, their
                                   settings and input values, links, interface).

``get_or_create_group`` reuses a group only when both still match, i.e. it was made from the
same content by the same emitter and nobody has edited it since.  An edited group is never
touched: a fresh one is built next to it (Blender names it "... .001").  Asking twice for the
same content therefore gives the same group, never a duplicate.

Moving, resizing, relabelling, selecting, hiding or colouring nodes, and frames, are not edits:
they do not change what the group computes, so they are left out of the fingerprint.  Renaming
a node is (conservatively) an edit, and so is an edit inside a generated group that this one
uses (a function's group: its fingerprint is part of the user's).  Checking costs one pass over
the group (about 1-5 ms for 30-120 nodes), so callers should ask when the content may have
changed, not on every redraw; work that asks for the same groups many times in a row (a sync
of a teapot with several twins asks for 5 groups 12 times) wraps itself in ``batch()``, inside
which each group is checked once.
"""

from __future__ import annotations

import contextlib
import hashlib
import json

import bpy

# Bump when the emitted trees change for the same content (node set, layout, interface).
# 2: Math operations set in one batch, default node names in small trees, function groups.
EMITTER_VERSION = 2

HASH_KEY = "analytic_bump_hash"
FINGERPRINT_KEY = "analytic_bump_fingerprint"

# Node properties that change how a node looks, not what it computes.
_COSMETIC = frozenset({
    "rna_type", "type", "name", "label", "location", "location_absolute", "width", "height",
    "dimensions", "parent", "select", "hide", "show_options", "show_preview", "show_texture",
    "use_custom_color", "color", "color_tag", "warning_propagation", "inputs", "outputs",
    "internal_links", "panel_states",
})
_COSMETIC_NODES = frozenset({"NodeFrame"})


def versioned_hash(content_hash: str) -> str:
    """The value stored in ``analytic_bump_hash``: content and emitter version together."""
    text = f"analytic-bump-emitter-{EMITTER_VERSION}\n{content_hash}"
    return hashlib.sha256(text.encode()).hexdigest()


# Values that are their own JSON form (by exact type: bool is an int's subclass, so is kept).
_SCALARS = frozenset({bool, int, float, str, type(None)})


def _plain(value):
    """A JSON-able form of an RNA value (floats keep their exact repr)."""
    if type(value) in _SCALARS or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, bpy.types.ID):
        return ["ID", value.name, value.library.filepath if value.library else ""]
    if isinstance(value, (set, frozenset)):
        return sorted(value)
    try:  # an array: its scalars as they are, without a call each (most of a fingerprint's time)
        return [v if type(v) in _SCALARS else _plain(v) for v in value]
    except TypeError:
        return type(value).__name__  # never a repr: it may carry a memory address


# Per node type (bl_idname): its settings that ``fingerprint`` reads, as (identifier, is a
# pointer), in RNA order.  Reading them from bl_rna for every node took half of a fingerprint.
_SETTINGS: dict[str, tuple] = {}


def _settings_of(node) -> tuple:
    props = _SETTINGS.get(node.bl_idname)
    if props is None:
        props = tuple((prop.identifier, prop.type == "POINTER") for prop in node.bl_rna.properties
                      if not (prop.identifier in _COSMETIC or prop.identifier.startswith("bl_")
                              or prop.type == "COLLECTION" or (prop.is_readonly and prop.type != "POINTER")))
        _SETTINGS[node.bl_idname] = props
    return props


def _node_settings(node) -> list:
    out = []
    for ident, pointer in _settings_of(node):
        try:
            value = getattr(node, ident)
        except AttributeError:
            continue
        if pointer and not isinstance(value, bpy.types.ID) and value is not None:
            continue  # nested structs (e.g. image user): not part of the computation we emit
        out.append([ident, _plain(value)])
    return out


def _socket_values(sockets) -> list:
    return [[s.identifier, _plain(s.default_value)] for s in sockets if hasattr(s, "default_value")]


def _interface(tree) -> list:
    items = []
    for item in tree.interface.items_tree:
        entry = [item.item_type, item.name]
        if item.item_type == "SOCKET":
            entry += [item.in_out, item.socket_type, item.identifier]
            for attr in ("default_value", "min_value", "max_value"):
                if hasattr(item, attr):
                    entry.append([attr, _plain(getattr(item, attr))])
        items.append(entry)
    return items


def fingerprint(tree) -> str:
    """A digest of what ``tree`` computes: interface, nodes with their settings and socket
    values, and links.  Cosmetic state (positions, labels, frames, selection) is ignored."""
    nodes = []
    for node in sorted(tree.nodes, key=lambda n: n.name):
        if node.bl_idname in _COSMETIC_NODES:
            continue
        entry = [
            node.name,
            node.bl_idname,
            _node_settings(node),
            _socket_values(node.inputs),
            _socket_values(node.outputs),
        ]
        sub = getattr(node, "node_tree", None)
        if sub is not None and sub.get(FINGERPRINT_KEY) is not None:
            # a generated group inside a generated group (a function's group): editing the
            # inner one edits the outer one
            entry.append(fingerprint(sub))
        nodes.append(entry)
    links = sorted(
        [link.from_node.name, link.from_socket.identifier, link.to_node.name,
         link.to_socket.identifier, bool(getattr(link, "is_muted", False))]
        for link in tree.links
        if link.from_node.bl_idname not in _COSMETIC_NODES
    )
    doc = {"type": tree.bl_idname, "interface": _interface(tree), "nodes": nodes, "links": links}
    return hashlib.sha256(json.dumps(doc, separators=(",", ":")).encode()).hexdigest()


def is_unedited(tree) -> bool:
    """True if ``tree`` still holds exactly what was generated into it."""
    stored = tree.get(FINGERPRINT_KEY)
    return stored is not None and stored == fingerprint(tree)


# Inside ``batch()``: (tree type, versioned hash) -> the group ``find_group`` found (None not
# kept: a group may be built meanwhile); None outside a batch.
_found: dict | None = None


@contextlib.contextmanager
def batch():
    """Within the block each generated group is fingerprinted once: ``find_group``'s answers are
    kept until the block ends.  For work in which nothing but this module's callers touches the
    node groups (a sync): an edit made inside the block would go unseen until it ends.
    Re-entrant: an inner block shares the outer one's answers."""
    global _found
    if _found is not None:
        yield
        return
    _found = {}
    try:
        yield
    finally:
        _found = None


def find_group(tree_type: str, content_hash: str):
    """An existing, unedited group generated from ``content_hash``, or None."""
    key = versioned_hash(content_hash)
    if _found is not None:
        tree = _found.get((tree_type, key))
        if tree is not None and _alive(tree):
            return tree
    for tree in bpy.data.node_groups:
        if tree.bl_idname == tree_type and tree.get(HASH_KEY) == key and is_unedited(tree):
            if _found is not None:
                _found[tree_type, key] = tree
            return tree
    return None


def _alive(tree) -> bool:
    """Whether ``tree`` still exists (it was not removed since it was found)."""
    try:
        tree.name  # noqa: B018 -- reading it raises ReferenceError once the tree is gone
    except ReferenceError:
        return False
    return True


def keep_or_let_go(current, wanted) -> None:
    """``current`` is being replaced by ``wanted`` (the settings now need other content): an
    edited generated group is kept in the file (a fake user) rather than lost on save, and said."""
    if (current is None or current == wanted or current.get(HASH_KEY) is None or is_unedited(current)
            or current.use_fake_user):
        return
    current.use_fake_user = True
    print(f"Analytic Bump: your edited node group {current.name!r} is no longer used by the new settings; "
          "it is kept in the file (fake user)")


def get_or_create_group(name: str, tree_type: str, content_hash: str, build_fn, keep=None):
    """The group generated from ``content_hash``: ``keep`` (the group in use) if it was generated
    from that very content, edited by the user since or not (a sync leaves the user's edit in
    place: the hash alone says so, no fingerprint), else an unedited existing one, else a new one.

    ``build_fn(tree)`` fills a new, empty tree of ``tree_type`` ('ShaderNodeTree',
    'GeometryNodeTree').  The new group is called ``name`` unless that name is taken, in which
    case Blender appends ".001".  Edited groups are never modified.
    """
    if keep is not None and keep.bl_idname == tree_type and keep.get(HASH_KEY) == versioned_hash(content_hash):
        return keep
    tree = find_group(tree_type, content_hash)
    if tree is not None:
        return tree
    tree = bpy.data.node_groups.new(name, tree_type)
    try:
        build_fn(tree)
    except BaseException:
        bpy.data.node_groups.remove(tree)
        raise
    tree[HASH_KEY] = versioned_hash(content_hash)
    tree[FINGERPRINT_KEY] = fingerprint(tree)
    if _found is not None:
        _found[tree_type, tree[HASH_KEY]] = tree
    return tree


__all__ = [
    "keep_or_let_go",
    "EMITTER_VERSION", "HASH_KEY", "FINGERPRINT_KEY", "versioned_hash", "fingerprint",
    "is_unedited", "find_group", "get_or_create_group", "batch",
]
