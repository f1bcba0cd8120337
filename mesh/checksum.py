"""Has the user moved a teapot's vertices since it was built?

The builder stores a checksum of the float32 vertex positions on the mesh (``POSITIONS_KEY``);
``is_edited`` compares it with the mesh's positions now.  The comparison reads every position
(about 1 ms per 100,000 vertices), so its answer is cached per mesh for ``REFRESH_S`` seconds:
a panel may ask on every redraw.  (Edit Mode changes reach the mesh when Edit Mode is left.)
"""

from __future__ import annotations

import time
import zlib

import numpy as np

# Mesh custom property: "<vertex count>:<crc32 of the float32 positions>" at build time.
POSITIONS_KEY = "analytic_bump_positions"
# Seconds an ``is_edited`` answer is reused for the same mesh (a redraw costs nothing then).
REFRESH_S = 1.0

_cache: dict[int, tuple[float, str, bool]] = {}


def clear_cache() -> None:
    """Forget every cached answer (mesh pointers of a file that was closed)."""
    _cache.clear()


def positions_checksum(positions) -> str:
    """The checksum of flat float32 positions (x0 y0 z0 x1 ...), as stored on the mesh."""
    flat = np.ascontiguousarray(positions, dtype=np.float32).reshape(-1)
    return f"{flat.size // 3}:{zlib.crc32(flat):08x}"


def mesh_checksum(mesh) -> str:
    """The checksum of ``mesh``'s vertex positions now."""
    flat = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", flat)
    return positions_checksum(flat)


def edited_now(mesh) -> bool | None:
    """``is_edited`` without its cache: every position read now."""
    stored = mesh.get(POSITIONS_KEY)
    if not isinstance(stored, str):
        return None
    return mesh_checksum(mesh) != stored


def is_edited(mesh, now: float | None = None) -> bool | None:
    """True if the vertices moved since the build, False if not, None if the mesh has no stored
    checksum (not built by the add-on, or built by a version that stored none)."""
    stored = mesh.get(POSITIONS_KEY)
    if not isinstance(stored, str):
        return None
    now = time.monotonic() if now is None else now
    key = mesh.as_pointer()
    hit = _cache.get(key)
    if hit is not None and hit[1] == stored and now - hit[0] < REFRESH_S:
        return hit[2]
    edited = edited_now(mesh)
    _cache[key] = (now, stored, edited)
    if len(_cache) > 64:  # meshes come and go; keep the newest answers only
        for old in sorted(_cache, key=lambda k: _cache[k][0])[:32]:
            del _cache[old]
    return edited
