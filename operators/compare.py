# SPDX-License-Identifier: GPL-3.0-or-later
"""``analytic_bump.compare``: the side-by-side comparison, from the active teapot's settings."""

import os
import tempfile

import bpy

from ..bump import sync
from ..compare import report, run
from ..core import height


class AB_OT_compare(bpy.types.Operator):
    """Render analytic bump, true displacement and Blender's Bump node side by side in a new
    scene "AB Comparison" and measure each shading normal against the exact normal of p + d·n
    (writes compare.png, error.png, metrics.json)"""

    bl_idname = "analytic_bump.compare"
    bl_label = "Compare Bump and Displacement"
    bl_options = {"REGISTER"}

    out_dir: bpy.props.StringProperty(
        name="Output Folder", subtype="DIR_PATH", default="",
        description="Where compare.png, error.png and metrics.json go (empty: next to the .blend file, "
                    "or the temporary folder for an unsaved file)")
    resolution: bpy.props.IntProperty(name="Bump Resolution", default=32, min=1, max=256)
    twin_resolution: bpy.props.IntProperty(name="Twin Resolution", default=128, min=1, max=256)
    width: bpy.props.IntProperty(name="Width", default=960, min=64, max=8192)
    height: bpy.props.IntProperty(name="Height", default=360, min=32, max=8192)
    samples: bpy.props.IntProperty(name="Samples", default=32, min=1, max=4096)

    def _out_dir(self) -> str:
        if self.out_dir:
            return bpy.path.abspath(self.out_dir)
        base = os.path.dirname(bpy.data.filepath) if bpy.data.filepath else tempfile.gettempdir()
        return os.path.join(base, "analytic_bump_compare")

    def execute(self, context):
        ob = context.active_object
        try:
            hs = sync.height_settings(ob) if ob is not None and ob.type == "MESH" else height.HeightSettings()
        except ValueError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            metrics = run.run(
                run.Options(out_dir=self._out_dir(), settings=hs, resolution=self.resolution,
                            twin_resolution=self.twin_resolution, width=self.width, height=self.height,
                            samples=self.samples),
                progress=lambda f, msg: wm.progress_update(int(100 * f)))
        except (ValueError, MemoryError, OSError) as exc:
            self.report({"ERROR"}, f"Comparison failed: {exc}")
            return {"CANCELLED"}
        finally:
            wm.progress_end()
        print(report.table(metrics))
        bump = metrics["methods"]["bump"]["angle_deg"]["median"]
        self.report({"INFO"}, f"Wrote {self._out_dir()} (analytic bump median error {bump:.3f}°)"
                    if bump is not None else f"Wrote {self._out_dir()}")
        return {"FINISHED"}


CLASSES = (AB_OT_compare,)
MENUS = ()
