"""Will a mesh fit in memory?  An estimate of the bytes a teapot mesh needs, and the memory
available, so that an over-large resolution is refused before anything is allocated.

No bpy here: the estimate counts arrays, and the available memory comes from the OS.
"""

from __future__ import annotations

import ctypes
import os
import sys

# Set this environment variable to a number of bytes to pretend that only that much memory is
# available (tests, or a user who wants a tighter bound than the machine's).
LIMIT_ENV = "ANALYTIC_BUMP_MEMORY_LIMIT"

# Bytes per element, counted from the arrays alive at the build's peak (see mesh/build.py), and
# what Blender derives from the mesh afterwards.  numpy: float32 position, dp_du, dp_dv, normal,
# dn_du, dn_dv, pole_axis (7 x 12 B) and patch_uv (8 B); Blender: position, the six vector
# attributes and custom_normal (8 x 12 B), patch_uv 8 B, selection 1 B.
PER_VERTEX = 7 * 12 + 8 + 8 * 12 + 8 + 1
# numpy edge_verts 8 B; Blender .edge_verts 8 B and selection 1 B.
PER_EDGE = 8 + 8 + 1
# numpy and Blender each: corner vertex and edge (2 x 4 B) and UV (8 B); Blender later: corner
# normals (12 B) and viewport draw buffers (~24 B).
PER_CORNER = 16 + 16 + 12 + 24
# numpy loop_starts, face_patch, patch_index (3 x 4 B); Blender offsets, patch_index (2 x 4 B),
# selection 1 B and face normals 12 B.
PER_FACE = 12 + 8 + 1 + 12
# Where the mesh carries them: one packed control-point array at a time in numpy (16 B) and the
# 12 packed control-point face attributes (12 x 16 B, build.CONTROL_POINTS: the 16 points' 192 B).
PER_FACE_CONTROL_POINTS = 16 + 12 * 16
# The float64 evaluation's working set, counted for at most this many points (the builders
# evaluate blocks of build.BLOCK_POINTS = 16,384, far fewer: a margin), each
# ~430 B with its temporaries (9 vectors x 24 B: p, its five derivatives, n, n_u, n_v; the
# normal's ~90 B; m, m_u, m_v and their cross-product temporaries for n_u, n_v ~120 B).
CHUNK_POINTS = 1 << 18
PER_CHUNK_POINT = 430
# Margin for what is not counted (allocator slack, undo and evaluated copies -- both share
# arrays with the mesh in 4.x).  Measured peak RSS growth while adding a resolution-256 teapot
# headless (Blender 5.2): ~330 B per vertex; this estimate: ~610 B per vertex.
SAFETY = 1.25


class MeshTooLarge(MemoryError):
    """The requested mesh would not fit in the memory available."""


def estimate_bytes(vertices: int, edges: int, corners: int, faces: int, control_points: bool = True) -> int:
    """Peak bytes needed to build and keep a mesh of these element counts (``control_points``:
    with the packed control-point face attributes)."""
    per_face = PER_FACE + (PER_FACE_CONTROL_POINTS if control_points else 0)
    raw = vertices * PER_VERTEX + edges * PER_EDGE + corners * PER_CORNER + faces * per_face
    raw += min(vertices, CHUNK_POINTS) * PER_CHUNK_POINT
    return int(raw * SAFETY)


_budget_bytes: int | None = None  # the add-on preferences' memory budget (None: automatic)


def set_budget(n_bytes: int | None) -> None:
    """Use at most ``n_bytes`` (the Preferences' memory budget); None or 0: what the system
    says is available.  The environment variable still wins (tests, farms)."""
    global _budget_bytes
    _budget_bytes = int(n_bytes) if n_bytes else None


def available_bytes() -> int | None:
    """Memory this process may still use, in bytes, or None where it cannot be told.

    ``ANALYTIC_BUMP_MEMORY_LIMIT`` overrides; otherwise Linux's MemAvailable (capped by a cgroup
    limit), Windows' available physical memory, or elsewhere the physical memory size.
    """
    override = os.environ.get(LIMIT_ENV, "").strip()
    if override:
        try:
            return int(float(override))
        except ValueError:
            raise ValueError(f"{LIMIT_ENV} must be a number of bytes, got {override!r}") from None
    if _budget_bytes is not None:
        return _budget_bytes
    if sys.platform.startswith("linux"):
        found = _linux_available()
        if found is not None:
            return found
    if sys.platform == "win32":
        return _windows_available()
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def check(vertices: int, edges: int, corners: int, faces: int, what: str = "mesh",
          control_points: bool = True) -> int:
    """Raise MeshTooLarge unless the estimate fits in the available memory; returns the estimate."""
    need = estimate_bytes(vertices, edges, corners, faces, control_points)
    have = available_bytes()
    if have is not None and need > have:
        if _budget_bytes is not None and not os.environ.get(LIMIT_ENV, "").strip():
            # the user's own setting, not the machine's memory (the variable stands for the latter)
            limit = (f"your memory budget (Preferences › Add-ons › Analytic Bump) is {_gib(have)}; "
                     "lower the resolution or raise the budget")
        else:
            limit = f"only {_gib(have)} is available; lower the resolution"
        raise MeshTooLarge(f"{what} needs about {_gib(need)} of memory ({vertices:,} vertices) but {limit}")
    return need


def _gib(n: int) -> str:
    return f"{n / 2**30:.2f} GiB" if n >= 2**28 else f"{n / 2**20:.0f} MiB"


def _linux_available() -> int | None:
    found = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    found = int(line.split()[1]) * 1024  # the file counts kB
                    break
    except (OSError, ValueError, IndexError):
        pass
    if found is None:
        try:
            found = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (AttributeError, ValueError, OSError):
            return None
    # A container's cgroup (v2) limit, less what the cgroup already uses.
    try:
        with open("/sys/fs/cgroup/memory.max") as f:
            limit = f.read().strip()
        if limit != "max":
            with open("/sys/fs/cgroup/memory.current") as f:
                used = int(f.read().strip())
            found = min(found, int(limit) - used)
    except (OSError, ValueError):
        pass
    return found


def _windows_available() -> int | None:
    class MemoryStatusEx(ctypes.Structure):
        _fields_ = [
            ("dwLength", ctypes.c_ulong),
            ("dwMemoryLoad", ctypes.c_ulong),
            ("ullTotalPhys", ctypes.c_ulonglong),
            ("ullAvailPhys", ctypes.c_ulonglong),
            ("ullTotalPageFile", ctypes.c_ulonglong),
            ("ullAvailPageFile", ctypes.c_ulonglong),
            ("ullTotalVirtual", ctypes.c_ulonglong),
            ("ullAvailVirtual", ctypes.c_ulonglong),
            ("ullAvailExtendedVirtual", ctypes.c_ulonglong),
        ]

    status = MemoryStatusEx()
    status.dwLength = ctypes.sizeof(status)
    try:
        if ctypes.windll.kernel32.GlobalMemoryStatusEx(ctypes.byref(status)):
            return int(status.ullAvailPhys)
    except (AttributeError, OSError):
        pass
    return None
