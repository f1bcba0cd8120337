"""Build the teapot as a Blender Mesh datablock, fast: numpy arrays prepared once (float32 and
int32, contiguous) and written with ``foreach_set`` straight into Blender's attribute arrays.

The mesh: every patch its own (N+1) x (N+1) vertex grid (not welded), quads, triangles along
collapsed edges (see ``core.mesh_topology``), smooth shading with the exact unit normals as
custom normals, a UV map, the per-point attributes listed in ``ATTRIBUTES``, each face's patch
control points (``CONTROL_POINTS``, face attributes; left out where no material reads them: a
twin shaded with its mesh normals) and a checksum of the positions (for ``checksum.is_edited``).

Steps and their names in ``timings``: ``evaluation`` (the Bezier grids and their float32
copies), ``topology`` (index arrays, and the mesh's positions, edges, corners and faces),
``attributes`` (UV map and named attributes), ``normals`` (custom normals and smooth shading).
"""

from __future__ import annotations

import functools
import math
import time

import bpy
import numpy as np

from ..core import mesh_topology, patch_frame, shape, tea_set, teapot
from ..core import progress as core_progress
from . import checksum, face_offsets, memory

MAX_RESOLUTION = 512
UV_MAP = "UVMap"
# Attribute name -> (data type, domain); all written by ``teapot_mesh``.
ATTRIBUTES = {
    "dp_du": ("FLOAT_VECTOR", "POINT"),
    "dp_dv": ("FLOAT_VECTOR", "POINT"),
    "patch_normal": ("FLOAT_VECTOR", "POINT"),
    "patch_uv": ("FLOAT2", "POINT"),
    "pole_axis": ("FLOAT_VECTOR", "POINT"),
    "dn_du": ("FLOAT_VECTOR", "POINT"),
    "dn_dv": ("FLOAT_VECTOR", "POINT"),
    "patch_index": ("INT", "FACE"),
}
# The 16 control points of each face's patch (object space, constant per face: no interpolation),
# packed into 12 FLOAT_COLOR attributes on FACE (``core.patch_frame.packed_slot``: four floats
# each, so that EEVEE's 15 attributes per material hold them).  The AB Patch Frame group
# evaluates the frame from them; written by ``write_control_points``.
CONTROL_POINTS = patch_frame.CONTROL_POINT_NAMES
CONTROL_POINT_TYPE = ("FLOAT_COLOR", "FACE")
# From 4.5 on, a POINT FLOAT_VECTOR attribute of this name holds free custom normals (before,
# normals_split_custom_set_from_vertices: slower, and stored compressed to ~1e-4).
CUSTOM_NORMAL = "custom_normal"
FREE_NORMALS = bpy.app.version >= (4, 5, 0)
# ``vertex_arrays`` (whole patches, or rows of one) and ``point_arrays`` (any run of points)
# evaluate blocks of at most this many points: their float64 temporaries (~430 B a point) stay
# in a core's 2 MiB L2 cache.  Measured (vertex_arrays alone, N = 256, loaded 2-core machine,
# before the component-major layout): 1 << 18 points 1190 ms, 1 << 15 743, 1 << 14 574,
# 1 << 13 638, 1 << 12 735 (smaller blocks pay numpy's per-call overhead).
BLOCK_POINTS = 1 << 14
# ``point_arrays`` evaluates cells' inner grids as tensor products where a cell has at least
# GRID_CELL_POINTS of them (20 x 20) and its shape GRID_MIN_POINTS in all (a call costs ~0.3 ms);
# the rest point by point.  Measured (numpy alone, interleaved medians): the close-up's plan
# (1.27 M triangles, cells of ~35 x 35) 251 -> 190 ms; the comparison camera's a-priori plan at 1 px (165 k, cells of ~12 x 12)
# no faster with grids of 16 x 16 and up (29.5 against 32.2 ms: its boundary loops are a fifth
# of its vertices and cost more point by point), so below 20 x 20 cells stay on the points' path.
GRID_MIN_POINTS = 1 << 11
GRID_CELL_POINTS = 400

# Mesh custom property recording how a teapot mesh was built (resolution, sorted parts, size),
# so that copies at other resolutions (the displaced twin) can be rebuilt from the patches.
PARAMETERS_KEY = "analytic_bump_teapot"

MeshTooLarge = memory.MeshTooLarge
# Mesh custom properties naming the patch set a mesh was built from: its model (a tea-set model
# or tea_set.IMPORTED) and, for an imported set, its oriented control nets (K * 48 floats).
MODEL_KEY = "analytic_bump_model"
NETS_KEY = "analytic_bump_nets"


def record_patch_set(mesh, ps) -> None:
    """Record on ``mesh`` which patch set it was built from (``patch_set_of`` reads it back)."""
    mesh[MODEL_KEY] = ps.model
    if ps.model in tea_set.MODELS:
        if NETS_KEY in mesh:
            del mesh[NETS_KEY]
    else:
        mesh[NETS_KEY] = ps.patches().reshape(-1).tolist()


def patch_set_of(mesh):
    """The patch set a mesh of the add-on was built from (``record_patch_set``); a mesh from
    before the model was recorded is the teapot's.  ValueError for unreadable records."""
    model = mesh.get(MODEL_KEY, "TEAPOT")
    if model in tea_set.MODELS:
        return tea_set.patch_set(model)
    nets = mesh.get(NETS_KEY)
    if model != tea_set.IMPORTED or nets is None or len(nets) % 48 or not len(nets):
        raise ValueError(f"{mesh.name!r} records an unknown patch set ({model!r})")
    return tea_set.imported(np.asarray(nets, dtype=np.float64).reshape(-1, 4, 4, 3), orient=False)


def object_patch_set(ob):
    """The patch set of ``ob``'s mesh if the add-on built it from patches (``patch_set_of``),
    else None (no object, not a mesh, a mesh of the user's).  ValueError for unreadable records."""
    data = getattr(ob, "data", None)
    if data is None or getattr(ob, "type", None) != "MESH" or data.get(PARAMETERS_KEY) is None:
        return None
    return patch_set_of(data)


def part_names(parts=None, patch_set=None) -> list[str]:
    """Sorted part names from a set (or one name; None: all the patch set's parts); ValueError
    if empty or unknown.  ``patch_set``: the teapot's by default."""
    ps = teapot.patch_set_or_teapot(patch_set)
    parts = set(ps.parts) if parts is None else {parts} if isinstance(parts, str) else set(parts)
    if not parts:
        raise ValueError(f"no {ps.model.lower()} parts selected")
    ps.patch_ids(parts)  # raises ValueError for unknown names
    return sorted(parts)


def patch_list(parts=None, patch_set=None) -> np.ndarray:
    """Patch ids (the data's order) of a set of part names; ValueError if empty or unknown."""
    return teapot.patch_set_or_teapot(patch_set).patch_ids(part_names(parts, patch_set))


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


def mesh_counts(resolution: int, parts=None, patch_set=None) -> tuple[int, int, int, int]:
    """(vertices, edges, corners, faces) of the teapot mesh, without building it."""
    ids = patch_list(parts, patch_set)
    return mesh_topology.counts(check_resolution(resolution), _collapsed(ids, patch_set))


def check_memory(resolution: int, parts=None, patch_set=None) -> int:
    """Estimated bytes for the mesh; MeshTooLarge if that exceeds the available memory."""
    return _check_memory(check_resolution(resolution), _collapsed(patch_list(parts, patch_set), patch_set))


def _check_memory(resolution: int, collapsed, control_points: bool = True) -> int:
    counts = mesh_topology.counts(resolution, collapsed)
    return memory.check(*counts, what=f"A teapot at resolution {resolution}", control_points=control_points)


# Where each step of a build ends, as a fraction of the whole (``progress``): the steps' shares
# of a uniform build at N = 256 (warm, 5.2.4, without the control points, as a Mesh-shaded twin:
# evaluation 0.29 s, topology 0.22, attributes 0.13, normals 0.01; the control points add about
# 0.25 s to attributes), and of the adaptive twin's (its topology arrays 18 ms, evaluation 30,
# writes 19).
UNIFORM_STEP_ENDS = (0.45, 0.8, 0.99, 1.0)  # evaluation, topology, attributes, normals
ADAPTIVE_STEP_ENDS = (0.25, 0.7, 0.85, 0.99, 1.0)  # topology arrays, evaluation, then as above


def teapot_mesh(resolution: int = 16, parts=None, size: float = 1.0, name: str = "Teapot",
                timings: dict | None = None, control_points: bool = True, progress=None,
                patch_set=None) -> bpy.types.Mesh:
    """A new Mesh datablock of the teapot's patches in ``parts``, scaled by ``size``; its
    ``PARAMETERS_KEY`` custom property records the three.  ``control_points=False`` leaves out
    the ``CONTROL_POINTS`` face attributes (192 B a face; only the PATCH frame reads them).

    Raises ValueError for bad arguments and MeshTooLarge (a MemoryError) when the mesh would
    not fit in the available memory -- both before anything is allocated.  ``timings``, if
    given, receives the seconds spent per step (see the module docstring); ``progress``, if
    given, is called with the fraction done (0 to 1) as the build goes: a build at N = 256
    takes about a second.  ``patch_set``: the patches (a ``core.patch_set.PatchSet``; the
    teapot's by default), recorded on the mesh (``record_patch_set``).
    """
    ps = teapot.patch_set_or_teapot(patch_set)
    resolution = check_resolution(resolution)
    parts = part_names(parts, ps)
    ids = ps.patch_ids(parts)
    try:
        size = float(size)
    except (TypeError, ValueError):
        raise ValueError(f"size must be a number, got {size!r}") from None
    if not (math.isfinite(size) and size > 0.0):
        raise ValueError(f"size must be a positive number, got {size!r}")
    collapsed = _collapsed(ids, ps)
    _check_memory(resolution, collapsed, control_points)
    clock = _Clock(timings, progress, UNIFORM_STEP_ENDS)

    arrays = vertex_arrays(resolution, ids, size, progress=clock.step_progress(), patch_set=ps)
    clock.lap("evaluation")

    topo = mesh_topology.build(resolution, collapsed)
    mesh = bpy.data.meshes.new(name)
    try:
        write_mesh(mesh, topo, arrays, ids, size, clock, control_points, patch_set=ps)
        mesh[PARAMETERS_KEY] = {"resolution": resolution, "parts": parts, "size": size}
        record_patch_set(mesh, ps)
    except BaseException:
        bpy.data.meshes.remove(mesh)
        raise
    return mesh


def write_mesh(mesh, topo, arrays, ids, size: float, clock=None, control_points: bool = True,
               patch_set=None) -> None:
    """Everything a teapot mesh holds, written into the empty ``mesh`` from a topology
    (``core.mesh_topology``'s or ``core.adaptive_topology``'s) and the vertex arrays of
    ``vertex_arrays`` or ``point_arrays`` (consumed): the one writer of both builders.  The
    ``CONTROL_POINTS`` face attributes only with ``control_points``."""
    clock = clock or _Clock(None)
    # Each array is dropped once Blender has its copy (a lower peak for large meshes).
    position = arrays.pop("position")
    _set_geometry(mesh, topo, position)
    mesh[checksum.POSITIONS_KEY] = checksum.positions_checksum(position)
    del position
    clock.lap("topology")
    _set_attributes(mesh, topo, arrays, ids)
    if control_points:
        write_control_points(mesh, np.asarray(ids)[topo.face_patch], size, patch_set=patch_set)
    clock.lap("attributes")
    _set_normals(mesh, arrays.pop("patch_normal"))
    clock.lap("normals")


# The per-vertex vector attributes: (attribute, key of the core's evaluation, scaled by size).
# Both builders (uniform grids: ``vertex_arrays``; any (patch, u, v): ``point_arrays``) write
# exactly these, from the same core quantities.
POINT_FIELDS = (("position", "position", True), ("dp_du", "dp_du", True), ("dp_dv", "dp_dv", True),
                ("patch_normal", "normal", False), ("dn_du", "dn_du", False), ("dn_dv", "dn_dv", False))


def vertex_arrays(resolution: int, ids, size: float = 1.0, progress=None, patch_set=None) -> dict[str, np.ndarray]:
    """Per-vertex float32 arrays, contiguous and flat in Blender's order (patch, v row, u column):
    position, dp_du, dp_dv, patch_normal, dn_du, dn_dv, pole_axis (V*3 floats), patch_uv (V*2),
    and the per-grid-point (u, v) shared by all patches ('grid_uv', ((N+1)^2, 2)).  dn_du, dn_dv
    (the derivatives of the unit normal, limits at collapsed edges included) do not change with
    ``size``.  ``progress(fraction)`` after each block.  ``patch_set``: the teapot's by default."""
    ps = teapot.patch_set_or_teapot(patch_set)
    ids = np.asarray(ids)
    k, n1 = len(ids), resolution + 1
    fields = tuple((key, src, size if scaled else 1.0) for key, src, scaled in POINT_FIELDS)
    P = ps.patches()[ids]
    out = {key: np.empty((k, n1, n1, 3), dtype=np.float32) for key, _, _ in fields}
    # Evaluate a block of patches, or of one patch's grid rows, at a time straight into the
    # float32 arrays: the float64 temporaries stay small (reused by the allocator instead of
    # fresh pages) and in the core's cache.
    step = max(1, BLOCK_POINTS // (n1 * n1))  # patches per block
    blocks = -(-n1 * n1 // BLOCK_POINTS) if step == 1 else 1  # row blocks per patch, equal sizes
    rows_per_block = -(-n1 // blocks)
    for start in range(0, k, step):
        part = slice(start, start + step)
        for first in range(0, n1, rows_per_block):
            rows = slice(first, first + rows_per_block)
            grid = ps.evaluate_grid(resolution, ids[part], second=True, rows=rows)
            grid["dn_du"], grid["dn_dv"] = shape.grid_derivatives(grid, P[part], resolution, rows)
            for key, src, scale in fields:
                for c in range(3):  # per component: long contiguous inner loops (3x faster)
                    dst, val = out[key][part, rows, :, c], grid[src][..., c]
                    if scale == 1.0:
                        np.copyto(dst, val, casting="same_kind")
                    else:
                        np.multiply(val, scale, out=dst, casting="same_kind")
            del grid
            if progress is not None:
                progress((start * n1 + min(first + rows_per_block, n1) * min(step, k - start)) / (k * n1))
    for key, _, _ in fields:
        out[key] = out[key].reshape(-1)
    t = np.linspace(0.0, 1.0, n1)  # the same parameters as teapot.evaluate_grid
    grid_uv = np.empty((n1, n1, 2), dtype=np.float32)
    grid_uv[..., 0] = t[None, :]
    grid_uv[..., 1] = t[:, None]
    out["grid_uv"] = grid_uv.reshape(-1, 2)
    out["patch_uv"] = _tile_rows([grid_uv.reshape(-1)] * k)
    axes = [ps.pole_axis(int(i)) for i in ids]
    rows = {a: np.tile(np.array(a, dtype=np.float32), n1 * n1) for a in set(axes)}
    out["pole_axis"] = _tile_rows([rows[a] for a in axes])
    return out


def point_arrays(ids, uv, size: float = 1.0, progress=None, grids=None, runs=None,
                 patch_set=None) -> dict[str, np.ndarray]:
    """``vertex_arrays`` for vertices at any (patch id, u, v) (the adaptive twin): the same keys
    and float32 layouts, from ``teapot.evaluate_patch_points`` and ``shape.point_derivatives``;
    'grid_uv' is per vertex here (V, 2), as ``core.adaptive_topology``'s corner_values expects.
    Points of one patch come in runs (the adaptive twin's do); blocks of ``BLOCK_POINTS`` points
    are evaluated at a time, as in ``vertex_arrays``; ``progress(fraction)`` after each.
    ``grids``: the cells' inner grids among the vertices (``AdaptiveTopology.inner_grids``),
    evaluated as tensor products (``teapot.evaluate_cell_grids``), the other vertices point by
    point.  ``runs``: a function of the vertices ``rows`` (a slice or ascending indices) giving
    their runs of one patch and lattices (``AdaptiveTopology.point_runs``), for
    ``teapot.evaluate_patch_points``; by default found by sorting each run's parameters.
    ``patch_set``: the teapot's by default."""
    ps = teapot.patch_set_or_teapot(patch_set)
    ids = np.asarray(ids)
    uv = np.asarray(uv, dtype=np.float64)
    out = {key: np.empty((len(ids), 3), dtype=np.float32) for key, _, _ in POINT_FIELDS}
    P = ps.patches()
    scale = ps.patch_scales()
    blocks = []  # (rows: slices, or the vertices in the order the block evaluates them; evaluate)
    if grids is None:
        for start in range(0, len(ids), BLOCK_POINTS):
            rows = slice(start, min(start + BLOCK_POINTS, len(ids)))
            blocks.append(([rows], functools.partial(_evaluate_points, ps, ids, uv, rows, runs)))
    else:
        on_grid = np.zeros(len(ids), dtype=bool)
        for rows, cells, nu, nv in _grid_blocks(grids):  # each cell's rows: one slice
            for r in rows:
                on_grid[r] = True
            blocks.append((rows, functools.partial(ps.evaluate_cell_grids, grids.patch[cells], grids.origin[cells],
                                                   grids.scale[cells], nu, nv)))
        rest = np.flatnonzero(~on_grid)
        if len(rest) == len(ids):  # no grid: the points' slices, as without grids
            return point_arrays(ids, uv, size, progress, runs=runs, patch_set=ps)
        for start in range(0, len(rest), BLOCK_POINTS):
            rows = rest[start:start + BLOCK_POINTS]
            blocks.append((rows, functools.partial(_evaluate_points, ps, ids, uv, rows, runs)))
    done = 0
    for rows, evaluate in blocks:
        d = evaluate()
        if isinstance(rows, np.ndarray) or len(rows) == 1:
            picked = rows if isinstance(rows, np.ndarray) else rows[0]
        else:
            picked = np.concatenate([np.arange(r.start, r.stop) for r in rows])
        k, u, v = ids[picked], uv[picked, 0], uv[picked, 1]
        d["dn_du"], d["dn_dv"] = shape.point_derivatives(P, d, u, v, scale[k], patch=k)
        for key, src, scaled in POINT_FIELDS:
            factor = size if scaled else 1.0
            for c in range(3):  # per component: the core's arrays keep them apart
                if isinstance(rows, np.ndarray):
                    out[key][rows, c] = d[src][:, c] * factor if factor != 1.0 else d[src][:, c]
                    continue
                first = 0
                for r in rows:  # slices (half a scattered write's time)
                    n = r.stop - r.start
                    if factor == 1.0:  # a cast copy: 1.9 against 2.8 ns a number for the product
                        np.copyto(out[key][r, c], d[src][first:first + n, c], casting="same_kind")
                    else:
                        np.multiply(d[src][first:first + n, c], factor, out=out[key][r, c], casting="same_kind")
                    first += n
        del d
        done += len(k)
        if progress is not None:
            progress(done / max(len(ids), 1))
    for key, _, _ in POINT_FIELDS:
        out[key] = out[key].reshape(-1)
    out["grid_uv"] = uv.astype(np.float32)
    out["patch_uv"] = out["grid_uv"].reshape(-1).copy()
    axes = ps.pole_axes().astype(np.float32)
    run_patch, run_length = _runs(ids)  # repeated per run: a gather per vertex took 3.1 ms (86 k)
    out["pole_axis"] = np.repeat(axes[run_patch], run_length, axis=0).reshape(-1)
    return out


def _runs(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The value of each run of equal ``values`` (1-D) and the run's length."""
    starts = np.flatnonzero(np.concatenate((np.ones(min(len(values), 1), dtype=bool), values[1:] != values[:-1])))
    return values[starts], np.diff(np.append(starts, len(values)))


def _evaluate_points(ps, ids, uv, rows, runs):
    """``ps.evaluate_patch_points`` of the vertices ``rows``, with ``runs(rows)`` if given."""
    return ps.evaluate_patch_points(ids[rows], uv[rows, 0], uv[rows, 1], runs=None if runs is None else runs(rows))


def _grid_blocks(grids):
    """(vertex rows: a slice per cell, cell indices, nu, nv) of blocks of cells with the same
    interior rates, each of at most ``BLOCK_POINTS`` points (or one cell), rows in the order
    ``teapot.evaluate_cell_grids`` gives its points; cells of fewer than ``GRID_CELL_POINTS``
    inner points, and shapes of fewer than ``GRID_MIN_POINTS`` in all, are left out (to the
    point-by-point path)."""
    rates, starts = np.asarray(grids.rates), np.asarray(grids.start)
    sizes = (rates[:, 0] - 1) * (rates[:, 1] - 1)
    order = np.lexsort((rates[:, 1], rates[:, 0]))
    bounds = np.flatnonzero(np.any(np.diff(rates[order], axis=0) != 0, axis=1)) + 1
    for group in np.split(order, bounds):
        n = int(sizes[group[0]])
        if n < GRID_CELL_POINTS or n * len(group) < GRID_MIN_POINTS:
            continue
        per = max(1, BLOCK_POINTS // n)
        for first in range(0, len(group), per):
            cells = group[first:first + per]
            nu, nv = (int(x) for x in rates[cells[0]])
            yield [slice(a, a + n) for a in starts[cells].tolist()], cells, nu, nv


def _tile_rows(rows) -> np.ndarray:
    """Concatenate equal-length 1-D arrays into one flat array (row copies run at memcpy speed,
    unlike a reshaped broadcast with short inner loops)."""
    out = np.empty((len(rows), len(rows[0])), dtype=rows[0].dtype)
    for k, row in enumerate(rows):
        out[k] = row
    return out.reshape(-1)


def _collapsed(ids, patch_set=None) -> tuple:
    edges = teapot.patch_set_or_teapot(patch_set).collapsed_edges()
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
    face_offsets.write(mesh.polygons, topo.loop_starts)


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


def write_control_points(mesh, face_patches, size: float = 1.0, patch_set=None) -> None:
    """Write (or overwrite) the ``CONTROL_POINTS`` face attributes: the control points of
    patch ``face_patches[f]`` (ids 0..31 in the data's order, oriented as ``teapot.patches``)
    scaled by ``size``, on every face f.  For any teapot mesh builder (faces in any order)."""
    face_patches = np.asarray(face_patches, dtype=np.int64).reshape(-1)
    if face_patches.size != len(mesh.polygons):
        raise ValueError(f"{face_patches.size} face patch ids for {len(mesh.polygons)} faces")
    if face_patches.size == 0:
        return
    # Runs of equal patch ids (the teapot's faces come patch by patch): one repeat per point.
    run_patch, run_length = _runs(face_patches)
    cps = (teapot.patch_set_or_teapot(patch_set).patches() * size).astype(np.float32)[run_patch]  # (runs, 4, 4, 3)
    write_packed_control_points(mesh, patch_frame.pack_control_points(cps), run_length)


def write_packed_control_points(mesh, packed, repeats=None) -> None:
    """Write the ``CONTROL_POINTS`` face attributes from ``packed`` (rows, 12, 4) float32
    (``core.patch_frame.pack_control_points``), row r on ``repeats[r]`` faces in turn (None: one
    each); an attribute of the name with another type or domain is replaced."""
    data_type, domain = CONTROL_POINT_TYPE
    for k, name in enumerate(CONTROL_POINTS):
        values = packed[:, k] if repeats is None else np.repeat(packed[:, k], repeats, axis=0)
        values = np.ascontiguousarray(values, dtype=np.float32).reshape(-1)
        attr = mesh.attributes.get(name)
        if attr is not None and (attr.domain != domain or attr.data_type != data_type):
            mesh.attributes.remove(attr)
            attr = None
        if attr is None:
            attr = mesh.attributes.new(name, data_type, domain)
        attr.data.foreach_set("color", values)
        del values


def upgrade_control_points(mesh) -> bool:
    """A mesh saved before the control points were packed (the 16 FLOAT_VECTOR face attributes
    ``core.patch_frame.LEGACY_CONTROL_POINT_NAMES``): write the packed ``CONTROL_POINTS`` from
    them and remove them.  Returns whether it did; a mesh without all 16 is left alone."""
    legacy = patch_frame.LEGACY_CONTROL_POINT_NAMES
    attrs = [mesh.attributes.get(name) for name in legacy]
    if any(a is None or a.domain != "FACE" or a.data_type != "FLOAT_VECTOR" for a in attrs):
        return False
    faces = len(mesh.polygons)
    cps = np.empty((16, faces * 3), np.float32)
    for k, attr in enumerate(attrs):
        attr.data.foreach_get("vector", cps[k])
    cps = cps.reshape(4, 4, faces, 3).transpose(2, 0, 1, 3)  # (faces, 4, 4, 3)
    write_packed_control_points(mesh, patch_frame.pack_control_points(cps))
    for name in legacy:
        mesh.attributes.remove(mesh.attributes[name])
    return True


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
    """Accumulates the seconds between laps into a dict (or does nothing), and reports each
    lap's end as progress: lap i ends at ``ends[i]`` of the build (``UNIFORM_STEP_ENDS``)."""

    def __init__(self, timings, progress=None, ends=(1.0,)):
        self.timings = timings
        self.last = time.perf_counter()
        self.steps = core_progress.stages(progress, ends)  # Nones without progress
        self.done = 0

    def step_progress(self):
        """The progress callback of the step now under way (None without progress)."""
        return self.steps[self.done] if self.done < len(self.steps) else None

    def lap(self, name):
        now = time.perf_counter()
        if self.timings is not None:
            self.timings[name] = self.timings.get(name, 0.0) + now - self.last
        self.last = now
        report = self.step_progress()
        if report is not None:
            report(1.0)
            self.done += 1
