# SPDX-License-Identifier: GPL-3.0-or-later
"""The add-on's icons, one per thing, used everywhere (menus, panel, operators)."""

TEAPOT = "MESH_UVSPHERE"  # the Bézier teapot (Blender has no teapot icon; the round mesh primitive is closest)
BUMP_MATERIAL = "MATERIAL"
TWIN = "MOD_DISPLACE"
COMPARE = "IMAGE_REFERENCE"
