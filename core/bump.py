"""Shading normals of bump mapping and of true displacement, in float64 (the references).

Notation (BRIEF.md): p_u, p_v the patch derivatives, n the unit normal, m = p_u x p_v,
h = d(f(q(u, v))) the height and (g1, g2) = (h_u, h_v) its gradient in patch parameters.

* First-order bump normal (the seed's formula, the term h Dn dropped):
      n_b ~ (p_u + g1 n) x (p_v + g2 n) = |m| n + g1 (n x p_v) + g2 (p_u x n)
  written with |m| n in place of p_u x p_v so that g = 0 gives exactly n, also at a collapsed
  edge where m = 0 and n is only a limit.  There the expression can vanish or tip over, so the
  normal component a (|m| in the formula) is guarded:
      a = max(|m|, GUARD (|p_u|^2 + |p_v|^2), |t| cot(MAX_TILT)),  t = g1 (n x p_v) + g2 (p_u x n)
  The first floor keeps the length away from 0; the second caps the tilt of n_b away from n at
  MAX_TILT_DEG, so n_b . n >= cos(MAX_TILT) > 0 -- never flipped into the surface, in float32
  too.  Neither acts where the first-order normal means anything (tilts of 85 degrees and more
  only occur at collapsed edges or at amplitudes far outside bump mapping's range).
* Exact normal of p^ = p + h n:  p^_u = p_u + h_u n + h n_u  (likewise v), n^ = p^_u x p^_v
  normalised, with n_u = (m_u - n (n . m_u)) / |m| and m_u = p_uu x p_v + p_u x p_uv.
  With the tangents of the parallel surface p + h n, P_u = p_u + h n_u and P_v = p_v + h n_v
  (both tangent to p, since n_u, n_v are), the cross product splits like the first-order one:
      p^_u x p^_v = a n + g1 (n x P_v) + g2 (P_u x n),   a = n . (P_u x P_v)
  so ``exact_normal`` is ``first_order_normal`` with P_u, P_v for p_u, p_v and the signed a for
  |m| -- the same guards: h = 0 and g = 0 give exactly n (poles included), and the tilt is
  capped at MAX_TILT_DEG where the exact surface folds (a <= 0) or turns grazing.
"""

from __future__ import annotations

import numpy as np

# Relative floor of the normal component, as a fraction of the squared tangent lengths: far
# below any real |m| (|m| ~ |p_u||p_v|), it only matters where |m| -> 0 (collapsed edges).
GUARD = 1e-6
# Largest tilt of the bump normal away from n (degrees), and the cotangent the guard uses.
MAX_TILT_DEG = 85.0
COT_MAX_TILT = float(np.cos(np.radians(MAX_TILT_DEG)) / np.sin(np.radians(MAX_TILT_DEG)))


def _unit(x: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(x, axis=-1, keepdims=True)
    return x / np.where(length > 0, length, 1.0)


def dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def first_order_normal(dp_du, dp_dv, normal, g1, g2, distance: float = 1.0, strength: float = 1.0,
                       invert: bool = False) -> np.ndarray:
    """The bump normal in the space of dp_du, dp_dv, normal (object space).

    distance, strength and invert follow Blender's Bump node: the gradient is scaled by
    distance (negated by invert), and the result is mixed with n by strength, then normalised.
    """
    scale = -distance if invert else distance
    a = np.linalg.norm(np.cross(dp_du, dp_dv), axis=-1)
    return _guarded(dp_du, dp_dv, normal, a, scale * np.asarray(g1, dtype=np.float64),
                    scale * np.asarray(g2, dtype=np.float64), strength)


def exact_normal(dp_du, dp_dv, normal, dn_du, dn_dv, h, g1, g2, distance: float = 1.0,
                 strength: float = 1.0, invert: bool = False) -> np.ndarray:
    """The exact unit normal of p + h n (no term dropped), guarded like the first-order one.

    Distance scales h as well as its gradient (and Invert negates both): the surface shaded is
    p + scale h n.  Strength mixes with n, as for the first-order normal.
    """
    scale = -distance if invert else distance
    h = scale * np.asarray(h, dtype=np.float64)[..., None]
    pu = dp_du + h * dn_du
    pv = dp_dv + h * dn_dv
    a = dot(normal, np.cross(pu, pv))
    return _guarded(pu, pv, normal, a, scale * np.asarray(g1, dtype=np.float64),
                    scale * np.asarray(g2, dtype=np.float64), strength)


def _guarded(pu, pv, normal, a, g1, g2, strength):
    """normalize(a n + g1 (n x p_v) + g2 (p_u x n)) with a floored (module docstring), mixed
    with n by strength."""
    floor = GUARD * (dot(pu, pu) + dot(pv, pv))
    # n x (g1 p_v - g2 p_u) = g1 (n x p_v) + g2 (p_u x n): one cross product
    tangential = np.cross(normal, g1[..., None] * pv - g2[..., None] * pu)
    tilt_floor = COT_MAX_TILT * np.linalg.norm(tangential, axis=-1)
    a = np.maximum(np.maximum(a, floor), tilt_floor)
    bumped = _unit(a[..., None] * normal + tangential)
    if strength != 1.0:
        s = min(max(float(strength), 0.0), 1.0)
        bumped = _unit(s * bumped + (1.0 - s) * normal)
    return bumped


def normal_derivatives(d: dict) -> tuple[np.ndarray, np.ndarray]:
    """n_u, n_v from first and second derivatives of p (the Weingarten map, in coordinates)."""
    m = np.cross(d["dp_du"], d["dp_dv"])
    m_len = np.linalg.norm(m, axis=-1, keepdims=True)
    n = d["normal"]
    m_u = np.cross(d["d2p_du2"], d["dp_dv"]) + np.cross(d["dp_du"], d["d2p_dudv"])
    m_v = np.cross(d["d2p_dudv"], d["dp_dv"]) + np.cross(d["dp_du"], d["d2p_dv2"])
    safe = np.where(m_len > 0, m_len, np.inf)  # n is constant along a collapsed edge's limit
    n_u = (m_u - n * dot(n, m_u)[..., None]) / safe
    n_v = (m_v - n * dot(n, m_v)[..., None]) / safe
    return n_u, n_v


def displaced_normal(d: dict, h, h_u, h_v, n_u=None, n_v=None) -> np.ndarray:
    """Exact unit normal of p + h n (``d`` from teapot.evaluate_points / evaluate_grid with
    second derivatives), including the term h Dn that bump mapping drops.  Oriented like n.
    n_u, n_v default to ``normal_derivatives(d)``, which is 0 at collapsed edges: pass
    ``core.shape``'s limits there."""
    n = d["normal"]
    if n_u is None or n_v is None:
        n_u, n_v = normal_derivatives(d)
    h = np.asarray(h, dtype=np.float64)[..., None]
    pu = d["dp_du"] + np.asarray(h_u)[..., None] * n + h * n_u
    pv = d["dp_dv"] + np.asarray(h_v)[..., None] * n + h * n_v
    m = np.cross(pu, pv)
    # Where p^ is singular (a torn pole), fall back to the base normal rather than divide by 0.
    m_len = np.linalg.norm(m, axis=-1, keepdims=True)
    floor = GUARD * (dot(pu, pu) + dot(pv, pv))[..., None]
    m = np.where(m_len > floor, m, n)
    return _unit(m)


def displaced_position(d: dict, h) -> np.ndarray:
    return d["position"] + np.asarray(h, dtype=np.float64)[..., None] * d["normal"]


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between unit vectors, accurate for small angles (atan2 of |a x b| and a . b)."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), dot(a, b)))


def transform_normal(matrix: np.ndarray, n: np.ndarray) -> np.ndarray:
    """A normal under a 4x4 (or 3x3) object matrix: the inverse transpose, renormalised."""
    M = np.asarray(matrix, dtype=np.float64)[:3, :3]
    return _unit(n @ np.linalg.inv(M))


def curvature_bound(d: dict) -> np.ndarray:
    """Largest principal curvature magnitude |kappa| per point (from the shape operator)."""
    n_u, n_v = normal_derivatives(d)
    pu, pv = d["dp_du"], d["dp_dv"]
    E, F, G = dot(pu, pu), dot(pu, pv), dot(pv, pv)
    L, M_, N = -dot(n_u, pu), -0.5 * (dot(n_u, pv) + dot(n_v, pu)), -dot(n_v, pv)
    det = E * G - F * F
    safe = np.where(det > 0, det, np.inf)
    H = (E * N - 2 * F * M_ + G * L) / (2 * safe)
    K = (L * N - M_ * M_) / safe
    return np.abs(H) + np.sqrt(np.maximum(H * H - K, 0.0))
