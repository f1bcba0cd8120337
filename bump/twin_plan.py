# SPDX-License-Identifier: GPL-3.0-or-later
"""The adaptive twin's plan from a Blender scene: the camera at the render size as the planner's
plain matrices and numbers, one plan per frame or one for a frame range (the union), and
re-planning an existing twin after the camera moved (``replan``, also for scripts)."""

from __future__ import annotations

import dataclasses

import bpy
import numpy as np

from ..core import plan_inputs as core_plan_inputs
from ..core import planner
from ..mesh import adaptive as mesh_adaptive
from ..mesh import build as mesh_build
from ..mesh import checksum
from . import sync, twin_build, twin_record

RESOLUTION_MODES = ("UNIFORM", "ADAPTIVE")
PIXEL_SIZE_KEY = twin_record.PIXEL_SIZE_KEY  # where the record keeps an adaptive twin's tolerance


class NoCamera(ValueError):
    """The scene has no camera to plan for."""


def render_size(scene) -> tuple[int, int]:
    """The frame in pixels, resolution percentage included."""
    r = scene.render
    scale = r.resolution_percentage / 100.0
    return max(1, int(r.resolution_x * scale)), max(1, int(r.resolution_y * scale))


def planner_camera(scene, camera_ob=None) -> planner.Camera:
    """``core.planner.Camera`` of the scene's camera (or ``camera_ob``) at the render size;
    NoCamera with a message when there is none, ValueError for a panoramic one."""
    cam = camera_ob or scene.camera
    _update_matrices(scene)
    if cam is None or cam.type != "CAMERA":
        raise NoCamera(f"scene {scene.name!r} has no camera: the adaptive twin is planned for the "
                       "scene camera (add one, or use resolution mode Uniform)")
    data = cam.data
    if data.type not in {"PERSP", "ORTHO"}:
        raise ValueError(f"camera {cam.name!r} is {data.type.lower()}: the adaptive twin plans for "
                         "perspective and orthographic cameras only")
    w, h = render_size(scene)
    aspect_x, aspect_y = scene.render.pixel_aspect_x, scene.render.pixel_aspect_y
    # Blender's sensor fit: AUTO fits the larger side of the frame (in aspect-corrected pixels).
    fit = data.sensor_fit
    wx, hy = w * aspect_x, h * aspect_y
    if fit == "AUTO":
        fit = "HORIZONTAL" if wx >= hy else "VERTICAL"
    span = w if fit == "HORIZONTAL" else h  # pixels the sensor (or ortho_scale) spans
    sensor = data.sensor_width if fit == "HORIZONTAL" or data.sensor_fit == "AUTO" else data.sensor_height
    loc, rot, _ = cam.matrix_world.decompose()  # the camera's own scale does not change its view
    world_to_camera = np.linalg.inv(np.array(_loc_rot(loc, rot)))
    longest = max(w, h)
    return planner.Camera(
        world_to_camera=world_to_camera, width=w, height=h, kind=data.type,
        focal_px=float(data.lens) / float(sensor) * span, ortho_px_per_unit=span / float(data.ortho_scale),
        shift_px=(float(data.shift_x) * longest, float(data.shift_y) * longest), clip_start=float(data.clip_start))


def _update_matrices(scene) -> None:
    """Bring matrix_world up to date for what a script just moved or added (Blender recomputes
    it only when the depsgraph is evaluated: before a redraw, not after each Python edit)."""
    for layer in scene.view_layers:
        layer.update()


def _loc_rot(loc, rot):
    m = rot.to_matrix().to_4x4()
    m.translation = loc
    return m


def plan_for(source, matrix_world, scene, pixel_size: float = 1.0, frames=None, progress=None) -> planner.Plan:
    """The plan for a twin of ``source`` placed at ``matrix_world``, seen by the scene camera at
    the render size; with ``frames`` (an iterable of frame numbers) the union of one plan per
    frame, each with that frame's camera, placement and height settings (any may be animated);
    ``progress(fraction)`` after each frame, as the mesh builders report (each frame costs a
    frame change: 50 ms a frame for a Rough twin of 100 k vertices).  The scene's frame is restored."""
    params = twin_build.teapot_parameters(source.data)
    ids = tuple(int(k) for k in mesh_build.patch_list(params["parts"], params["patch_set"]))
    now = planner_camera(scene), sync.height_settings(source)  # their messages before any frame changes

    def one(camera, settings):
        # Planned to the tolerance from the measured error, and the twin's triangles then verified
        # on screen (a fixed, seeded sample; the cells over the tolerance refined once).
        return planner.plan(settings, camera, np.array(matrix_world() if callable(matrix_world) else matrix_world),
                            params["size"], tolerance_px=pixel_size, patches=ids, measure=True,
                            verify_triangles=planner.VERIFY_TRIANGLES, patch_set=_or_none(params["patch_set"]))

    if frames is None:
        return one(*now)
    frames = list(frames)
    if not frames:
        raise ValueError("no frames to plan for")
    current = scene.frame_current, scene.frame_subframe
    try:
        plans = []
        for f in frames:  # each frame's own camera, placement and settings: any may be animated
            scene.frame_set(int(f))
            plans.append(one(planner_camera(scene), sync.height_settings(source)))
            if progress is not None:
                progress(len(plans) / len(frames))
    finally:
        scene.frame_set(current[0], subframe=current[1])
    return planner.union(plans)


def _or_none(patch_set):
    """None for the teapot's patches (the planner's default), else the set."""
    return None if patch_set.model == "TEAPOT" else patch_set


def record_for(twin, pixel_size, scene=None, frames=None) -> twin_record.TwinRecord:
    """The record of a twin planned for ``pixel_size`` (in ``scene`` as it is now, over
    ``frames`` if given: ``plan_inputs``) or, with None, of a uniform one."""
    if pixel_size is None:
        return twin_record.TwinRecord(tagged=True)
    return twin_record.TwinRecord(tagged=True, pixel_size=float(pixel_size),
                                  plan_inputs=plan_inputs(twin, scene or bpy.context.scene, frames))


def plan_inputs(twin, scene, frames=None) -> dict:
    """What a plan for ``twin`` in ``scene`` is made from, as plain values (keys as
    ``core.plan_inputs.CHANGES``): the scene camera, the frame size, the twin's placement, its
    teapot's height settings and size and parts.  For a plan over ``frames`` (kept as 'frames'),
    only what the frames cannot animate: the frame size, the teapot, and the pattern."""
    source = twin.analytic_bump.source
    r = scene.render
    out = {"frame": [*render_size(scene), float(r.pixel_aspect_x), float(r.pixel_aspect_y)]}
    try:
        params = twin_build.teapot_parameters(source.data)
        out["teapot"] = {"size": params["size"], "parts": sorted(params["parts"])}
        height = dataclasses.asdict(sync.height_settings(source))
    except ValueError:  # not a teapot's mesh any more, or settings it cannot use now
        height = None
    if frames is not None:
        out["frames"] = [int(f) for f in frames]
        if height is not None:
            out["height"] = {"pattern": height["pattern"], "expression": height["expression"]}
        return out
    if height is not None:
        out["height"] = height
    cam = scene.camera
    if cam is not None and cam.type == "CAMERA":
        d = cam.data
        out["camera"] = {"matrix": _flat(cam.matrix_world), "type": d.type, "lens": d.lens,  # the view, not the name
                         "sensor": [d.sensor_width, d.sensor_height], "fit": d.sensor_fit,
                         "ortho_scale": d.ortho_scale, "shift": [d.shift_x, d.shift_y], "clip_start": d.clip_start}
    out["twin"] = _flat(twin.matrix_world)
    return out


def _flat(matrix) -> list[float]:
    return [float(x) for row in matrix for x in row]


def recorded_inputs(twin) -> dict | None:
    """The ``plan_inputs`` recorded when ``twin`` was last planned, or None (a uniform twin, or
    one planned before they were recorded)."""
    return twin_record.read(twin).plan_inputs


def recorded_frames(twin) -> list[int] | None:
    """The frames an adaptive twin was last planned over (their union), or None (one frame)."""
    frames = (recorded_inputs(twin) or {}).get("frames")
    return [int(f) for f in frames] if isinstance(frames, list) and frames else None


def out_of_date(twin, scene, now: float | None = None, update: bool = True) -> list[str]:
    """What changed since ``twin``'s plan was made, in words (``core.plan_inputs.CHANGES``, and
    ``EDITED`` where its vertices were moved since it was built: ``mesh.checksum.is_edited``,
    whose answer may be up to a second old unless ``now`` is given): empty when nothing did, or
    nothing is known (a uniform twin, a twin whose file holds no plan record, a twin whose
    teapot was deleted).  ``update``: first bring the scene's matrices up to date, so that a
    camera or twin a script just moved counts as moved (a panel's draw passes False: Blender
    evaluated the scene before the redraw)."""
    recorded = recorded_inputs(twin)
    if recorded is None or twin_record.is_orphan(twin) or twin.analytic_bump.source is None:
        return []
    if update:
        _update_matrices(scene)
    changes = core_plan_inputs.differences(recorded, plan_inputs(twin, scene, recorded.get("frames")))
    if twin.type == "MESH" and checksum.is_edited(twin.data, now):
        changes.append(core_plan_inputs.EDITED)
    return changes


def replan(twin, scene, frames=None, pixel_size: float | None = None, progress=None) -> planner.Plan:
    """Re-plan the adaptive twin ``twin`` for the scene camera now (or the union over
    ``frames``, with ``progress`` as ``plan_for``'s) and give it the new mesh (materials and
    modifier kept), or keep its mesh where the new plan builds the same one
    (``mesh.adaptive.builds_as``); returns the plan.  ValueError (NoCamera included) with a message, the twin
    unchanged."""
    source = twin.analytic_bump.source
    if twin_record.is_orphan(twin):
        raise ValueError(twin_record.orphan_message(twin))
    if source is None or twin.type != "MESH":
        raise ValueError(f"{twin.name!r} is not a displaced twin")
    recorded = twin_record.read(twin).pixel_size
    pixel_size = float(pixel_size if pixel_size is not None else (1.0 if recorded is None else recorded))
    params = twin_build.teapot_parameters(source.data)
    plan = plan_for(source, lambda: twin.matrix_world, scene, pixel_size, frames, progress)
    control_points = twin_build.needs_control_points(twin_build.shading_of(twin))
    if mesh_adaptive.builds_as(twin.data, plan, params["parts"], params["size"], control_points):
        # The same mesh (a still camera, frame after frame): kept, and nothing pushed, so that
        # the twin is not evaluated again (3.4 M triangles of Rough: 1.2 s rebuilt, 0.5 s evaluated).
        mesh_adaptive.store_plan(twin.data, plan)
        twin_record.write(twin, record_for(twin, pixel_size, scene, frames))
        return plan
    mesh = mesh_adaptive.adaptive_mesh(plan, params["parts"], params["size"], name=twin.data.name,
                                       control_points=control_points)
    twin_build.install(twin, mesh, list(twin.data.materials), record_for(twin, pixel_size, scene, frames))
    return plan


def measured(twin) -> dict | None:
    """What the adaptive twin's plan measured of its triangles on screen: {'tolerance_px',
    'p99_px', 'max_px', 'samples'} (``metrics.json``'s ``plan``), or None for a uniform twin."""
    s = summary(twin)
    if s is None:
        return None
    return {key: s[key] for key in ("tolerance_px", "p99_px", "max_px", "samples")}


def adaptive_twin_of(ob):
    """The adaptive twin the panel and Re-plan act on for the active ``ob``: ``ob`` itself if it
    is one, else the first adaptive twin of ``ob``'s teapot (so that the teapot reaches it);
    None if there is none."""
    if ob is None or ob.type != "MESH":
        return None
    if summary(ob) is not None:
        return ob
    source = ob.analytic_bump.source or ob
    return next((t for t in sync.twins_of(source) if summary(t) is not None), None)


def summary(twin) -> dict | None:
    """{'min', 'median', 'max' (segments per patch edge), 'triangles', ...} of an adaptive
    twin's plan, or None for a uniform one."""
    out = mesh_adaptive.stored_summary(twin.data) if twin is not None and twin.type == "MESH" else None
    if out is None:
        return None
    pixel_size = twin_record.read(twin).pixel_size
    out["pixel_size"] = float(out["tolerance_px"] if pixel_size is None else pixel_size)
    out["frames"] = recorded_frames(twin)
    return out
