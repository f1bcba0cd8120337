"""The benchmarks' one way to time things (bench/README.md): interleaved round-robin passes with
medians, one object rendered alone, the scene reset between cases, a window of the frame rendered.

Timings on a shared machine are ratios measured side by side: every variant once per pass,
round-robin (optionally the order reversed every other pass, so that no variant always follows
the same one), one warm-up pass that is kept apart, then ``repeat`` timed passes; the figure of a
variant is the median of its timed passes.
"""

from __future__ import annotations

import importlib
import math
import statistics
import time


def module(addon, dotted: str):
    """The enabled add-on's module ``dotted`` (e.g. 'studio.stage')."""
    return importlib.import_module(f"{addon.__name__}.{dotted}")


def round_robin(keys, repeat: int, measure, alternate: bool = False, warm_up: bool = True, after_pass=None):
    """(warm, timed): ``measure(key, rep)`` of every key once per pass, in ``keys``' order (with
    ``alternate`` reversed on every odd pass); pass 0 the warm-up ({key: its figure}; skipped, and
    ``warm`` empty, without ``warm_up``), passes 1..``repeat`` the timed ones ({key: [figures]}).
    ``after_pass(rep)``: called after each pass."""
    keys = tuple(keys)
    warm, timed = {}, {k: [] for k in keys}
    for rep in range(0 if warm_up else 1, repeat + 1):
        for key in (keys[::-1] if alternate and rep % 2 else keys):
            figure = measure(key, rep)
            if rep:
                timed[key].append(figure)
            else:
                warm[key] = figure
        if after_pass is not None:
            after_pass(rep)
    return warm, timed


def pass_name(rep: int, repeat: int, warm_up: str = "warm-up", timed_as: str = "pass") -> str:
    """'warm-up' for pass 0, else 'pass r/repeat' (the words as given)."""
    return warm_up if rep == 0 else f"{timed_as} {rep}/{repeat}"


def median(values):
    """The median of the finite values (None and NaN left out); None where there are none."""
    values = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(values) if values else None


def render_alone(addon, scene, objects, ob, path: str, before=None) -> dict:
    """Render ``ob`` alone (every other of ``objects`` hidden meanwhile) to ``path``; ``before()``
    runs first (outside the clock).  {'wall': the render call's wall-clock seconds, 'cpu': the
    process's CPU seconds over it (all render threads: steadier on a shared machine)}."""
    others = [o for o in objects if o is not ob]
    with module(addon, "compare.views").hide_render(others):
        ob.hide_render = False
        if before is not None:
            before()
        c0, t0 = time.process_time(), time.perf_counter()
        module(addon, "studio.stage").render_still(scene, path)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"wall": wall, "cpu": cpu}


def clear_scene(scene, keep_tag: str) -> None:
    """Remove every object of ``scene`` but those tagged ``keep_tag`` (the studio's camera and
    lights: studio.stage.STUDIO_TAG), then the meshes and materials left without users (node
    groups stay: they are reused by content hash)."""
    import bpy

    for ob in list(scene.objects):
        if not ob.get(keep_tag):
            bpy.data.objects.remove(ob)
    for mesh in list(bpy.data.meshes):
        if mesh.users == 0:
            bpy.data.meshes.remove(mesh)
    for mat in list(bpy.data.materials):
        if mat.users == 0:
            bpy.data.materials.remove(mat)


def use_crop(scene, border: dict) -> None:
    """Render only a window of the frame, written at its own size (Cycles' border render: the
    camera, and with it adaptive dicing, still spans the whole frame).  ``border``: fractions
    min_x, max_x, min_y, max_y (y up), as trade_measures.crop_border gives them."""
    r = scene.render
    r.use_border, r.use_crop_to_border = True, True
    r.border_min_x, r.border_max_x = border["min_x"], border["max_x"]
    r.border_min_y, r.border_max_y = border["min_y"], border["max_y"]
