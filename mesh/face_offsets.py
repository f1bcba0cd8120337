"""Each face's first corner (``MeshPolygon.loop_start``) written into a mesh, fast.

``polygons.foreach_set("loop_start", ...)`` is the API for it, and a slow one: the property has
a setter function instead of a raw array, so Blender calls it once per face, about 65 ns each
(10.7 ms for the adaptive twin's 165,128 triangles, 5.6 ms for a uniform twin's 83,028 quads:
more than the positions, edges and corners together, 1.4 ms; Blender 5.2.4, this project's
2-core machine).  Since Blender 4.0 a face's RNA pointer is its entry in the mesh's array of
face offsets (one int per face, then the corner count), which the setter stores the value in,
and taking a face's pointer makes that array the mesh's own (``face_offsets_for_write``).  So
where a probe shows that layout -- the first, second and last faces' pointers 4 bytes apart, and
two values set through the API read back at the second face's pointer -- the starts are copied
there in one numpy assignment, and two faces read back through the API; wherever the probe or
the check fails, ``foreach_set`` writes them.
"""

from __future__ import annotations

import contextlib
import ctypes

import numpy as np

INT = ctypes.c_int32
STRIDE = ctypes.sizeof(INT)  # bytes from one face's entry to the next
# Fewer faces than this go through foreach_set: the probe costs about 20 us (25 against 8 us for
# 100 faces), foreach_set 65 ns a face.
FAST_MIN_FACES = 1024
_api_only = [False]  # inside ``through_api``


@contextlib.contextmanager
def through_api():
    """Within it every ``write`` goes through ``foreach_set``, the API path (restored on leaving):
    for measuring what writing in place saves (bench/mesh_build.py)."""
    before = _api_only[0]
    _api_only[0] = True
    try:
        yield
    finally:
        _api_only[0] = before


def write(polygons, starts) -> bool:
    """Set ``polygons[i].loop_start = starts[i]`` for every face of a mesh whose faces were
    just added (``len(starts) == len(polygons)``); True where the fast path wrote them."""
    starts = np.ascontiguousarray(starts, dtype=np.int32).reshape(-1)
    if len(starts) != len(polygons):
        raise ValueError(f"{len(starts)} face starts for {len(polygons)} faces")
    if not _api_only[0] and len(starts) >= FAST_MIN_FACES and _write_in_place(polygons, starts):
        return True
    polygons.foreach_set("loop_start", starts)
    return False


def _write_in_place(polygons, starts) -> bool:
    n = len(starts)
    first, second, last = polygons[0], polygons[1], polygons[n - 1]
    base = first.as_pointer()
    if second.as_pointer() != base + STRIDE or last.as_pointer() != base + (n - 1) * STRIDE:
        return False
    probe = INT.from_address(base + STRIDE)
    for value in (7, 11):  # two values: a match is no leftover memory
        second.loop_start = value
        if probe.value != value:
            return False
    np.ctypeslib.as_array((INT * n).from_address(base))[:] = starts
    return last.loop_start == int(starts[-1]) and polygons[n // 2].loop_start == int(starts[n // 2])
