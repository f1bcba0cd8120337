"""The adaptive twin's mesh: the cells and rates of a ``core.planner.Plan`` meshed crack-free
(``core.adaptive_topology``), with exactly the uniform teapot's attributes (the control points
only where asked for, as there), written by the same code (``build.point_arrays`` and
``build.write_mesh``)."""

from __future__ import annotations

import functools
import json
import math

import bpy
import numpy as np

from ..core import planner, teapot
from . import build, checksum, memory

# Mesh custom property: the plan (``Plan.to_dict()`` as JSON) the mesh was built from.
PLAN_KEY = "analytic_bump_plan"


def check_memory(plan: planner.Plan, control_points: bool = True) -> int:
    """Estimated bytes (MeshTooLarge if they do not fit), from the plan's counts alone."""
    faces, triangles = plan.faces, plan.triangles
    corners = triangles + 2 * faces  # quads q and triangles t: T = 2q + t, F = q + t
    edges = plan.vertices + faces  # Euler's formula for a disc per patch, plus slack
    return memory.check(plan.vertices, edges, corners, faces, what="The adaptive twin",
                        control_points=control_points)


def adaptive_mesh(plan: planner.Plan, parts, size: float = 1.0, name: str = "Teapot · Adaptive",
                  timings: dict | None = None, control_points: bool = True, progress=None) -> bpy.types.Mesh:
    """A new Mesh datablock of the plan's patches at its rates, scaled by ``size``; the plan is
    stored as ``PLAN_KEY`` and the teapot's parameters as ``build.PARAMETERS_KEY``.  Refused
    before anything is allocated when it would not fit in memory.  ``control_points``: as in
    ``build.teapot_mesh``, and so are ``timings`` and ``progress``.  The patches are the plan's
    (``Plan.patch_set``; the teapot's by default), recorded on the mesh as the uniform builder does."""
    patch_set = teapot.patch_set_or_teapot(plan.patch_set)
    parts = build.part_names(parts, patch_set)
    size = float(size)
    if not (math.isfinite(size) and size > 0.0):
        raise ValueError(f"size must be a positive number, got {size!r}")
    ids = np.asarray(plan.patches)
    check_memory(plan, control_points)
    clock = build._Clock(timings, progress, build.ADAPTIVE_STEP_ENDS)
    # With its edges, welded across cells: on the comparison's twin (250,931 edges) building them
    # takes 8 ms and writing them 0.6, against 12.9 ms for Blender's calc_edges (interleaved medians).
    topo = plan.topology()
    clock.lap("topology")
    arrays = build.point_arrays(ids[topo.vertex_patch], topo.vertex_uv, size, progress=clock.step_progress(),
                                grids=topo.inner_grids(ids), runs=topo.point_runs, patch_set=patch_set)
    clock.lap("evaluation")
    mesh = bpy.data.meshes.new(name)
    try:
        build.write_mesh(mesh, topo, arrays, ids, size, clock, control_points, patch_set=patch_set)
        mesh[build.PARAMETERS_KEY] = {"resolution": int(plan.patch_rates().max()), "parts": parts, "size": size}
        build.record_patch_set(mesh, patch_set)
        store_plan(mesh, plan)
    except BaseException:
        bpy.data.meshes.remove(mesh)
        raise
    return mesh


def builds_as(mesh, plan: planner.Plan, parts, size: float = 1.0, control_points: bool = True) -> bool:
    """Whether ``mesh`` is already what ``adaptive_mesh(plan, parts, size, control_points=...)``
    would build (a plan of the same rates, for the same teapot, with the same attributes, its
    vertices as built): re-planning a twin for a camera that did not move (every frame of a
    still shot) then keeps its mesh instead of rebuilding it."""
    stored = stored_plan(mesh)
    params = mesh.get(build.PARAMETERS_KEY) if stored is not None else None
    if params is None or not stored.same_mesh(plan):
        return False
    if list(params["parts"]) != build.part_names(parts, plan.patch_set) or float(params["size"]) != float(size):
        return False
    if (mesh.attributes.get(build.CONTROL_POINTS[0]) is not None) != bool(control_points):
        return False
    return checksum.edited_now(mesh) is False  # not is_edited's answer of up to a second ago


def store_plan(mesh, plan: planner.Plan) -> None:
    """Store ``plan`` on the mesh built from it, or on one that ``builds_as`` it (then its
    bounds and visibility are the new plan's, for the panel)."""
    mesh[PLAN_KEY] = json.dumps(plan.to_dict())


def stored_plan(mesh) -> planner.Plan | None:
    """The plan a twin's mesh was built from, or None (a uniform twin)."""
    text = mesh.get(PLAN_KEY) if mesh is not None else None
    return _plan(text, _patch_set(mesh)) if text else None


def stored_summary(mesh) -> dict | None:
    """``stored_plan(mesh).summary()``, remembered per stored plan: the sidebar asks on every
    redraw (its poll, its draw, Re-plan's poll), and reading a plan back takes 2-4 ms (mostly
    the JSON of its 512 cells; its counts are recounted from the rates), its summary then 0.02 ms."""
    text = mesh.get(PLAN_KEY) if mesh is not None else None
    summary = _summary(text, _patch_set(mesh)) if text else None
    return None if summary is None else dict(summary)


@functools.lru_cache(maxsize=16)
def _summary(text: str, patch_set=None) -> dict | None:
    plan = _plan(text, patch_set)
    return None if plan is None else plan.summary()


def _patch_set(mesh):
    """The mesh's patch set for its stored plan: None for the teapot's (the planner's default)."""
    try:
        ps = build.patch_set_of(mesh)
    except ValueError:
        return None
    return None if ps.model == "TEAPOT" else ps


def _plan(text, patch_set=None) -> planner.Plan | None:
    try:
        return planner.Plan.from_dict(json.loads(text), patch_set)
    except (ValueError, KeyError, TypeError):
        return None
