"""The bake atlas: one tile per patch, disjoint, and its inverse."""

import numpy as np

from analytic_bump.core import atlas


def test_every_patch_has_its_own_tile_and_the_inverse_finds_it():
    rng = np.random.default_rng(3)
    patch = rng.integers(0, 32, 5000)
    uv = rng.uniform(0.0, 1.0, (5000, 2))
    xy = atlas.atlas_uv(patch, uv)
    # patch k's square, written out: column k % 8, row k // 8, inset by MARGIN of the tile
    col, row = patch % 8, patch // 8
    lo_x, lo_y = (col + atlas.MARGIN) / 8, (row + atlas.MARGIN) / 4
    side_x, side_y = (1 - 2 * atlas.MARGIN) / 8, (1 - 2 * atlas.MARGIN) / 4
    np.testing.assert_allclose(xy[:, 0], lo_x + side_x * uv[:, 0], atol=1e-15)
    np.testing.assert_allclose(xy[:, 1], lo_y + side_y * uv[:, 1], atol=1e-15)
    back_patch, back_uv = atlas.patch_uv(xy)
    assert (back_patch == patch).all()
    np.testing.assert_allclose(back_uv, uv, atol=1e-12)
    # the squares keep a gap of 2 MARGIN of a tile between them, and stay inside the image
    assert (xy > 0).all() and (xy < 1).all()
    gaps = np.floor(xy[:, 0] * 8) == col
    assert gaps.all()


def test_the_image_has_square_tiles():
    w, h = atlas.image_size(1024)
    assert (w, h) == (1024, 512) and w / atlas.COLUMNS == h / atlas.ROWS
