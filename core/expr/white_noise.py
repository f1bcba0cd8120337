"""Blender's White Noise hash (3D, "Value" output) in numpy: the reference for the ``hash3``
graph op, which the node emitters map onto the White Noise Texture node.

Blender (Cycles ``util/hash.h``, the BLI noise code Geometry Nodes and EEVEE share) hashes the
*bit patterns* of the three float32 coordinates with Bob Jenkins' lookup3 ``final`` mix,
seeded with 0xdeadbeef + (3 << 2) + 13 (lookup3's initialisation for three 32-bit words), and
maps the 32-bit result c to [0, 1] as float32(c) / float32(0xFFFFFFFF) (the divisor rounds to
2^32, so this is an exact power-of-two scaling of the rounded integer).  This is our own
implementation with unsigned 32-bit numpy arithmetic, checked against Blender by baking and by
Geometry Nodes (tests/blender/test_height_groups.py).

The inputs are meant to be small integer-valued floats (lattice coordinates), for which float32
is exact and every backend sees the same bits.  -0.0 and +0.0 hash differently (their bits
differ), as in Blender.
"""

from __future__ import annotations

import numpy as np

_SEED = np.uint32((0xDEADBEEF + (3 << 2) + 13) & 0xFFFFFFFF)  # lookup3's init for 3 words


def _rot(x, k: int):
    return (x << np.uint32(k)) | (x >> np.uint32(32 - k))


# lookup3's ``final`` macro: seven rounds ``x ^= y; x -= rot(y, k)``, as (x, y, k) with
# 0, 1, 2 = a, b, c (lookup3.c, Bob Jenkins, 2006).
_FINAL_ROUNDS = ((2, 1, 14), (0, 2, 11), (1, 0, 25), (2, 1, 16), (0, 2, 4), (1, 0, 14), (2, 1, 24))


def hash_uint3(kx, ky, kz):
    """lookup3 ``final`` of (kx, ky, kz) added to the seed: uint32 arrays in, uint32 out."""
    with np.errstate(over="ignore"):
        words = np.broadcast_arrays(*(_SEED + np.asarray(k, np.uint32) for k in (kx, ky, kz)))
        abc = [w.copy() for w in words]
        for x, y, k in _FINAL_ROUNDS:
            abc[x] ^= abc[y]
            abc[x] -= _rot(abc[y], k)
    return abc[2]


def _bits(x):
    return np.ascontiguousarray(np.asarray(x, np.float64).astype(np.float32)).view(np.uint32)


def white_noise3(x, y, z) -> np.ndarray:
    """The White Noise Texture's 3D Value at (x, y, z), as float64 (exactly the float32 value
    Blender computes).  Coordinates are rounded to float32 first, as the node's input is."""
    x, y, z = np.broadcast_arrays(*(np.asarray(v, np.float64) for v in (x, y, z)))
    c = hash_uint3(_bits(x), _bits(y), _bits(z))
    # float(c) rounds to float32 (round to nearest even); / 2^32 is exact
    value = c.astype(np.float32) / np.float32(4294967295.0)
    return value.astype(np.float64).reshape(x.shape)


__all__ = ["hash_uint3", "white_noise3"]
