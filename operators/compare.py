# SPDX-License-Identifier: GPL-3.0-or-later
"""``analytic_bump.compare``: the side-by-side comparison, from the active teapot's settings.

From the UI it opens a dialog, then runs as a modal job (``ui.jobs``): one stage per step, the
stage in the status bar, Esc removes the half-made comparison scene.  When done the user's scene
is the active one again, compare.png is shown in an Image Editor if one is open (no area of the
user's screen changes type), its path is reported and the metrics are in the sidebar.  Called
from a script (``EXEC_DEFAULT``) or headless it runs to the end in the call.
"""

import os
import tempfile

import bpy

from ..bump import sync
from ..bump import twin as bump_twin
from ..compare import report, run
from ..compare import scene as compare_scene
from ..core import height
from ..mesh import build as mesh_build
from ..selection import active_mesh, teapot_of
from ..ui import jobs, preferences

DEFAULT_METHODS = set(compare_scene.METHODS)  # as compare.run.Options and scripts/compare.py


def _method_items():
    return [(m, rung.label, rung.description) for m, rung in compare_scene.RUNGS.items()]


def summary_lines(metrics) -> str:
    """The sidebar's lines: per method, median / p95 of the angle error and the render time."""
    lines = []
    for method, entry in metrics.get("methods", {}).items():
        a = entry.get("angle_deg", {})
        med, p95 = a.get("median"), a.get("p95")
        if med is None:
            lines.append(f"{compare_scene.LABELS.get(method, method)}: no pixels")
            continue
        lines.append(f"{compare_scene.LABELS.get(method, method)}: {med:.3f}° median, {p95:.2f}° p95, "
                     f"{entry.get('render_s', 0):.2f} s")
    return "\n".join(lines)


def show_image(context, path: str) -> bool:
    """``path`` in an Image Editor the user has open (the image loaded once and reloaded on a
    rerun); True if one showed it.  No area changes type: the user's layout is theirs."""
    screen = getattr(context, "screen", None)
    editors = [a for a in screen.areas if a.type == "IMAGE_EDITOR"] if screen is not None else []
    if not editors:
        return False
    image = bpy.data.images.load(path, check_existing=True)
    image.reload()
    editors[0].spaces.active.image = image
    return True


class AB_OT_compare(bpy.types.Operator):
    """Render the chosen methods side by side in a new scene "AB Comparison" and measure each
    shading normal against the exact normal of p + d·n (writes compare.png, error.png,
    metrics.json)"""

    bl_idname = "analytic_bump.compare"
    bl_label = "Compare Bump and Displacement"
    bl_options = {"REGISTER"}

    out_dir: bpy.props.StringProperty(
        name="Output Folder", subtype="DIR_PATH", default="",
        description="Where compare.png, error.png and metrics.json go (empty: the Preferences' folder, else "
                    "next to the .blend file, or the temporary folder for an unsaved file)")
    resolution: bpy.props.IntProperty(
        name="Bump Resolution", default=32, min=1, max=256,
        description="Segments per patch edge of the bump teapots (their tangent frame is interpolated)")
    twin_resolution: bpy.props.IntProperty(
        name="Twin Resolution", default=128, min=1, max=256,
        description="Segments per patch edge of the displaced twin (its triangles grow with the square)")
    width: bpy.props.IntProperty(name="Width", default=1536, min=64, max=8192,
                                 description="Width of compare.png and error.png in pixels")
    height: bpy.props.IntProperty(name="Height", default=320, min=32, max=8192,
                                  description="Height of compare.png and error.png in pixels")
    samples: bpy.props.IntProperty(name="Samples", default=32, min=1, max=4096,
                                   description="Cycles samples of the picture (the data views use their own)")
    methods: bpy.props.EnumProperty(
        name="Methods", items=_method_items(), options={"ENUM_FLAG"}, default=DEFAULT_METHODS,
        description="Which teapots to render and measure, left to right")

    def _out_dir(self, context=None) -> str:
        if self.out_dir:
            return bpy.path.abspath(self.out_dir)
        prefs = preferences.get(context)
        if prefs is not None and prefs.output_folder:
            return bpy.path.abspath(prefs.output_folder)
        base = os.path.dirname(bpy.data.filepath) if bpy.data.filepath else tempfile.gettempdir()
        return os.path.join(base, "analytic_bump_compare")

    def invoke(self, context, event):
        prefs = preferences.get(context)
        if prefs is not None and not self.properties.is_property_set("samples"):
            self.samples = prefs.samples
        return context.window_manager.invoke_props_dialog(self, width=420)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "out_dir")
        col = layout.column(align=True)
        col.prop(self, "resolution")
        col.prop(self, "twin_resolution")
        col = layout.column(align=True)
        col.prop(self, "width")
        col.prop(self, "height")
        layout.prop(self, "samples")
        layout.column(heading="Methods").prop(self, "methods")

    def _options(self, context):
        active = active_mesh(context)
        if bump_twin.is_orphan(active):
            raise ValueError(bump_twin.orphan_message(active))
        ob = teapot_of(active)  # a twin: its teapot's settings, as the panel shows
        hs = sync.height_settings(ob) if ob is not None else height.HeightSettings()
        if not self.methods:
            raise ValueError("choose at least one method")
        shading = {}
        if ob is not None:
            s = ob.analytic_bump
            shading = {"bump_model": s.bump_model, "frame": s.frame}
            try:
                shading["size"] = bump_twin.teapot_parameters(ob.data)["size"]
            except ValueError:
                pass  # not a teapot of the add-on's: the comparison's own teapots at size 1
        out_dir = self._out_dir(context)
        run.check_out_dir(out_dir)
        return run.Options(out_dir=out_dir, settings=hs, resolution=self.resolution,
                           twin_resolution=self.twin_resolution, width=self.width, height=self.height,
                           samples=self.samples, methods=compare_scene.check_methods(sorted(self.methods)),
                           patch_set=mesh_build.object_patch_set(ob), **shading)

    def execute(self, context):
        try:
            options = self._options(context)
        except ValueError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        if jobs.interactive() and jobs.current() is None and context.window is not None:
            jobs.start(self._job(context, options))
            self.report({"INFO"}, "Comparison started (Esc cancels)")
            return {"FINISHED"}
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            metrics = run.run(options, progress=lambda f, msg: (wm.progress_update(int(100 * f)),
                                                                  run._progress_print(f, msg)))
        except OSError as exc:
            self.report({"ERROR"}, run.os_error_message(exc, options.out_dir))
            return {"CANCELLED"}
        except (ValueError, MemoryError) as exc:
            self.report({"ERROR"}, f"Comparison failed: {exc}")
            return {"CANCELLED"}
        finally:
            wm.progress_end()
        self.report({"INFO"}, finish(context, options, metrics))
        return {"FINISHED"}

    def _job(self, context, options):
        window = context.window
        previous = window.scene
        box = {}

        def steps():
            stages = run.stages(options)
            while True:
                try:
                    fraction, message = next(stages)
                except StopIteration as stop:
                    box["metrics"] = stop.value
                    return
                yield f"{100 * fraction:.0f}% {message}"

        def cancel():
            if window.scene != previous:
                window.scene = previous
            run.cleanup(options.out_dir)

        return jobs.Job(title="Comparison", steps=steps(), cancel=cancel,
                        done=lambda _: finish(bpy.context, options, box.get("metrics")))


def finish(context, options, metrics) -> str:
    """After a comparison: the table on stdout, the metrics in the sidebar, compare.png in an
    Image Editor if one is open; returns the one-line summary, which names compare.png."""
    if not metrics:
        return ""
    print(report.table(metrics))
    context.window_manager.analytic_bump_compare = summary_lines(metrics)
    path = os.path.join(options.out_dir, "compare.png")
    if os.path.exists(path):
        show_image(context, path)
    bump = metrics["methods"].get("bump", {}).get("angle_deg", {}).get("median")
    return (f"Wrote {path} (analytic bump median error {bump:.3f}°)" if bump is not None
            else f"Wrote {path}")


CLASSES = (AB_OT_compare,)
MENUS = ()
