"""Independent float64 references for patch tests (core and Blender): the data files read with
a parser of the tests' own, and bicubic Bezier sums written out term by term (never the
product's evaluation)."""

from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / "core" / "data"
FILES = {"TEAPOT": DATA / "newell_teapot.txt", "TEACUP": DATA / "newell_teacup.txt",
         "TEASPOON": DATA / "newell_teaspoon.txt"}


def file_nets(model):
    """The control nets (K, 4, 4, 3) of a data file, in the file's order and orientation."""
    rows = [ln for ln in FILES[model].read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    count = int(rows[0])
    index = [[int(x) - 1 for x in r.split(",")] for r in rows[1:1 + count]]
    points = [[float(x) for x in r.split(",")] for r in rows[2 + count:]]
    assert len(points) == int(rows[1 + count])
    return np.array([[points[i] for i in idx] for idx in index]).reshape(count, 4, 4, 3)


def bernstein(t):
    """The cubic Bernstein polynomials and their first and second derivatives at t (n,), written
    out: three (n, 4) arrays."""
    t = np.asarray(t, dtype=np.float64)
    s = 1.0 - t
    b = np.stack([s ** 3, 3 * t * s ** 2, 3 * t ** 2 * s, t ** 3], axis=-1)
    db = np.stack([-3 * s ** 2, 3 * s ** 2 - 6 * t * s, 6 * t * s - 3 * t ** 2, 3 * t ** 2], axis=-1)
    ddb = np.stack([6 * s, 18 * t - 12, 6 - 18 * t, 6 * t], axis=-1)
    return b, db, ddb


def reference(net, u, v):
    """{'position', 'dp_du', 'dp_dv', 'd2p_du2', 'd2p_dudv', 'd2p_dv2'} of one net (4, 4, 3) at
    points (u, v) (n,), by the double sums over i, j."""
    bu = bernstein(np.atleast_1d(u))
    bv = bernstein(np.atleast_1d(v))
    orders = {"position": (0, 0), "dp_du": (1, 0), "dp_dv": (0, 1), "d2p_du2": (2, 0), "d2p_dudv": (1, 1),
              "d2p_dv2": (0, 2)}
    out = {}
    for name, (a, b) in orders.items():
        acc = np.zeros((len(bu[0]), 3))
        for i in range(4):
            for j in range(4):
                acc += (bu[a][:, i] * bv[b][:, j])[:, None] * net[i, j]
        out[name] = acc
    return out


def normal_and_derivatives(d):
    """n = m / |m| (m = p_u x p_v) and its derivatives n_u, n_v from ``reference``'s values, by
    the quotient rule (valid where m does not vanish)."""
    m = np.cross(d["dp_du"], d["dp_dv"])
    length = np.linalg.norm(m, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):  # NaN where m vanishes: the caller leaves those out
        return _quotient(d, m, length)


def _quotient(d, m, length):
    n = m / length
    m_u = np.cross(d["d2p_du2"], d["dp_dv"]) + np.cross(d["dp_du"], d["d2p_dudv"])
    m_v = np.cross(d["d2p_dudv"], d["dp_dv"]) + np.cross(d["dp_du"], d["d2p_dv2"])
    n_u = (m_u - n * np.sum(n * m_u, axis=1, keepdims=True)) / length
    n_v = (m_v - n * np.sum(n * m_v, axis=1, keepdims=True)) / length
    return n, n_u, n_v, length[:, 0]
