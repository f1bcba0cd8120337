"""core.adaptive_topology: variable-rate patches (and cells of patches) stitched crack-free --
counts, no T-junctions on the 52 shared edges, a manifold CCW mesh, no degenerate triangle.
Pure numpy; every check recomputes what it needs from the faces and (u, v), not from the
module's own bookkeeping."""

import numpy as np
import pytest

from analytic_bump.core import adaptive_topology as at
from analytic_bump.core import mesh_topology, planner, teapot

COLLAPSED = tuple(mesh_topology.single_edge(e) for e in teapot.collapsed_edges())


def random_plan(seed, split):
    """Random cell rates on all 32 patches (as the planner would lay them out)."""
    rng = np.random.default_rng(seed)
    patches = tuple(range(32))
    cells = 32 * split * split
    rates = rng.integers(2, 12, size=(cells, 2))
    diagonals = rng.choice([-1, 1], size=cells)  # both splits of the quads, everywhere
    return planner._finish(patches, split, rates, np.ones(cells, bool), np.zeros(cells), np.zeros(cells, bool),
                           1.0, 4.0, 10 ** 9, diagonals)


def triangles(topo):
    sizes = np.diff(np.append(topo.loop_starts, len(topo.corner_verts)))
    cv = topo.corner_verts.astype(np.int64)
    out = []
    for s, n in zip(topo.loop_starts, sizes):
        out += [(cv[s], cv[s + i], cv[s + i + 1]) for i in range(1, n - 1)]
    return np.array(out)


def directed_edges(topo):
    sizes = np.diff(np.append(topo.loop_starts, len(topo.corner_verts)))
    cv = topo.corner_verts.astype(np.int64)
    out = []
    for s, n in zip(topo.loop_starts, sizes):
        ring = cv[s:s + n]
        out += list(zip(ring, np.roll(ring, -1)))
    return out


# 5 x 5 cells: their shared corners' parameters (origin + scale t from two cells) differ by
# rounding, which an exact weld would leave apart (41,995 vertices for 39,286, cracks inside patches).
@pytest.fixture(scope="module", params=[(1, 1), (2, 4), (3, 5)], ids=["patches", "cells4", "cells5"])
def built(request):
    seed, split = request.param
    plan = random_plan(seed, split)
    return plan, plan.topology()


def test_counts_match_the_plan(built):
    plan, topo = built
    assert topo.face_count == plan.faces
    assert topo.triangle_count == plan.triangles == len(triangles(topo))
    assert topo.vertex_count <= plan.vertices


def test_every_shared_edge_is_sampled_identically_on_both_sides(built):
    plan, topo = built
    for ka, ea, kb, eb, rev in teapot.shared_edges():
        a = at.edge_vertices(topo, ka, ea)
        b = at.edge_vertices(topo, kb, eb)
        col_a, col_b = (1 if ea[0] == "u" else 0), (1 if eb[0] == "u" else 0)
        ta = np.unique(topo.vertex_uv[a, col_a])
        tb = np.unique(topo.vertex_uv[b, col_b])
        tb = np.sort(1.0 - tb) if rev else tb
        assert len(ta) == len(tb) and np.abs(ta - tb).max() <= 1e-15, (ka, ea, kb, eb)
        # and the points in space agree (same surface point from either patch)
        pa = teapot.evaluate_points(np.full(len(ta), ka), *teapot.edge_uv(ea, ta).T)["position"]
        tb_own = 1.0 - ta if rev else ta
        pb = teapot.evaluate_points(np.full(len(ta), kb), *teapot.edge_uv(eb, tb_own).T)["position"]
        assert np.abs(pa - pb).max() <= 1e-12 * teapot.size()


def test_one_vertex_per_parameter_pair_of_a_patch(built):
    _, topo = built
    key = np.round(topo.vertex_uv * 1e9).astype(np.int64)
    rows = np.column_stack([topo.vertex_patch, key])
    assert len(np.unique(rows, axis=0)) == topo.vertex_count


def test_manifold_and_counter_clockwise(built):
    plan, topo = built
    uv = topo.vertex_uv
    patch = topo.vertex_patch
    count = {}
    for a, b in directed_edges(topo):
        assert (a, b) not in count, "an edge used twice in the same direction"
        count[(a, b)] = 1
    on_border = (uv == 0.0) | (uv == 1.0)
    for (a, b) in count:
        if (b, a) in count:
            continue
        # an edge with one face: on its patch's boundary, or at a pole (the dropped zero-area
        # triangles leave coincident pole points unjoined, as in mesh_topology)
        same_line = (on_border[a] & on_border[b] & (uv[a] == uv[b])).any()
        k = int(plan.patches[patch[a]])
        pole = COLLAPSED[k] is not None and any(on_pole(uv[x], COLLAPSED[k]) for x in (a, b))
        assert same_line or pole, (a, b, uv[a], uv[b])
    t = triangles(topo)
    e1 = uv[t[:, 1]] - uv[t[:, 0]]
    e2 = uv[t[:, 2]] - uv[t[:, 0]]
    area = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    assert (area > 0).all()  # counter-clockwise in (u, v): normals along p_u x p_v


def on_pole(uv, edge):
    return uv[0 if edge[0] == "u" else 1] == (0.0 if edge[1] == "0" else 1.0)


def test_no_degenerate_triangles_in_space(built):
    plan, topo = built
    t = triangles(topo)
    k = np.asarray(plan.patches)[topo.vertex_patch]
    p = teapot.evaluate_points(k, topo.vertex_uv[:, 0], topo.vertex_uv[:, 1])["position"]
    area = 0.5 * np.linalg.norm(np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]), axis=-1)
    # measured: the smallest is 6.4e-6 (patches) and 2.5e-7 (cells) of the teapot's size squared
    assert area.min() > 2e-8 * teapot.size() ** 2, area.min()


def test_uniform_rates_give_the_uniform_triangle_count():
    for n in (2, 5, 16):
        plan = planner.uniform(n)
        topo = plan.topology()
        quads = mesh_topology.counts(n, COLLAPSED)[3]
        pole_triangles = n * sum(c is not None for c in COLLAPSED)
        assert topo.triangle_count == 2 * quads - pole_triangles


def test_edge_rates_agree_across_shared_edges(built):
    plan, _ = built
    for ca, ea, cb, eb in planner.cell_edges(plan.patches, plan.split):
        assert plan.edge_rates[ca, at.EDGES.index(ea)] == plan.edge_rates[cb, at.EDGES.index(eb)]
    along = {"u0": 1, "u1": 1, "v0": 0, "v1": 0}
    for c in range(len(plan.rates)):
        for i, e in enumerate(at.EDGES):
            assert plan.edge_rates[c, i] >= plan.rates[c, along[e]]  # the strip bound's premise


def test_bad_rates_are_refused():
    with pytest.raises(ValueError, match="at least 2"):
        at.build([[1, 3]], [[1, 1, 1, 1]], [None])
    with pytest.raises(ValueError, match="one entry per patch"):
        at.build([[2, 3]], [[1, 1, 1, 1]], [None, None])


def test_edge_arrays_join_each_corner_to_the_next(built):
    _, topo = built
    sizes = np.diff(np.append(topo.loop_starts, len(topo.corner_verts)))
    nxt = np.arange(1, len(topo.corner_verts) + 1)
    nxt[topo.loop_starts + sizes - 1] = topo.loop_starts
    ends = np.sort(np.stack([topo.corner_verts, topo.corner_verts[nxt]], axis=1), axis=1)
    assert np.array_equal(np.sort(topo.edge_verts[topo.corner_edges], axis=1), ends)
    assert len(np.unique(np.sort(topo.edge_verts, axis=1), axis=0)) == topo.edge_count  # no duplicates


@pytest.mark.parametrize("diagonal", [1, -1])
def test_quads_and_lined_up_strips_split_along_the_cells_diagonal(diagonal):
    """Blender splits a quad from its first corner to its third; every such split runs along the
    cell's diagonal: +1 along +u+v, -1 along -u+v.  Where the strips' rows line up (edge rate =
    interior rate: all along every side here) their triangle pairs are quads too, so the only
    slanted edges left are those from each corner of the cell to the inner grid's nearest
    vertex, fixed by the two strips meeting there."""
    nu, nv = 7, 5
    topo = at.build([(nu, nv)], [(nv, nv, nu, nu)], (None,), diagonals=[diagonal], quads=True)
    uv = topo.vertex_uv
    sizes = np.diff(np.append(topo.loop_starts, len(topo.corner_verts)))
    cv = topo.corner_verts.astype(np.int64)
    quads = topo.loop_starts[sizes == 4]
    split = uv[cv[quads + 2]] - uv[cv[quads]]
    assert len(quads) == (nu - 2) * (nv - 2) + 2 * (nu - 2) + 2 * (nv - 2)  # the inner grid's and the strips'
    assert (sizes == 3).sum() == 8  # two per corner of the cell
    assert (np.sign(split[:, 0] * split[:, 1]) == diagonal).all()
    corners = np.array([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)])
    slanted = 0
    for a, b in directed_edges(topo):
        d = uv[b] - uv[a]
        if d[0] == 0.0 or d[1] == 0.0:
            continue
        assert any((uv[x] == c).all() for x in (a, b) for c in corners), (uv[a], uv[b])
        slanted += 1
    assert slanted == 2 * 4  # one edge per corner, once in each direction


def test_strips_pair_triangles_into_quads_only_where_their_rows_line_up():
    """A side whose edge rate is three times the interior rate lines up with the inner ring at
    every third boundary segment only; a rate of twice lines up nowhere.  The quads are the tied
    pairs, each convex and counter-clockwise in (u, v)."""
    n = 4
    for m, lined_up in ((n, n - 2), (3 * n, n - 2), (2 * n, 0)):
        topo = at.build([(n, n)], [(n, n, m, n)], (None,), quads=True)  # v0 (along u) at edge rate m
        sizes = np.diff(np.append(topo.loop_starts, len(topo.corner_verts)))
        cv = topo.corner_verts.astype(np.int64)
        quads = topo.loop_starts[sizes == 4]
        uv = topo.vertex_uv
        on_v0 = [q for q in quads if (uv[cv[q:q + 4], 1] == 0.0).any()]
        assert len(on_v0) == lined_up, m
        for q in quads:
            ring = uv[cv[q:q + 4]]
            e = np.roll(ring, -1, axis=0) - ring
            turn = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
            assert (turn > 0).all(), (m, ring)  # convex, counter-clockwise


def test_the_twin_is_the_quads_cut_along_their_diagonals(built):
    """By default every face is a triangle: exactly the quads' planned cuts (corner 0 to 2),
    the same vertices, and as many triangles as the quads make; the quad counts match too."""
    plan, topo = built
    cell_patch, origin, scale = planner.cells(plan.patches, plan.split)
    quads = at.build(plan.rates, plan.edge_rates, plan.collapsed, cell_patch, origin, np.full(len(cell_patch), scale),
                     diagonals=plan.diagonals, quads=True)
    sizes = np.diff(np.append(topo.loop_starts, len(topo.corner_verts)))
    assert (sizes == 3).all()
    assert np.array_equal(quads.vertex_uv, topo.vertex_uv)
    q_sizes = np.diff(np.append(quads.loop_starts, len(quads.corner_verts)))
    assert (q_sizes == 4).sum() > 0.3 * quads.face_count
    assert quads.face_count == at.counts(plan.rates, plan.edge_rates, plan.collapsed, quads=True)[1]
    assert quads.triangle_count == topo.triangle_count == plan.triangles
    assert {tuple(sorted(t)) for t in triangles(topo).tolist()} == {tuple(sorted(t)) for t in triangles(quads).tolist()}


def test_diagonals_are_refused_unless_one_per_cell_and_plus_or_minus_one():
    for bad in ([0], [1, 1], [2]):
        with pytest.raises(ValueError, match="diagonals"):
            at.build([(3, 3)], [(3, 3, 3, 3)], (None,), diagonals=bad)


def test_corner_values_copy_each_corners_vertex_row(built):
    """Rows of 4 or 8 bytes are gathered as single words; the others row by row: all as a
    plain per-corner lookup."""
    _, topo = built
    rng = np.random.default_rng(1)
    for values in (rng.random((topo.vertex_count, 2)).astype(np.float32), rng.random((topo.vertex_count, 2)),
                   rng.random(topo.vertex_count).astype(np.float32), rng.random((topo.vertex_count, 3))):
        cv = topo.corner_verts.astype(np.int64)
        expected = np.array([values[v] for v in cv[:2000]])
        got = topo.corner_values(values)
        assert got.shape == (topo.corner_count,) + values.shape[1:] and got.dtype == values.dtype
        assert np.array_equal(got[:2000], expected)
        out = np.empty_like(got)
        assert topo.corner_values(values, out=out) is out and np.array_equal(out, got)


def test_cached_parts_do_not_depend_on_what_was_built_before():
    """Templates are assembled from cached parts (sides, strips, inner grids) shared between
    cells and plans: a plan built after others, from a warm cache, is the same mesh as built
    alone from a cold one (a part changed in place by one build would show here)."""
    fields = ("vertex_uv", "corner_verts", "corner_edges", "edge_verts", "loop_starts", "face_patch")
    warm = [random_plan(seed, 2).topology(quads=quads) for seed in (5, 6) for quads in (False, True)]
    at.clear_caches()
    # built in the opposite order: (6, quads), (6, triangles), (5, quads), (5, triangles)
    cold = [random_plan(seed, 2).topology(quads=quads) for seed in (6, 5) for quads in (True, False)][::-1]
    for a, b in zip(warm, cold):
        for f in fields:
            assert np.array_equal(getattr(a, f), getattr(b, f)), f


def test_patches_kept_from_an_earlier_plan_give_the_mesh_built_from_nothing(monkeypatch):
    """Each patch's meshed cells are kept for later builds (a re-plan changes a few patches):
    a plan sharing most patches with one built before, or differing from it only in some cells'
    diagonals, or in quads against triangles, is the very mesh a cold build gives."""
    fields = ("vertex_uv", "vertex_patch", "corner_verts", "corner_edges", "edge_verts", "loop_starts",
              "face_patch", "patch_vertex_starts", "cell_inner_start", "vertex_lattice")
    base = random_plan(8, 2)
    rates = base.rates.copy()
    rates[4 * 3:4 * 3 + 2] += 1  # two cells of patch 3
    rates[4 * 17] = np.maximum(rates[4 * 17] - 1, at.MIN_RATE)  # one of patch 17
    flipped = base.diagonals.copy()
    flipped[4 * 25 + 1] *= -1  # one cell's diagonal, in patch 25
    plans = [planner._finish(base.patches, 2, r, np.ones(len(r), bool), np.zeros(len(r)), np.zeros(len(r), bool),
                             1.0, 4.0, 10 ** 9, d) for r, d in ((rates, base.diagonals), (base.rates, flipped))]
    kinds = [(p, q) for p in plans for q in (False, True)] + [(base, True)]
    base.topology()  # every patch of the base plan kept
    warm = [p.topology(quads=q) for p, q in kinds]
    at.clear_caches()
    for (p, q), got in zip(kinds, warm):
        cold = p.topology(quads=q)
        at.clear_caches()
        for f in fields:
            assert np.array_equal(getattr(got, f), getattr(cold, f)), (f, q)
        assert len(got.patch_lattice) == len(cold.patch_lattice) == 32
        for a, b in zip(got.patch_lattice, cold.patch_lattice):
            assert all(np.array_equal(x, y) for x, y in zip(a, b))
    # ... and only the patches whose cells differ (rates, edge rates, diagonals) were meshed again
    def changed_cells(a, b):
        differs = ~np.logical_and.reduce([np.all(x.reshape(32, -1) == y.reshape(32, -1), axis=1) for x, y in
                                         ((a.rates, b.rates), (a.edge_rates, b.edge_rates), (a.diagonals, b.diagonals))])
        return 4 * int(differs.sum())

    # patches 3 and 17 (and neighbours whose shared edges' rates follow), then patch 25 alone
    expected = [128, changed_cells(base, plans[0]), changed_cells(base, plans[1])]
    assert 8 <= expected[1] < 128 and expected[2] == 4
    meshed = []
    real = at._welded_cells
    monkeypatch.setattr(at, "_welded_cells", lambda rates, *rest: meshed.append(len(rates)) or real(rates, *rest))
    for plan in (base, *plans, base):
        plan.topology()
    assert meshed == expected


def test_each_vertex_indexes_its_patchs_distinct_parameters(built):
    """``vertex_lattice`` / ``patch_lattice``: per patch its vertices' distinct u and v, sorted,
    and each vertex's (u, v) exactly at its two indices (recomputed here with np.unique)."""
    plan, topo = built
    assert topo.vertex_lattice.shape == (topo.vertex_count, 2)
    assert len(topo.patch_lattice) == len(plan.patches)
    starts = topo.patch_vertex_starts
    for k, (us, vs) in enumerate(topo.patch_lattice):
        uv = topo.vertex_uv[starts[k]:starts[k + 1]]
        index = topo.vertex_lattice[starts[k]:starts[k + 1]]
        assert np.array_equal(us, np.unique(uv[:, 0])) and np.array_equal(vs, np.unique(uv[:, 1])), k
        assert np.array_equal(us[index[:, 0]], uv[:, 0]) and np.array_equal(vs[index[:, 1]], uv[:, 1]), k


def test_point_runs_give_each_patchs_points_with_only_their_parameters(built):
    """``point_runs`` of a slice cutting patches anywhere and of scattered ascending indices:
    runs of one patch that cover the rows in order, each lattice naming exactly its rows' (u, v)
    and holding no parameter they do not use."""
    plan, topo = built
    V = topo.vertex_count
    rng = np.random.default_rng(8)
    for rows in (slice(V // 7, V - V // 5), np.sort(rng.choice(V, V // 3, replace=False))):
        picked = np.arange(V)[rows]
        runs = topo.point_runs(rows)
        assert runs[0][0] == 0 and runs[-1][1] == len(picked)
        assert all(b == c for (_, b, _), (c, _, _) in zip(runs[:-1], runs[1:]))
        for a, b, lat in runs:
            assert len(set(topo.vertex_patch[picked[a:b]].tolist())) == 1
            uv = topo.vertex_uv[picked[a:b]]
            assert np.array_equal(lat.u[lat.iu], uv[:, 0]) and np.array_equal(lat.v[lat.iv], uv[:, 1])
            assert np.array_equal(lat.u, np.unique(uv[:, 0])) and np.array_equal(lat.v, np.unique(uv[:, 1]))
        assert len(runs) > 1
