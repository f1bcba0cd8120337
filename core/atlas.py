"""The bake atlas: every patch of the teapot in its own tile of one image (no bpy).

The teapot's UV map is each patch's own (u, v) in [0, 1]², so all 32 patches overlap there: a
texture baked on it would hold the last patch drawn.  The atlas places patch k in column
k % COLUMNS, row k // COLUMNS of a COLUMNS x ROWS grid, each tile inset by MARGIN of its side
so that a bake's margin (bleed) never reaches the next tile.  Per patch it is an affine map of
(u, v) with positive scale, so its tangents point along p_u and p_v, as the UV map's do.
"""

from __future__ import annotations

import numpy as np

COLUMNS, ROWS = 8, 4  # 32 tiles, square on an image twice as wide as it is tall
MARGIN = 0.03  # of a tile's side: at 1024 x 512 (128-texel tiles) a gap of 7.7 texels between tiles


def image_size(width: int) -> tuple[int, int]:
    """(width, height) of an atlas ``width`` texels wide: square tiles."""
    return int(width), int(width) * ROWS // COLUMNS


def atlas_uv(patch, uv, margin: float = MARGIN) -> np.ndarray:
    """Atlas coordinates of the points (patch k, (u, v)), each tile inset by ``margin``."""
    patch = np.asarray(patch)
    uv = np.asarray(uv, dtype=np.float64)
    col, row = patch % COLUMNS, patch // COLUMNS
    s = 1.0 - 2.0 * margin
    return np.stack([(col + margin + s * uv[..., 0]) / COLUMNS, (row + margin + s * uv[..., 1]) / ROWS], axis=-1)


def patch_uv(atlas, margin: float = MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of ``atlas_uv``: (patch, (u, v)) at atlas coordinates (outside a tile's inset
    square u or v falls outside [0, 1])."""
    atlas = np.asarray(atlas, dtype=np.float64)
    x, y = atlas[..., 0] * COLUMNS, atlas[..., 1] * ROWS
    col = np.clip(np.floor(x), 0, COLUMNS - 1).astype(int)
    row = np.clip(np.floor(y), 0, ROWS - 1).astype(int)
    s = 1.0 - 2.0 * margin
    return row * COLUMNS + col, np.stack([(x - col - margin) / s, (y - row - margin) / s], axis=-1)
