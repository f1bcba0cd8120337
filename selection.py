# SPDX-License-Identifier: GPL-3.0-or-later
"""What the user has selected, as the operators and the panel need it."""


def active_mesh(context):
    """The active object if it is a mesh, else None."""
    ob = context.active_object
    return ob if ob is not None and ob.type == "MESH" else None


def teapot_of(ob):
    """The object whose settings ``ob`` shows and edits: ``ob`` itself, or for a displaced twin
    its teapot (the panel, the presets and the operators all act on that one); None for None."""
    return ob if ob is None or ob.analytic_bump.source is None else ob.analytic_bump.source
