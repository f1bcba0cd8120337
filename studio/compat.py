"""Blender API differences between versions that several modules meet, each in one place
(adaptive subdivision has its own module, ``studio.adaptive``; EEVEE's id is in
``studio.engines``)."""

import bpy

# 5.0 on: every material and world has a node tree (``use_nodes`` is deprecated, to be removed
# in 6.0); in 4.x a new one has none until ``use_nodes`` is set.
NODE_TREES_ALWAYS = bpy.app.version >= (5, 0, 0)
# 5.0 on: image settings choose a media type ('IMAGE', 'MULTI_LAYER_IMAGE', 'VIDEO') before the
# file format, and only the formats of that type are valid.
HAS_MEDIA_TYPE = bpy.app.version >= (5, 0, 0)


def node_tree(idblock):
    """The node tree of a material or world, made on 4.x where it has none yet."""
    if not NODE_TREES_ALWAYS and not idblock.use_nodes:
        idblock.use_nodes = True
    return idblock.node_tree


def use_still_image(image_settings) -> None:
    """Image settings that take a still image's file format (PNG, OPEN_EXR, ...)."""
    if HAS_MEDIA_TYPE:
        image_settings.media_type = "IMAGE"
