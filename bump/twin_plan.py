# SPDX-License-Identifier: GPL-3.0-or-later
"""The adaptive twin's plan from a Blender scene: the camera at the render size as the planner's
plain matrices and numbers, one plan per frame or one for a frame range (the union), and
re-planning an existing twin after the camera moved (``replan``, also for scripts)."""

from __future__ import annotations

import bpy
import numpy as np

from ..core import planner
from ..mesh import adaptive as mesh_adaptive
from ..mesh import build as mesh_build
from . import sync

RESOLUTION_MODES = ("UNIFORM", "ADAPTIVE")
# Object custom property of an adaptive twin: the pixel size (tolerance) it was planned for.
PIXEL_SIZE_KEY = "analytic_bump_pixel_size"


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
    for layer in scene.view_layers:  # matrix_world of what was just moved or added
        layer.update()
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


def _loc_rot(loc, rot):
    m = rot.to_matrix().to_4x4()
    m.translation = loc
    return m


def plan_for(source, matrix_world, scene, pixel_size: float = 1.0, frames=None) -> planner.Plan:
    """The plan for a twin of ``source`` placed at ``matrix_world``, seen by the scene camera at
    the render size; with ``frames`` (an iterable of frame numbers) the union of one plan per
    frame (the camera, the twin and the height settings may be animated: each frame's own).  The scene's frame is restored."""
    from . import twin as bump_twin

    params = bump_twin.teapot_parameters(source.data)
    ids = tuple(int(k) for k in mesh_build.patch_list(params["parts"]))
    planner_camera(scene)  # the messages before any frame changes
    sync.height_settings(source)

    def one():  # at the scene's frame: the settings may be animated, like the camera and the twin
        return planner.plan(sync.height_settings(source), planner_camera(scene),
                            np.array(matrix_world() if callable(matrix_world) else matrix_world), params["size"],
                            tolerance_px=pixel_size, patches=ids)

    if frames is None:
        return one()
    frames = list(frames)
    if not frames:
        raise ValueError("no frames to plan for")
    current = scene.frame_current, scene.frame_subframe
    try:
        plans = []
        for f in frames:
            scene.frame_set(int(f))
            plans.append(one())
    finally:
        scene.frame_set(current[0], subframe=current[1])
    return planner.union(plans)


def record(twin, pixel_size) -> None:
    """Mark a twin adaptive (planned for ``pixel_size``) or, with None, uniform."""
    if pixel_size is None:
        if PIXEL_SIZE_KEY in twin:
            del twin[PIXEL_SIZE_KEY]
    else:
        twin[PIXEL_SIZE_KEY] = float(pixel_size)


def replan(twin, scene, frames=None, pixel_size: float | None = None) -> planner.Plan:
    """Re-plan the adaptive twin ``twin`` for the scene camera now (or the union over
    ``frames``) and give it the new mesh (materials and modifier kept); returns the plan.
    ValueError (NoCamera included) with a message, the twin unchanged."""
    from . import twin as bump_twin

    source = twin.analytic_bump.source
    if bump_twin.is_orphan(twin):
        raise ValueError(bump_twin.orphan_message(twin))
    if source is None or twin.type != "MESH":
        raise ValueError(f"{twin.name!r} is not a displaced twin")
    pixel_size = float(pixel_size if pixel_size is not None else twin.get(PIXEL_SIZE_KEY, 1.0))
    params = bump_twin.teapot_parameters(source.data)
    plan = plan_for(source, lambda: twin.matrix_world, scene, pixel_size, frames)
    mesh = mesh_adaptive.adaptive_mesh(plan, params["parts"], params["size"], name=twin.data.name,
                                       control_points=bump_twin.needs_control_points(bump_twin.shading_of(twin)))
    old = twin.data
    for mat in old.materials:
        mesh.materials.append(mat)
    twin.data = mesh
    if old.users == 0:
        bpy.data.meshes.remove(old)
    record(twin, pixel_size)
    error = sync.sync(source)
    if error:
        raise ValueError(error)
    return plan


def summary(twin) -> dict | None:
    """{'min', 'median', 'max' (segments per patch edge), 'triangles', ...} of an adaptive
    twin's plan, or None for a uniform one."""
    plan = mesh_adaptive.stored_plan(twin.data) if twin is not None and twin.type == "MESH" else None
    if plan is None:
        return None
    out = plan.summary()
    out["pixel_size"] = float(twin.get(PIXEL_SIZE_KEY, plan.tolerance_px))
    return out
