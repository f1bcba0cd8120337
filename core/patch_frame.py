"""The patch frame at a point: p_u, p_v (and p_uu, p_uv, p_vv), the unit normal n with its limit
at a collapsed edge, and n_u, n_v -- from a bicubic patch's 16 control points and (u, v).

ONE definition, written over an abstract arithmetic (``frame(ar, ...)``): the numpy backend here
(``NumpyArithmetic``, float64, the reference) and the shader-node backend
(``nodes.patch_frame_group``) run the very same code, so the "AB Patch Frame" group is generated
from it, not transcribed.  An arithmetic offers a few scalar and vector operations (see
``NumpyArithmetic``); Python floats are constants, folded here before a backend sees them, so
the emitted group has no node for a multiplication by 0 or 1.

The Bernstein sums p_(a,b) = sum_i sum_j B_i^(a)(u) B_j^(b)(v) P[i][j] are evaluated per axis,
as ``bezier.evaluate_grid`` does (first along v for each row i, then along u), each by de
Casteljau's algorithm: two levels of linear interpolation (mix) of a cubic's 4 points give the
quadratic's 2 points whose mix is the value and whose difference is the derivative / 3 (the
level-1 points give the second derivative / 6).  One Mix node per interpolation and no basis
polynomials: about half the nodes of the basis-times-points sums (``basis``, kept as the
reference for the tests), the same values up to rounding.

The pole rule is ``bezier.unit_normal``'s, from the derivatives alone: where an edge collapses,
m = p_u x p_v vanishes like e * lim, e the parameter distance to the edge, with
lim = sign(v - v0) p_uv x p_v where p_u vanishes (|p_u| <= |p_v|; v0 = 0 if v < 1/2, else 1)
and lim = sign(u - u0) p_u x p_uv where p_v does.  n = normalize(lim) where |m| < POLE_BAND |lim|
(within about POLE_BAND of the edge, where float32 p_u is mostly rounding), normalize(m)
elsewhere: on the teapot |m| / |lim| >= 0.29 away from its collapsed edges and >= v near them,
so only the band switches.  n_u = (I - n n^T) m_u / |m| with |m| floored at POLE_BAND |lim|, so
n_u, n_v fade to 0 at the edge instead of 0/0.
"""

from __future__ import annotations

import numpy as np

# Parameter distance to a collapsed edge inside which n is the limit normal.  In float32, p_u
# near a v = 0 pole is v p_uv plus rounding ~3e-7 |P| (16 terms of size |P|), so its direction
# is off by ~3e-7 / v rad: 0.02 deg at v = 1e-3; the limit normal is off by O(v) rad (< 0.06 deg)
# inside.  Both are far below the bump's targets and touch 0.1 % of a pole patch.
POLE_BAND = 1e-3

# Output names (object space), as the AB Patch Frame group's sockets.
TANGENT_U, TANGENT_V, NORMAL, NORMAL_U, NORMAL_V = "Tangent U", "Tangent V", "Normal", "Normal U", "Normal V"
FIRST_ORDER_OUTPUTS = (TANGENT_U, TANGENT_V, NORMAL)
EXACT_OUTPUTS = FIRST_ORDER_OUTPUTS + (NORMAL_U, NORMAL_V)

# Derivatives by (u order, v order), named as core.bezier.evaluate names them.
DERIVATIVES = {"dp_du": (1, 0), "dp_dv": (0, 1), "d2p_dudv": (1, 1), "d2p_du2": (2, 0), "d2p_dv2": (0, 2)}
FIRST_ORDER_DERIVATIVES = ("dp_du", "dp_dv", "d2p_dudv")  # p_uv: for the pole limit


def _is_const(x) -> bool:
    return isinstance(x, float)


# -- folding helpers: constants (Python floats) never reach a backend as an operation ----------

def _mul(ar, a, b):
    if _is_const(a) and _is_const(b):
        return a * b
    if (_is_const(a) and a == 0.0) or (_is_const(b) and b == 0.0):
        return 0.0
    if _is_const(a) and a == 1.0:
        return b
    if _is_const(b) and b == 1.0:
        return a
    return ar.mul(a, b)


# de Casteljau's derivatives come scaled: cubic' = 3 (b1 - b0), cubic'' = 6 (a2 - 2 a1 + a0).
_CASTELJAU_SCALE = (1.0, 3.0, 6.0)


def casteljau(ar, points, t, orders) -> dict:
    """{k: the k-th derivative / _CASTELJAU_SCALE[k]} of the cubic Bezier curve with these 4
    control points at t, for k in ``orders`` (a subset of 0, 1, 2); only what is asked is built."""
    a = [ar.vmix(points[k], points[k + 1], t) for k in range(3)]
    out = {}
    if 0 in orders or 1 in orders:
        b0, b1 = ar.vmix(a[0], a[1], t), ar.vmix(a[1], a[2], t)
        if 0 in orders:
            out[0] = ar.vmix(b0, b1, t)
        if 1 in orders:
            out[1] = ar.vsub(b1, b0)
    if 2 in orders:
        out[2] = ar.vsub(ar.vsub(a[2], a[1]), ar.vsub(a[1], a[0]))
    return out


def derivatives(ar, P, u, v, names=tuple(DERIVATIVES)) -> dict:
    """The partial derivatives ``names`` (keys of DERIVATIVES) at (u, v); P[i][j] are the 16
    control points (vectors of the arithmetic), i along u, j along v."""
    orders = [DERIVATIVES[name] for name in names]
    v_orders = {b for _, b in orders}
    rows = [casteljau(ar, P[i], v, v_orders) for i in range(4)]  # rows[i][b]: d^b/dv^b, scaled
    out = {}
    for b in sorted(v_orders):
        wanted = {a for a, bb in orders if bb == b}
        along_u = casteljau(ar, [rows[i][b] for i in range(4)], u, wanted)
        for name, (a, bb) in zip(names, orders):
            if bb == b:
                out[name] = _scaled(ar, along_u[a], _CASTELJAU_SCALE[a] * _CASTELJAU_SCALE[b])
    return out


def _scaled(ar, vec, factor: float):
    return vec if factor == 1.0 else ar.vscale(vec, factor)


def _side(ar, t):
    """+1 for t < 1/2 (the collapsed edge is t = 0), -1 otherwise: sign(t - t0)."""
    return ar.madd(ar.less_than(t, 0.5), 2.0, -1.0)


def frame(ar, P, u, v, exact: bool) -> dict:
    """The frame at (u, v) for the bump: {TANGENT_U, TANGENT_V, NORMAL} and, if ``exact``,
    {NORMAL_U, NORMAL_V}; also the derivatives by their ``bezier`` names."""
    names = tuple(DERIVATIVES) if exact else FIRST_ORDER_DERIVATIVES
    d = derivatives(ar, P, u, v, names)
    pu, pv, puv = d["dp_du"], d["dp_dv"], d["d2p_dudv"]
    m = ar.cross(pu, pv)
    p_u_vanishes = ar.less_than(ar.dot(pu, pu), ar.dot(pv, pv))  # bezier.unit_normal's |p_u| <= |p_v|
    w_v = ar.mul(p_u_vanishes, _side(ar, v))
    w_u = ar.mul(ar.sub(1.0, p_u_vanishes), _side(ar, u))
    lim = ar.vmadd(ar.cross(pu, puv), w_u, ar.vscale(ar.cross(puv, pv), w_v))
    m_len = ar.length(m)
    band = _mul(ar, ar.length(lim), POLE_BAND)
    at_pole = ar.less_than(m_len, band)
    n = ar.normalize(ar.vmadd(ar.vsub(lim, m), at_pole, m))
    out = dict(d)
    out.update({TANGENT_U: pu, TANGENT_V: pv, NORMAL: n})
    if exact:
        inv = ar.div(1.0, ar.maximum(m_len, band))
        m_u = ar.vadd(ar.cross(d["d2p_du2"], pv), ar.cross(pu, puv))
        m_v = ar.vadd(ar.cross(puv, pv), ar.cross(pu, d["d2p_dv2"]))
        for name, mx in ((NORMAL_U, m_u), (NORMAL_V, m_v)):
            tangential = ar.vsub(mx, ar.vscale(n, ar.dot(n, mx)))
            out[name] = ar.vscale(tangential, inv)
    return out


class NumpyArithmetic:
    """float64 numpy backend: scalars are arrays (...), vectors arrays (..., 3).  Edge cases are
    Blender's: x / 0 = 0, normalize(0) = 0."""

    @staticmethod
    def _s(x):
        return np.asarray(x, dtype=np.float64)

    def mul(self, a, b):
        return self._s(a) * b

    def sub(self, a, b):
        return self._s(a) - b

    def madd(self, a, b, c):
        return self._s(a) * b + c

    def div(self, a, b):
        b = self._s(b)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(b != 0.0, self._s(a) / np.where(b != 0.0, b, 1.0), 0.0)

    def maximum(self, a, b):
        return np.maximum(a, b)

    def less_than(self, a, b):
        return (self._s(a) < b).astype(np.float64)

    def vadd(self, a, b):
        return a + b

    def vsub(self, a, b):
        return a - b

    def vscale(self, a, s):
        return a * self._s(s)[..., None]

    def vmadd(self, a, s, c):
        return a * self._s(s)[..., None] + c

    def vmix(self, a, b, t):
        return a + self._s(t)[..., None] * (b - a)

    def cross(self, a, b):
        return np.cross(a, b)

    def dot(self, a, b):
        return np.einsum("...i,...i->...", a, b)

    def length(self, a):
        return np.linalg.norm(a, axis=-1)

    def normalize(self, a):
        length = np.linalg.norm(a, axis=-1, keepdims=True)
        return a / np.where(length > 0.0, length, np.inf)


class TraceArithmetic:
    """Records the operations ``frame`` performs, as text: the structural key of the generated
    group (its content hash), independent of any backend."""

    def __init__(self):
        self.lines: list[str] = []

    def value(self, name: str) -> str:
        return name

    def _op(self, op, *args):
        self.lines.append(f"{op} " + " ".join(a if isinstance(a, str) else repr(a) for a in args))
        return f"%{len(self.lines) - 1}"

    def __getattr__(self, op):
        if op.startswith("_"):
            raise AttributeError(op)
        return lambda *args: self._op(op, *args)


def structural_key(exact: bool) -> str:
    """Text of the operations of ``frame`` (exact or first order), for content hashes."""
    ar = TraceArithmetic()
    P = [[f"P{i}{j}" for j in range(4)] for i in range(4)]
    out = frame(ar, P, "u", "v", exact)
    names = EXACT_OUTPUTS if exact else FIRST_ORDER_OUTPUTS
    ar.lines.append("out " + " ".join(out[name] for name in names))
    ar.lines.append(f"band {POLE_BAND!r}")
    return "\n".join(ar.lines)


def evaluate(control_points, u, v, exact: bool = True) -> dict[str, np.ndarray]:
    """The frame in float64 at scattered points.  control_points: (..., 4, 4, 3) (per point, or
    one patch (4, 4, 3)); u, v: (...)."""
    cp = np.asarray(control_points, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    shape = np.broadcast_shapes(u.shape, v.shape, cp.shape[:-3])
    cp = np.broadcast_to(cp, shape + (4, 4, 3))
    P = [[cp[..., i, j, :] for j in range(4)] for i in range(4)]
    return frame(NumpyArithmetic(), P, np.broadcast_to(u, shape), np.broadcast_to(v, shape), exact)


# Control points as mesh face attributes, packed four floats to an attribute: EEVEE reads at most
# 15 attributes per material (Blender's GPU_ATTR_MAX), so 16 three-float ones would not fit.  The
# patch's 48 floats in the order P[i][j][c] (i along u, j along v, c = x, y, z) are cut into 12
# runs of four: float 12 i + 3 j + c is component (12 i + 3 j + c) % 4 of attribute
# CONTROL_POINT_NAMES[(12 i + 3 j + c) // 4] (``packed_slot``; components 0-2 are a colour's
# RGB, 3 its alpha).
CONTROL_POINT_COMPONENTS = 4
CONTROL_POINT_NAMES = tuple(f"patch_net_{k:02d}" for k in range(48 // CONTROL_POINT_COMPONENTS))
# The names of files saved before the packing: LEGACY_CONTROL_POINT_NAMES[4 i + j] held P[i][j].
LEGACY_CONTROL_POINT_NAMES = tuple(f"patch_cp_{i}{j}" for i in range(4) for j in range(4))


def packed_slot(i: int, j: int, c: int) -> tuple[int, int]:
    """(attribute index into CONTROL_POINT_NAMES, component 0-3) holding coordinate c of P[i][j]."""
    return divmod(12 * i + 3 * j + c, CONTROL_POINT_COMPONENTS)


def pack_control_points(control_points) -> np.ndarray:
    """(..., 4, 4, 3) control nets -> (..., 12, 4): row k the components of attribute k."""
    cp = np.asarray(control_points)
    return np.ascontiguousarray(cp.reshape(cp.shape[:-3] + (len(CONTROL_POINT_NAMES), CONTROL_POINT_COMPONENTS)))


__all__ = ["POLE_BAND", "CONTROL_POINT_NAMES", "CONTROL_POINT_COMPONENTS", "LEGACY_CONTROL_POINT_NAMES",
           "packed_slot", "pack_control_points", "FIRST_ORDER_OUTPUTS", "EXACT_OUTPUTS", "frame", "evaluate",
           "derivatives", "casteljau", "structural_key", "NumpyArithmetic", "TraceArithmetic"]
