# SPDX-License-Identifier: GPL-3.0-or-later
"""What the user has selected, as the operators and the panel need it."""


def active_mesh(context):
    """The active object if it is a mesh, else None."""
    ob = context.active_object
    return ob if ob is not None and ob.type == "MESH" else None
