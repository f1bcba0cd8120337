"""Build the teapot as a Blender Mesh datablock, fast: numpy arrays prepared once (float32 and
int32, contiguous) and written with ``foreach_set`` straight into Blender's attribute arrays.

The mesh: every patch its own (N+1) x (N+1) vertex grid (not welded), quads, triangles along
collapsed edges (see ``core.mesh_topology``), smooth shading with the exact unit normals as
custom normals, a UV map and the per-point attributes listed in ``ATTRIBUTES``.

Steps and their names in ``timings``: ``evaluation`` (the Bezier grids and their float32
copies), ``topology`` (index arrays, and the mesh's positions, edges, corners and faces),
``attributes`` (UV map and named attributes), ``normals`` (custom normals and smooth shading).
"""

from __future__ import annotations

import math
import time

import bpy
import numpy as np

from ..core import mesh_topology, teapot
from . import memory

MAX_RESOLUTION = 512
UV_MAP = "UVMap"
# Attribute name -> (data type, domain); all written by ``teapot_mesh``.
ATTRIBUTES = {
    "dp_du": ("FLOAT_VECTOR", "POINT"),
    "dp_dv": ("FLOAT_VECTOR", "POINT"),
    "patch_normal": ("FLOAT_VECTOR", "POINT"),
    "patch_uv": ("FLOAT2", "POINT"),
    "pole_axis": ("FLOAT_VECTOR", "POINT"),
    "patch_index": ("INT", "FACE"),
}
# From 4.5 on, a POINT FLOAT_VECTOR attribute of this name holds free custom normals (before,
# normals_split_custom_set_from_vertices: slower, and stored compressed to ~1e-4).
CUSTOM_NORMAL = "custom_normal"
FREE_NORMALS = bpy.app.version >= (4, 5, 0)
# Grid points evaluated at once: ~6 MB per float64 vector array (below glibc's 32 MB mmap limit).
CHUNK_POINTS = memory.CHUNK_POINTS

# Mesh custom property recording how a teapot mesh was built (resolution, sorted parts, size),
# so that copies at other resolutions (the displaced twin) can be rebuilt from the patches.
PARAMETERS_KEY = "analytic_bump_teapot"

MeshTooLarge = memory.MeshTooLarge


def part_names(parts=teapot.PARTS) -> list[str]:
    """Sorted part names from a set (or one name); ValueError if empty or unknown."""
    parts = {parts} if isinstance(parts, str) else set(parts)
    if not parts:
        raise ValueError("no teapot parts selected")
    teapot.patch_ids(parts)  # raises ValueError for unknown names
    return sorted(parts)


def patch_list(parts=teapot.PARTS) -> np.ndarray:
    """Patch ids (the data's order) of a set of part names; ValueError if empty or unknown."""
    return teapot.patch_ids(part_names(parts))


def check_resolution(resolution) -> int:
    """The resolution as an int in 1..MAX_RESOLUTION, else ValueError."""
    try:
        whole = not isinstance(resolution, bool) and int(resolution) == resolution
    except (TypeError, ValueError, OverflowError):
        whole = False
    if not whole:
        raise ValueError(f"resolution must be an integer, got {resolution!r}")
    resolution = int(resolution)
    if not 1 <= resolution <= MAX_RESOLUTION:
        raise ValueError(f"resolution must be between 1 and {MAX_RESOLUTION}, got {resolution}")
    return resolution


def mesh_counts(resolution: int, parts=teapot.PARTS) -> tuple[int, int, int, int]:
    """(vertices, edges, corners, faces) of the teapot mesh, without building it."""
    ids = patch_list(parts)
    return mesh_topology.counts(check_resolution(resolution), _collapsed(ids))


def check_memory(resolution: int, parts=teapot.PARTS) -> int:
    """Estimated bytes for the mesh; MeshTooLarge if that exceeds the available memory."""
    return _check_memory(check_resolution(resolution), _collapsed(patch_list(parts)))


def _check_memory(resolution: int, collapsed) -> int:
    counts = mesh_topology.counts(resolution, collapsed)
    return memory.check(*counts, what=f"A teapot at resolution {resolution}")


def teapot_mesh(resolution: int = 16, parts=teapot.PARTS, size: float = 1.0, name: str = "Teapot",
                timings: dict | None = None) -> bpy.types.Mesh:
    """A new Mesh datablock of the teapot's patches in ``parts``, scaled by ``size``; its
    ``PARAMETERS_KEY`` custom property records the three.

    Raises ValueError for bad arguments and MeshTooLarge (a MemoryError) when the mesh would
    not fit in the available memory -- both before anything is allocated.  ``timings``, if
    given, receives the seconds spent per step (see the module docstring).
    """
    resolution = check_resolution(resolution)
    parts = part_names(parts)
    ids = teapot.patch_ids(parts)
    try:
        size = float(size)
    except (TypeError, ValueError):
        raise ValueError(f"size must be a number, got {size!r}") from None
    if not (math.isfinite(size) and size > 0.0):
        raise ValueError(f"size must be a positive number, got {size!r}")
    collapsed = _collapsed(ids)
    _check_memory(resolution, collapsed)
    clock = _Clock(timings)

    arrays = vertex_arrays(resolution, ids, size)
    clock.lap("evaluation")

    topo = mesh_topology.build(resolution, collapsed)
    mesh = bpy.data.meshes.new(name)
    try:
        # Each array is dropped once Blender has its copy (a lower peak for large meshes).
        _set_geometry(mesh, topo, arrays.pop("position"))
        clock.lap("topology")
        _set_attributes(mesh, topo, arrays, ids)
        clock.lap("attributes")
        _set_normals(mesh, arrays.pop("patch_normal"))
        clock.lap("normals")
        mesh[PARAMETERS_KEY] = {"resolution": resolution, "parts": parts, "size": size}
    except BaseException:
        bpy.data.meshes.remove(mesh)
        raise
    return mesh


def vertex_arrays(resolution: int, ids, size: float = 1.0) -> dict[str, np.ndarray]:
    """Per-vertex float32 arrays, contiguous and flat in Blender's order (patch, v row, u column):
    position, dp_du, dp_dv, patch_normal, pole_axis (V*3 floats), patch_uv (V*2), and the
    per-grid-point (u, v) shared by all patches ('grid_uv', ((N+1)^2, 2))."""
    ids = np.asarray(ids)
    k, n1 = len(ids), resolution + 1
    fields = (("position", "position", size), ("dp_du", "dp_du", size), ("dp_dv", "dp_dv", size),
              ("patch_normal", "normal", 1.0))
    out = {key: np.empty((k, n1, n1, 3), dtype=np.float32) for key, _, _ in fields}
    # Evaluate a few patches at a time straight into the float32 arrays: the float64 temporaries
    # stay small (reused by the allocator instead of fresh pages) and in cache.
    step = max(1, CHUNK_POINTS // (n1 * n1))
    for start in range(0, k, step):
        part = slice(start, start + step)
        grid = teapot.evaluate_grid(resolution, ids[part])
        for key, src, scale in fields:
            for c in range(3):  # per component: long contiguous inner loops (3x faster)
                dst, val = out[key][part, ..., c], grid[src][..., c]
                if scale == 1.0:
                    np.copyto(dst, val, casting="same_kind")
                else:
                    np.multiply(val, scale, out=dst, casting="same_kind")
        del grid
    for key, _, _ in fields:
        out[key] = out[key].reshape(-1)
    t = np.linspace(0.0, 1.0, n1)  # the same parameters as teapot.evaluate_grid
    grid_uv = np.empty((n1, n1, 2), dtype=np.float32)
    grid_uv[..., 0] = t[None, :]
    grid_uv[..., 1] = t[:, None]
    out["grid_uv"] = grid_uv.reshape(-1, 2)
    out["patch_uv"] = _tile_rows([grid_uv.reshape(-1)] * k)
    axes = [teapot.pole_axis(int(i)) for i in ids]
    rows = {a: np.tile(np.array(a, dtype=np.float32), n1 * n1) for a in set(axes)}
    out["pole_axis"] = _tile_rows([rows[a] for a in axes])
    return out


def _tile_rows(rows) -> np.ndarray:
    """Concatenate equal-length 1-D arrays into one flat array (row copies run at memcpy speed,
    unlike a reshaped broadcast with short inner loops)."""
    out = np.empty((len(rows), len(rows[0])), dtype=rows[0].dtype)
    for k, row in enumerate(rows):
        out[k] = row
    return out.reshape(-1)


def _collapsed(ids) -> tuple:
    edges = teapot.collapsed_edges()
    return tuple(mesh_topology.single_edge(edges[int(k)]) for k in ids)


def _set_geometry(mesh, topo, position) -> None:
    """Elements, positions and connectivity: edges and corner edges come from the topology, so
    neither ``update(calc_edges=True)`` nor ``validate`` is needed."""
    mesh.vertices.add(topo.vertex_count)
    mesh.edges.add(topo.edge_count)
    mesh.loops.add(topo.corner_count)
    mesh.polygons.add(topo.face_count)
    _write(mesh, "position", "vector", position, mesh.vertices, "co")
    _write(mesh, ".edge_verts", "value", topo.edge_verts.reshape(-1), mesh.edges, "vertices")
    _write(mesh, ".corner_vert", "value", topo.corner_verts, mesh.loops, "vertex_index")
    _write(mesh, ".corner_edge", "value", topo.corner_edges, mesh.loops, "edge_index")
    mesh.polygons.foreach_set("loop_start", topo.loop_starts)


def _set_attributes(mesh, topo, arrays, ids) -> None:
    uv = mesh.uv_layers.new(name=UV_MAP, do_init=False)
    corner_uv = topo.corner_values(arrays["grid_uv"]).reshape(-1)
    mesh.attributes[uv.name].data.foreach_set("vector", corner_uv)
    for name, (data_type, domain) in ATTRIBUTES.items():
        if name == "patch_index":
            values = np.asarray(ids, dtype=np.int32)[topo.face_patch]
        elif name == "patch_normal":
            values = arrays[name]  # also the custom normals, set last
        else:
            values = arrays.pop(name)
        attr = mesh.attributes.new(name, data_type, domain)
        attr.data.foreach_set("value" if data_type == "INT" else "vector", values)
        del values


def _set_normals(mesh, normals) -> None:
    """Smooth shading and the exact normals as custom normals."""
    sharp = mesh.attributes.get("sharp_face")
    if sharp is not None:  # smooth = no sharp_face attribute (4.1+)
        mesh.attributes.remove(sharp)
    if FREE_NORMALS:
        mesh.attributes.new(CUSTOM_NORMAL, "FLOAT_VECTOR", "POINT").data.foreach_set("vector", normals)
    else:
        mesh.normals_split_custom_set_from_vertices(normals.reshape(-1, 3))
    mesh.update()


def _write(mesh, attribute, prop, values, fallback, fallback_prop) -> None:
    """``foreach_set`` on the named attribute's raw array (the fast path); on Blenders without
    that attribute, through the element collection."""
    attr = mesh.attributes.get(attribute)
    if attr is not None:
        try:
            attr.data.foreach_set(prop, values)
            return
        except (AttributeError, TypeError, RuntimeError):
            pass  # an internal attribute this Blender does not let Python write
    fallback.foreach_set(fallback_prop, values)


class _Clock:
    """Accumulates the seconds between laps into a dict (or does nothing)."""

    def __init__(self, timings):
        self.timings = timings
        self.last = time.perf_counter()

    def lap(self, name):
        now = time.perf_counter()
        if self.timings is not None:
            self.timings[name] = self.timings.get(name, 0.0) + now - self.last
        self.last = now
