# SPDX-License-Identifier: GPL-3.0-or-later
"""The pattern matrix L as an artist sets it: Scale (u, v), Rotation and Shear.

    L = R(rotation) · [[1, shear], [0, 1]] · diag(scale_u, scale_v)
      = [[su·cos r,  sv·(shear·cos r − sin r)],
         [su·sin r,  sv·(shear·sin r + cos r)]]           (row-major: m0 m1 / m2 m3)

Scale u and v are the periods of B laid along a patch's u and v (larger: a finer pattern),
Rotation turns the pattern in the (u, v) plane, Shear slants its v direction along u.
``decompose`` is the inverse (a QR factorisation with R a rotation): a mirrored L (det < 0)
gets a negative Scale v; a column of zeros gives scale 0 with rotation or shear 0.

``MATRIX_EXPRESSIONS`` are the same four entries in Blender's simple driver-expression
language (su, sv, r, k as the variable names), so that animated Scale/Rotation/Shear reach
the node inputs through drivers without Python.  They are the formula above written out.
"""

from __future__ import annotations

import math

# entries of L in the driver language (variables su, sv, r = rotation in radians, k = shear)
MATRIX_EXPRESSIONS = (
    "su * cos(r)",
    "sv * (k * cos(r) - sin(r))",
    "su * sin(r)",
    "sv * (k * sin(r) + cos(r))",
)
MATRIX_VARIABLES = ("su", "sv", "r", "k")

_TINY = 1e-300  # below this a scale counts as zero (no direction to read a rotation from)


def compose(scale_u: float, scale_v: float, rotation: float, shear: float) -> tuple:
    """L (row-major 4-tuple) from Scale (u, v), Rotation (radians) and Shear."""
    c, s = math.cos(rotation), math.sin(rotation)
    return (scale_u * c, scale_v * (shear * c - s), scale_u * s, scale_v * (shear * s + c))


def decompose(matrix) -> tuple:
    """(scale_u, scale_v, rotation, shear) with ``compose(*decompose(L)) == L`` (to rounding)
    for every L whose first column is not zero; rotation in (−π, π], scale_u ≥ 0."""
    m0, m1, m2, m3 = (float(v) for v in matrix)
    scale_u = math.hypot(m0, m2)
    rotation = math.atan2(m2, m0) if scale_u > _TINY else 0.0
    c, s = math.cos(rotation), math.sin(rotation)
    # Rᵀ L = [[su, sv·k], [0, sv]]
    upper = c * m1 + s * m3
    scale_v = -s * m1 + c * m3
    shear = upper / scale_v if abs(scale_v) > _TINY else 0.0
    return scale_u, scale_v, rotation, shear


__all__ = ["MATRIX_EXPRESSIONS", "MATRIX_VARIABLES", "compose", "decompose"]
