# SPDX-License-Identifier: GPL-3.0-or-later
"""Run the side-by-side comparison: build the scene, render, measure, write the files.

Writes into the output folder:
* ``compare.png``  -- the labelled teapots of the chosen methods (``Options.methods``, default
                      all of ``compare.scene.METHODS``: analytic bump first-order and exact, true
                      displacement shaded by its mesh and analytically, Bump node);
* ``error.png``    -- per pixel, the angle between each method's shading normal and the exact
                      normal of p + d n there, as a heat map with a legend;
* ``metrics.json`` -- per method (``bump``, ``bump_exact``, ``displacement``,
                      ``displacement_analytic``, ``bump_node``): ``angle_deg`` {median, p95, max},
                      ``render_s``, ``triangles``, ``nan_pixels``; ``fold`` (where p + d n folds or
                      turns grazing, core.fold); plus the settings, the seam report and the versions.
"""

from __future__ import annotations

import errno
import json
import os
import time
from dataclasses import asdict, dataclass, field

import bpy
import numpy as np

from ..bump import prepare as bump_prepare
from ..bump import twin_plan
from ..core import fold, height, normal_error, seams
from ..core import options as core_options
from ..studio import engines, stage
from . import poster, report as metrics_report, scene as compare_scene, views

SCENE_NAME = "AB Comparison"
FILES = ("compare.png", "error.png", "metrics.json")


@dataclass
class Options:
    out_dir: str
    settings: height.HeightSettings = field(default_factory=height.HeightSettings)
    # segments per patch edge of the two bump teapots and of the displaced twin; the picture
    resolution: int = core_options.COMPARISON["resolution"].default
    twin_resolution: int = core_options.COMPARISON["twin_resolution"].default
    size: float = 1.0
    width: int = core_options.COMPARISON["width"].default
    height: int = core_options.COMPARISON["height"].default
    samples: int = core_options.COMPARISON["samples"].default
    error_max_deg: float = 10.0  # top of the heat map's scale
    methods: tuple = compare_scene.METHODS  # which teapots (compare.scene.METHODS ids)
    # The "bump" teapot's bump model ('FIRST_ORDER' | 'EXACT'), and the frame of both bump
    # teapots ('MESH' | 'PATCH'): the operator passes the active teapot's.
    bump_model: str = "FIRST_ORDER"
    frame: str = "MESH"
    patch_set: object = None  # the patches compared (a core.patch_set.PatchSet; None: the teapot)
    # A mesh object of the open file to compare on instead of the teapot (prepared first if it
    # is not: bump.prepare); '' for the teapot.
    template: str = ""


def _progress_print(fraction: float, message: str) -> None:
    print(f"[{fraction * 100:5.1f}%] {message}", flush=True)


def os_error_message(exc: OSError, path: str) -> str:
    """A sentence for a file error while writing the comparison into ``path``."""
    reasons = {errno.EEXIST: "a file of that name is in the way (choose a folder)",
               errno.ENOTDIR: "part of the path is a file, not a folder",
               errno.EACCES: "permission denied", errno.EPERM: "permission denied",
               errno.ENOSPC: "the disk is full", errno.EROFS: "the disk is read-only",
               errno.ENOENT: "the folder does not exist"}
    reason = reasons.get(exc.errno) or (exc.strerror or str(exc)).lower()
    where = exc.filename if isinstance(exc.filename, str) else path
    return f"Could not write the comparison to {where}: {reason}"


def check_out_dir(path: str) -> None:
    """ValueError with a sentence if ``path`` cannot be the comparison's folder (a file there)."""
    if not path:
        raise ValueError("no output folder for the comparison")
    if os.path.exists(path) and not os.path.isdir(path):
        raise ValueError(f"Could not write the comparison to {path}: it is a file, not a folder (choose a folder)")


def new_scene():
    """A fresh scene for the comparison (an older one of the same name is removed first, with
    everything it made: ``remove_comparison``)."""
    remove_comparison()
    scene = bpy.data.scenes.new(SCENE_NAME)
    window = getattr(bpy.context, "window", None)
    if window is not None:
        window.scene = scene  # while it works: its depsgraph is live (``stages`` gives the user's back)
    return scene


def _depsgraph(scene):
    if bpy.context.scene == scene:
        return bpy.context.evaluated_depsgraph_get()
    depsgraph = scene.view_layers[0].depsgraph
    depsgraph.update()
    return depsgraph


def triangle_count(ob, depsgraph) -> int:
    evaluated = ob.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        mesh.calc_loop_triangles()
        return len(mesh.loop_triangles)
    finally:
        evaluated.to_mesh_clear()


def _timed_render(scene, path) -> float:
    t0 = time.perf_counter()
    stage.render_still(scene, path)
    return time.perf_counter() - t0


# What a prepared mesh's reference normal is made of: frame name -> the attribute rendered.
FRAME_VIEWS = {"dp_du": "dp_du", "dp_dv": "dp_dv", "normal": "patch_normal", "dn_du": "dn_du", "dn_dv": "dn_dv"}


def template_object(name: str):
    """The mesh object ``name`` of the open file, prepared (bump.prepare) if it was not;
    ValueError with the reason otherwise."""
    ob = bpy.data.objects.get(name)
    if ob is None:
        raise ValueError(f"no object called {name!r} in this file")
    if ob.type != "MESH":
        raise ValueError(f"{name!r} is a {ob.type.lower()}, not a mesh")
    if not bump_prepare.is_prepared(ob.data):
        bump_prepare.prepare(ob.data)
    return ob


def measure(settings, objects: dict, id_view: np.ndarray, normal_view: np.ndarray, size: float,
            methods=compare_scene.METHODS, patch_set=None, frame_views=None) -> dict:
    """Per-method angle statistics and NaN counts from the two data views; ``methods``: the
    method ids in the id's order (as given to ``views.render_view``).  ``frame_views`` ({frame
    name: view}, ``FRAME_VIEWS``): a prepared mesh's, measured against its own frame's exact
    normal of p + h n (core.normal_error.mesh_angle_errors) instead of the teapot's patches."""
    valid, patch, backfacing, method_index = normal_error.decode_id(id_view[..., 2])
    valid &= id_view[..., 3] > 0.5  # alpha: a teapot, not the background
    shading = normal_view[..., :3].astype(np.float64) * 2.0 - 1.0
    angles = np.full(valid.shape, np.nan)
    finite = np.isfinite(shading).all(axis=-1)
    result = {}
    for i, method in enumerate(methods):
        sel = valid & (method_index == i)
        ob = objects[method]
        nan = int(np.count_nonzero(sel & ~finite))
        ok = sel & finite
        u, v = id_view[..., 0][ok].astype(np.float64), id_view[..., 1][ok].astype(np.float64)
        if frame_views is None:
            a = normal_error.angle_errors(settings, np.array(ob.matrix_world), shading[ok], patch[ok], u, v,
                                          backfacing[ok], size, patch_set)
        else:
            frame = {k: view[..., :3][ok] for k, view in frame_views.items()}
            a = normal_error.mesh_angle_errors(settings, np.array(ob.matrix_world), shading[ok], frame, u, v,
                                               backfacing[ok])
        angles[ok] = a
        result[method] = {"angle_deg": normal_error.summary(a), "nan_pixels": nan, "pixels": int(np.count_nonzero(sel))}
    return {"methods": result, "angles": angles, "mask": valid}


def stages(options: Options):
    """The comparison as a generator: yields (fraction, stage) before each stage and returns
    the metrics (``StopIteration.value``), so a modal operator can run it one stage per tick
    and stop between stages (then ``cleanup``)."""
    hs = options.settings
    hs.validate()
    if options.patch_set is not None and len(options.patch_set) > normal_error.ID_PATCH:
        raise ValueError(f"the comparison tells at most {normal_error.ID_PATCH} patches apart; "
                         f"these patches number {len(options.patch_set)}")
    check_out_dir(options.out_dir)
    try:
        os.makedirs(options.out_dir, exist_ok=True)
    except OSError as exc:
        raise ValueError(os_error_message(exc, options.out_dir)) from None
    yield (0.0, "building the scene")
    window = getattr(bpy.context, "window", None)
    users_scene = window.scene if window is not None else None
    try:
        return (yield from _stages(options, hs))
    except OSError as exc:
        raise ValueError(os_error_message(exc, options.out_dir)) from None
    finally:
        if window is not None and users_scene is not None:
            try:
                if window.scene != users_scene:
                    window.scene = users_scene  # a script's next render renders the user's scene
            except ReferenceError:  # the window or the scene went meanwhile
                pass


def _stages(options: Options, hs):
    template = template_object(options.template) if options.template else None  # before the scene exists
    scene = new_scene()
    stage.set_output(scene, options.width, options.height)
    engines.use_cycles_cpu(scene, samples=options.samples)
    engines.use_standard_view(scene)
    objects = compare_scene.build(scene, hs, options.resolution, options.twin_resolution, options.size,
                                  methods=options.methods, bump_model=options.bump_model, frame=options.frame,
                                  patch_set=options.patch_set, template=template)
    methods = tuple(objects)
    camera, labels = compare_scene.frame(scene, objects)
    compare_scene.plan_adaptive(scene, objects)

    metrics = {"methods": {}}
    tmp = os.path.join(options.out_dir, ".timing.png")
    for i, method in enumerate(methods):
        yield (0.05 + 0.45 * i / len(methods), f"timing the {compare_scene.LABELS[method].lower()} render")
        others = [ob for m, ob in objects.items() if m != method] + labels
        with views.hide_render(others):
            seconds = _timed_render(scene, tmp)
        metrics["methods"][method] = {"render_s": round(seconds, 4)}
    if os.path.exists(tmp):
        os.remove(tmp)

    yield (0.5, "rendering compare.png")
    compare_png = os.path.join(options.out_dir, "compare.png")
    stage.render_still(scene, compare_png)

    yield (0.65, "rendering the data views (ids, shading normals)")
    id_view = views.render_view(scene, objects, "id", hidden=labels, methods=methods)
    normal_view = views.render_view(scene, objects, "normal", hidden=labels, methods=methods)
    frame_views = None if template is None else {
        name: views.render_view(scene, objects, views.ATTRIBUTE_VIEW + attribute, hidden=labels, methods=methods)
        for name, attribute in FRAME_VIEWS.items()}

    yield (0.8, "measuring angles against the exact normal of p + d·n")
    measured = measure(hs, objects, id_view, normal_view, options.size, methods=methods, patch_set=options.patch_set,
                       frame_views=frame_views)
    depsgraph = _depsgraph(scene)
    for method, ob in objects.items():
        entry = metrics["methods"][method]
        entry.update(measured["methods"][method])
        entry["triangles"] = triangle_count(ob, depsgraph)
        if method == "twin_adaptive" and twin_plan.measured(ob) is not None:
            entry["plan"] = twin_plan.measured(ob)  # the planner's own measurement of the twin on screen

    yield (0.9, "writing error.png")
    columns = _columns(scene, camera, objects)
    poster.write(os.path.join(options.out_dir, "error.png"), measured["angles"], measured["mask"], columns,
                 hi=options.error_max_deg, title=f"{hs.pattern.title()} · amplitude {hs.amplitude:g}")

    metrics_for_teapot = template is None  # the fold and seam reports are about the patches
    report = seams.seam_report(hs, patch_set=options.patch_set)
    metrics.update({
        "settings": _settings_dict(hs),
        "mesh": {"resolution": options.resolution, "twin_resolution": options.twin_resolution, "size": options.size,
                 "model": "TEAPOT" if options.patch_set is None else options.patch_set.model},
        "bump": {"bump_model": options.bump_model, "frame": options.frame},
        "image": {"width": options.width, "height": options.height, "samples": options.samples},
        # where the exact surface p + d n folds or turns grazing (core.fold): no normal is right there
        "fold": fold.fold_report(hs, size=options.size, patch_set=options.patch_set).as_dict(),
        "seams": {"max_patch_jump": report.max_seam_jump, "open_seams": report.open_seams(1e-6 * max(abs(hs.amplitude), 1e-30)),
                  "period_jump_x": report.period_jump_x, "period_jump_y": report.period_jump_y,
                  "summary": report.lines()},
        "blender": bpy.app.version_string,
        "engine": "CYCLES (CPU)",
    })
    if not metrics_for_teapot:
        metrics["mesh"] = {"object": options.template, "twin_resolution": options.twin_resolution,
                           "reference": "the exact normal of p + h n on the prepared mesh's own frame"}
        for key in ("fold", "seams"):
            del metrics[key]
    with open(os.path.join(options.out_dir, "metrics.json"), "w") as fh:
        json.dump(metrics_report.json_safe(metrics), fh, indent=2)
    yield (1.0, "done")
    return metrics


def run(options: Options, progress=_progress_print) -> dict:
    """The whole comparison; returns the metrics written to metrics.json."""
    steps = stages(options)
    while True:
        try:
            fraction, message = next(steps)
        except StopIteration as stop:
            return stop.value
        progress(fraction, message)


def _data_collection(block):
    for kind, collection in ((bpy.types.Mesh, bpy.data.meshes), (bpy.types.Curve, bpy.data.curves),
                             (bpy.types.Camera, bpy.data.cameras), (bpy.types.Light, bpy.data.lights),
                             (bpy.types.Material, bpy.data.materials), (bpy.types.World, bpy.data.worlds)):
        if isinstance(block, kind):
            return collection
    return None


def remove_comparison() -> None:
    """Remove the comparison scene and what it made: its tagged objects, then their meshes,
    curves, cameras, lights and materials and the scene's world where nothing else uses them
    (a rerun then leaves as many data-blocks as the first run did)."""
    old = bpy.data.scenes.get(SCENE_NAME)
    if old is None:
        return
    data = [old.world] if old.world is not None else []
    for ob in list(old.objects):
        if ob.get(compare_scene.COMPARE_TAG) is None and not ob.get(stage.STUDIO_TAG):
            continue
        if ob.data is not None:
            data.append(ob.data)
            data += [m for m in getattr(ob.data, "materials", ()) if m is not None]
        s = ob.analytic_bump
        data += [m for m in (s.material, s.bump_node_material) if m is not None]
        data += [slot.material for slot in ob.material_slots if slot.material is not None]
        bpy.data.objects.remove(ob)
    bpy.data.scenes.remove(old)
    for block in dict.fromkeys(data):  # data first, then the materials they held
        collection = _data_collection(block)
        if collection is not None and block.users == 0 and not isinstance(block, bpy.types.Material):
            collection.remove(block)
    for block in dict.fromkeys(data):
        if isinstance(block, bpy.types.Material) and block.users == 0:
            bpy.data.materials.remove(block)


def cleanup(out_dir: str) -> None:
    """Undo a comparison stopped between stages: its scene and what it made, its temporary file."""
    remove_comparison()
    tmp = os.path.join(out_dir, ".timing.png")
    if os.path.exists(tmp):
        os.remove(tmp)


def _columns(scene, camera, objects):
    from bpy_extras.object_utils import world_to_camera_view

    out = []
    for method, ob in objects.items():
        lo, hi = stage.world_bounds([ob])
        x = world_to_camera_view(scene, camera, (lo + hi) / 2).x
        out.append((x, compare_scene.LABELS[method]))
    return out


def _settings_dict(hs) -> dict:
    d = asdict(hs)
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}


