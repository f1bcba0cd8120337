"""The Utah teapot (Martin Newell, 1975): 32 bicubic Bezier patches, oriented outwards.

The control points come from ``data/newell_teapot.txt`` (the project's copy of the canonical
file).  Each patch is a (4, 4, 3) array indexed [i, j] with u along i and v along j (see
``bezier``).  Orientation is decided once per patch and recorded in ``SWAP_UV``: where the data's
order gives an inward normal p_u x p_v, the patch's u and v are swapped (``orientation.swaps``
finds the same from the data alone).  The evaluation is ``patch_set.PatchSet``'s: the functions
here are the teapot's set's (``patch_set()``), kept as the teapot's own API.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from .patch_set import EDGES, NO_POLE, POLE_AXIS, PatchSet, edge_uv  # noqa: F401  (the teapot's API)

DATA_FILE = Path(__file__).with_name("data") / "newell_teapot.txt"

PARTS = ("RIM", "BODY", "LID", "HANDLE", "SPOUT", "BOTTOM")

# Patch groups, from the data file's header (one-based there): rim 1-4, body 5-12, handle 13-16,
# spout 17-20, lid 21-28, bottom 29-32.
PATCH_PART = ("RIM",) * 4 + ("BODY",) * 8 + ("HANDLE",) * 4 + ("SPOUT",) * 4 + ("LID",) * 8 + ("BOTTOM",) * 4

# Per patch: True where the data's (row, column) order makes p_u x p_v point into the teapot, so
# u and v are swapped.  Decided by ray parity (tests/core/test_teapot.py re-checks it): with u
# along the data's rows, all 32 of Newell's patches face inwards.
SWAP_UV = (True,) * 32


def parse(text: str) -> np.ndarray:
    """Parse the data format (see the file's header) into raw control nets (K, 4, 4, 3)."""
    lines = [ln.strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln and not ln.startswith("#")]
    try:
        count = int(lines[0])
        index = np.array([[int(x) for x in ln.split(",")] for ln in lines[1 : 1 + count]])
        npoints = int(lines[1 + count])
        points = np.array([[float(x) for x in ln.split(",")] for ln in lines[2 + count : 2 + count + npoints]])
    except (ValueError, IndexError) as exc:
        raise ValueError(f"malformed teapot data: {exc}") from None
    if index.shape != (count, 16) or points.shape != (npoints, 3):
        raise ValueError("malformed teapot data: wrong number of indices or coordinates")
    if index.min() < 1 or index.max() > npoints:
        raise ValueError("malformed teapot data: control-point index out of range")
    return points[index - 1].reshape(count, 4, 4, 3)


@functools.lru_cache(maxsize=1)
def raw_patches() -> np.ndarray:
    """Control nets in the data's own order and orientation, (32, 4, 4, 3) float64."""
    return parse(DATA_FILE.read_text())


@functools.lru_cache(maxsize=1)
def _oriented() -> np.ndarray:
    raw = raw_patches()
    out = np.array([p.transpose(1, 0, 2) if s else p for p, s in zip(raw, SWAP_UV)])
    out.setflags(write=False)
    return out


def patches() -> np.ndarray:
    """Outward-oriented control nets, (32, 4, 4, 3) float64 (read-only)."""
    return patch_set().patches()


def patch_scales() -> np.ndarray:
    """Each patch's ``bezier.patch_scale`` (32,) float64 (read-only): the length its relative
    tolerances (a vanishing p_u x p_v) are measured against."""
    return patch_set().patch_scales()


def patch_ids(parts=PARTS) -> np.ndarray:
    """Indices (0..31, the data's order) of the patches belonging to ``parts``."""
    parts = set(parts)
    unknown = parts - set(PARTS)
    if unknown:
        raise ValueError(f"unknown teapot part(s): {', '.join(sorted(unknown))}")
    return np.array([k for k, part in enumerate(PATCH_PART) if part in parts], dtype=np.int64)


@functools.lru_cache(maxsize=1)
def patch_set() -> PatchSet:
    """The teapot as a ``PatchSet`` (model 'TEAPOT', its six parts): what the functions below
    and every consumer of a patch set evaluate."""
    parts = {p: tuple(k for k, q in enumerate(PATCH_PART) if q == p) for p in PARTS}
    return PatchSet("TEAPOT", _oriented(), parts=parts)


def patch_set_or_teapot(given: PatchSet | None = None) -> PatchSet:
    """``given``, or the teapot's (``patch_set()``) for None: every function that takes an
    optional patch set reads it through this."""
    return patch_set() if given is None else given


def collapsed_edges() -> tuple[tuple[str, ...], ...]:
    """Per oriented patch, its collapsed edges ('u0', 'u1', 'v0', 'v1'); most have none."""
    return patch_set().collapsed_edges()


_POLE_AXIS = POLE_AXIS


def pole_axis(patch: int) -> tuple[float, float, float]:
    """The collapsed-edge axis of a patch (NO_POLE where it has none), for the pole fade."""
    return patch_set().pole_axis(patch)


def size() -> float:
    """Diameter of the teapot's bounding box in data units (the 'teapot size' of tolerances)."""
    return patch_set().size()


def evaluate_grid(resolution: int, ids=None, second: bool = False,
                  rows: slice = slice(None)) -> dict[str, np.ndarray]:
    """``PatchSet.evaluate_grid`` on the teapot."""
    return patch_set().evaluate_grid(resolution, ids, second, rows)


def evaluate_points(patch: np.ndarray, u, v) -> dict[str, np.ndarray]:
    """Everything at scattered (patch index, u, v) points: derivatives and the unit normal."""
    return patch_set().evaluate_points(patch, u, v)


def shared_edges() -> tuple[tuple[int, str, int, str, bool], ...]:
    """Patch edges that two patches share: (k1, edge1, k2, edge2, reversed), where ``reversed``
    says the second runs the other way.  Collapsed edges are left out."""
    return patch_set().shared_edges()


def evaluate_cell_grids(patch, origin, scale, nu: int, nv: int) -> dict[str, np.ndarray]:
    """``PatchSet.evaluate_cell_grids`` on the teapot."""
    return patch_set().evaluate_cell_grids(patch, origin, scale, nu, nv)


def evaluate_patch_points(patch, u, v, runs=None) -> dict[str, np.ndarray]:
    """``PatchSet.evaluate_patch_points`` on the teapot."""
    return patch_set().evaluate_patch_points(patch, u, v, runs)
