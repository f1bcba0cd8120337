# SPDX-License-Identifier: GPL-3.0-or-later
"""Blender node trees generated from the expression graphs in ``core.expr``.

* ``emit``           -- one Math node per graph operation (shader and geometry trees alike);
* ``layout``         -- columns by depth, one frame per graph stage, so a user can read a group;
* ``groups``         -- data-block hygiene: reuse an unedited generated group, never overwrite an
                        edited one;
* ``height_group``   -- the "AB Height · <pattern>" groups (Height, and Gradient for shaders) and
                        helpers that push settings into group nodes and Geometry Nodes modifiers;
* ``bump_group``     -- the "AB Bump" shader group: the perturbed normal from the gradient;
* ``displace_group`` -- the "AB Displace · <pattern>" Geometry Nodes group: p + h n.

These modules import bpy; ``core`` never does.
"""
