"""Blender API differences between versions that several modules meet, each in one place
(EEVEE's id is in ``studio.engines``; Cycles' adaptive subdivision, which only the benchmarks
use, in bench/cycles_dicing.py)."""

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


# 5.0 on: the panel colours are the user interface's (``panel_header``, ``panel_back``, ...) and
# the sidebar's are the theme's ``regions.sidebars``, its tabs drawn as ``wcol_tab`` widgets; in
# 4.x each editor has its own (``theme.view_3d.space``: ``panelcolors``, ``button``, ``tab_*``).
SHARED_REGION_THEME = bpy.app.version >= (5, 0, 0)


def sidebar_theme_colors(theme) -> dict:
    """The RGBA colours the 3D View's sidebar is drawn with: ``region`` (behind the panels; its
    alpha is the viewport showing through), panel ``header``, ``back`` and ``sub_back`` (a
    sub-panel's, drawn over ``back``), ``tab_back`` (the tab strip) and ``tab_active``."""
    if SHARED_REGION_THEME:
        ui, sidebar = theme.user_interface, theme.regions.sidebars
        return {"region": tuple(sidebar.back), "header": tuple(ui.panel_header), "back": tuple(ui.panel_back),
                "sub_back": tuple(ui.panel_sub_back), "tab_back": tuple(sidebar.tab_back),
                "tab_active": tuple(ui.wcol_tab.inner_sel)}
    space = theme.view_3d.space
    panel = space.panelcolors
    return {"region": tuple(space.button), "header": tuple(panel.header), "back": tuple(panel.back),
            "sub_back": tuple(panel.sub_back), "tab_back": tuple(space.tab_back), "tab_active": tuple(space.tab_active)}
