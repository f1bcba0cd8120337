"""core.mesh_topology: grids of quads, triangles along collapsed edges, edges built without a
search, and counts that match -- pure numpy, no bpy."""

import numpy as np
import pytest

from analytic_bump.core import mesh_topology as mt
from analytic_bump.core import teapot

EDGES = (None, "u0", "u1", "v0", "v1")


def face_corners(topo):
    """Per face, its corner index range."""
    sizes = np.diff(np.append(topo.loop_starts, len(topo.corner_verts)))
    return [(int(s), int(s + n)) for s, n in zip(topo.loop_starts, sizes)]


def next_corner(topo):
    """Index of the next corner around each face."""
    nxt = np.arange(1, len(topo.corner_verts) + 1)
    for s, e in face_corners(topo):
        nxt[e - 1] = s
    return nxt


def grid_uv(n):
    t = np.linspace(0.0, 1.0, n + 1)
    uu, vv = np.meshgrid(t, t)
    return np.stack([uu.ravel(), vv.ravel()], axis=-1)


@pytest.mark.parametrize("n", [1, 2, 3, 7])
@pytest.mark.parametrize("edge", EDGES)
def test_template_counts_match_formula(n, edge):
    t = mt.patch_template(n, edge)
    nv, ne, nc, nf = mt.patch_counts(n, edge)
    assert t.vertex_count == nv == (n + 1) ** 2
    assert (len(t.edge_verts), len(t.corner_verts), len(t.loop_starts)) == (ne, nc, nf)
    c = 0 if edge is None else 1
    assert (ne, nc, nf) == (2 * n * (n + 1) - c, 4 * n * n - c * n, n * n)
    assert sorted(set(t.face_sizes.tolist())) == ([4] if edge is None else ([3] if n == 1 else [3, 4]))
    assert int((t.face_sizes == 3).sum()) == c * n


@pytest.mark.parametrize("n", [1, 2, 5])
@pytest.mark.parametrize("edge", EDGES)
def test_corner_edges_join_consecutive_corners_and_edges_are_unique(n, edge):
    t = mt.patch_template(n, edge)
    nxt = next_corner(t)
    along = np.sort(np.stack([t.corner_verts, t.corner_verts[nxt]], axis=1), axis=1)
    assert np.array_equal(along, np.sort(t.edge_verts[t.corner_edges], axis=1))
    keys = np.sort(t.edge_verts, axis=1)
    assert len(np.unique(keys, axis=0)) == len(keys)  # no duplicate edges
    assert np.all(keys[:, 0] != keys[:, 1])  # no degenerate edges
    assert np.array_equal(np.unique(t.corner_edges), np.arange(len(t.edge_verts)))  # none unused
    # Manifold with boundary: every edge in one or two faces.
    uses = np.bincount(t.corner_edges, minlength=len(t.edge_verts))
    assert uses.min() >= 1 and uses.max() <= 2


@pytest.mark.parametrize("edge", EDGES)
def test_faces_wind_counter_clockwise_in_uv(edge):
    """Positive signed area in (u, v) for every face -- normals along p_u x p_v."""
    n = 4
    t = mt.patch_template(n, edge)
    uv = grid_uv(n)
    for s, e in face_corners(t):
        p = uv[t.corner_verts[s:e]]
        area = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
        assert area > 0


@pytest.mark.parametrize("edge,loose", [(None, None), ("v0", (4, 0)), ("v1", (0, 4)), ("u0", (0, 0)), ("u1", (4, 4))])
def test_one_loose_vertex_per_collapsed_edge(edge, loose):
    n = 4
    t = mt.patch_template(n, edge)
    unused = sorted(set(range((n + 1) ** 2)) - set(t.corner_verts.tolist()))
    assert unused == ([] if loose is None else [loose[1] * (n + 1) + loose[0]])


@pytest.mark.parametrize("edge", ["u0", "u1", "v0", "v1"])
def test_triangles_have_exactly_one_corner_on_collapsed_edge_and_quads_two_at_most(edge):
    """With the collapsed edge's vertices merged in space, no face has two coincident corners."""
    n = 5
    t = mt.patch_template(n, edge)
    uv = grid_uv(n)
    axis, value = {"u0": (0, 0.0), "u1": (0, 1.0), "v0": (1, 0.0), "v1": (1, 1.0)}[edge]
    on_edge = uv[:, axis] == value
    for s, e in face_corners(t):
        k = int(on_edge[t.corner_verts[s:e]].sum())
        assert k == (1 if e - s == 3 else 0)


def test_build_tiles_templates_with_offsets():
    n = 3
    collapsed = (None, "v0", None, "u1")
    topo = mt.build(n, collapsed)
    nv = (n + 1) ** 2
    assert (topo.vertex_count, topo.edge_count, topo.corner_count, topo.face_count) == mt.counts(n, collapsed)
    for k, edge in enumerate(collapsed):
        t = mt.patch_template(n, edge)
        faces = np.flatnonzero(topo.face_patch == k)
        c0, c1 = topo.patch_corner_starts[k], topo.patch_corner_starts[k + 1]
        assert np.array_equal(topo.corner_verts[c0:c1], t.corner_verts + k * nv)
        assert np.array_equal(topo.loop_starts[faces], t.loop_starts + c0)
        e = topo.corner_edges[c0:c1]
        assert np.array_equal(topo.edge_verts[e], t.edge_verts[t.corner_edges] + k * nv)
    for a in (topo.corner_verts, topo.corner_edges, topo.edge_verts, topo.loop_starts, topo.face_patch):
        assert a.dtype == np.int32 and a.flags.c_contiguous
    assert topo.loop_starts[0] == 0 and np.all(np.diff(topo.loop_starts) > 0)
    assert topo.patch_corner_starts[-1] == topo.corner_count


def test_corner_values_equal_gather():
    n = 4
    topo = mt.build(n, (None, "v0", "u0"))
    uv = grid_uv(n).astype(np.float32)
    assert np.array_equal(topo.corner_values(uv), uv[topo.corner_verts % (n + 1) ** 2])


def test_teapot_counts():
    """All 32 patches: 8 collapsed rows (lid top 20-23 and bottom 28-31, 'v0')."""
    collapsed = tuple(mt.single_edge(e) for e in teapot.collapsed_edges())
    assert collapsed.count("v0") == 8 and collapsed.count(None) == 24
    for n in (1, 16, 64):
        nv, ne, nc, nf = mt.counts(n, collapsed)
        assert nv == 32 * (n + 1) ** 2
        assert nf == 32 * n * n
        assert nc == 4 * nf - 8 * n
        assert ne == 32 * 2 * n * (n + 1) - 8


def test_bad_input():
    with pytest.raises(ValueError):
        mt.patch_template(0)
    with pytest.raises(ValueError):
        mt.patch_template(4, "w0")
    with pytest.raises(ValueError):
        mt.single_edge(("u0", "v0"))
    with pytest.raises(ValueError):
        mt.build(4, ())
    assert mt.single_edge(()) is None and mt.single_edge(("v1",)) == "v1"


def test_templates_are_read_only_and_cached():
    t = mt.patch_template(6, "v0")
    assert t is mt.patch_template(6, "v0")
    with pytest.raises(ValueError):
        t.corner_verts[0] = 1
