# SPDX-License-Identifier: GPL-3.0-or-later
"""``analytic_bump.prepare_mesh``: give any UV-mapped mesh the attributes the analytic bump and
the displaced twin read (``bump.prepare``)."""

import bpy

from ..bump import prepare
from ..selection import active_mesh


class AB_OT_prepare_mesh(bpy.types.Operator):
    """Estimate the active mesh's tangent frames (dp/du, dp/dv, dn/du, dn/dv) from its active UV
    map, so that it takes the analytic bump, the displaced twin and the comparison"""

    bl_idname = "analytic_bump.prepare_mesh"
    bl_label = "Prepare Mesh"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        ob = active_mesh(context)
        return ob is not None and ob.analytic_bump.source is None

    def execute(self, context):
        ob = active_mesh(context)
        if ob is None or ob.analytic_bump.source is not None:
            self.report({"ERROR"}, "Select a mesh object (not a displaced twin) first")
            return {"CANCELLED"}
        if ob.mode == "EDIT":  # the mesh data is only current outside Edit Mode
            ob.update_from_editmode()
        try:
            report = prepare.prepare(ob.data)
        except ValueError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        warn = report["empty_groups"] or report["mirrored_corners"]
        self.report({"WARNING"} if warn else {"INFO"}, prepare.summary(ob.data, report))
        return {"FINISHED"}


CLASSES = (AB_OT_prepare_mesh,)
MENUS = ()
