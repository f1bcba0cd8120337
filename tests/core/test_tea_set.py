"""Newell's teacup and teaspoon as patch sets: data, evaluation against Bernstein sums written
out here, orientation (decided from the data and re-checked from the geometry), collapsed
edges, shared edges and open edges, and how d∘q can join across them."""

import gc
import hashlib

import numpy as np
import pytest

from analytic_bump.core import orientation, seams, tea_set, teapot
from analytic_bump.core.patch_set import EDGES, PatchSet

from .. import patch_reference
from ..patch_reference import file_nets

MODELS = ("TEACUP", "TEASPOON")
# sha256 of the files as given in ../shared/data beside the project's first checkout.
SHA256 = {"TEACUP": "4af94568936aef203df405b0aa3d703f92cee4e73943cf86c0f7a7606055205c",
          "TEASPOON": "7d5f2833e5d0757a21354535046710056787338602a5a6a860905977328447ce"}


def reference(net, u, v):
    """p, p_u, p_v of one net by the Bernstein sums written out (tests/patch_reference.py)."""
    d = patch_reference.reference(net, u, v)
    return d["position"], d["dp_du"], d["dp_dv"]


def oriented_reference(model):
    """The file's nets as the product orients them: per patch the net or its transpose
    (asserting it is one of the two), and which."""
    raw = file_nets(model)
    P = tea_set.patch_set(model).patches()
    swapped = []
    for k in range(len(raw)):
        if np.array_equal(P[k], raw[k]):
            swapped.append(False)
        else:
            assert np.array_equal(P[k], raw[k].transpose(1, 0, 2)), k
            swapped.append(True)
    return np.array([r.transpose(1, 0, 2) if s else r for r, s in zip(raw, swapped)]), swapped


@pytest.mark.parametrize("model,count,points", [("TEACUP", 26, 251), ("TEASPOON", 16, 256)])
def test_bundled_files_are_the_sets_data(model, count, points, repo_root):
    data = tea_set.DATA_FILES[model]
    assert hashlib.sha256(data.read_bytes()).hexdigest() == SHA256[model]
    canonical = repo_root.parent / "shared" / "data" / data.name
    if canonical.exists():  # the project's machines: still the file recorded
        assert canonical.read_bytes() == data.read_bytes()
    nets = file_nets(model)
    assert nets.shape == (count, 4, 4, 3)
    assert len(np.unique(nets.reshape(-1, 3), axis=0)) <= points
    assert len(tea_set.patch_set(model)) == count


@pytest.mark.parametrize("model", MODELS)
def test_grid_is_the_bernstein_sums_of_the_data(model):
    """Positions and derivatives on the mesh builder's grid against the sums above (float64:
    measured agreement 3e-16 of the size; asserted 1e-12)."""
    nets, _ = oriented_reference(model)
    ps = tea_set.patch_set(model)
    N = 7
    g = ps.evaluate_grid(N)
    t = np.linspace(0.0, 1.0, N + 1)
    vv, uu = np.meshgrid(t, t, indexing="ij")  # rows v, columns u
    size = ps.size()
    for k in range(len(nets)):
        p, pu, pv = reference(nets[k], uu.ravel(), vv.ravel())
        assert np.abs(g["position"][k].reshape(-1, 3) - p).max() <= 1e-12 * size
        assert np.abs(g["dp_du"][k].reshape(-1, 3) - pu).max() <= 1e-12 * size
        assert np.abs(g["dp_dv"][k].reshape(-1, 3) - pv).max() <= 1e-12 * size


@pytest.mark.parametrize("model", MODELS)
def test_no_collapsed_edges_and_the_normal_is_the_cross_product(model):
    """Neither model has an edge whose four control points coincide (found from the nets, as
    for the teapot's lid and bottom); the normal is p_u x p_v normalised wherever it is defined."""
    ps = tea_set.patch_set(model)
    assert all(e == () for e in ps.collapsed_edges())
    assert np.array_equal(ps.pole_axes(), np.tile([0.0, 0.0, 1.0], (len(ps), 1)))
    nets, _ = oriented_reference(model)
    rng = np.random.default_rng(3)
    for k in range(len(ps)):
        u, v = rng.random(40), rng.random(40)
        _, pu, pv = reference(nets[k], u, v)
        m = np.cross(pu, pv)
        n = ps.evaluate_points(np.full(40, k), u, v)["normal"]
        assert np.abs(n - m / np.linalg.norm(m, axis=1, keepdims=True)).max() < 1e-12


def test_teaspoon_handle_end_has_isolated_degenerate_points():
    """The spoon's handle end (edge u = 1 of patches 12-15) is not collapsed, but p_v vanishes
    at seven of its points (control points that coincide in pairs): there the normal is the limit
    along u, finite and unit (what the corner-normal target leaves out)."""
    ps = tea_set.patch_set("TEASPOON")
    nets, _ = oriented_reference("TEASPOON")
    found = []
    for k in range(len(ps)):
        for u, v in ((0, 0), (0, 0.5), (0, 1), (1, 0), (1, 0.5), (1, 1)):
            _, pu, pv = reference(nets[k], [u], [v])
            if np.linalg.norm(np.cross(pu, pv)) <= 1e-10 * ps.patch_scales()[k] ** 2:
                found.append((k, u, v))
    assert found == [(12, 1, 0.5), (12, 1, 1), (13, 1, 0), (13, 1, 1), (14, 1, 0), (14, 1, 1), (15, 1, 0)]
    d = ps.evaluate_points(np.array([f[0] for f in found]), np.array([f[1] for f in found], float),
                           np.array([f[2] for f in found], float))
    assert np.allclose(np.linalg.norm(d["normal"], axis=1), 1.0)


def test_the_orientation_decision_recovers_the_teapot_record():
    """From the data alone (ray parity, shared edges), the teapot's recorded SWAP_UV."""
    assert orientation.swaps(teapot.raw_patches()) == teapot.SWAP_UV


@pytest.mark.parametrize("model", MODELS)
def test_the_orientation_decision_finds_flipped_patches(model):
    """Transpose a random half of the nets: exactly those are found to need a swap back."""
    raw = file_nets(model)
    rng = np.random.default_rng(11)
    flipped = rng.random(len(raw)) < 0.5
    mixed = np.array([r.transpose(1, 0, 2) if f else r for r, f in zip(raw, flipped)])
    assert orientation.swaps(mixed) == tuple(bool(f) for f in flipped)
    assert orientation.swaps(raw) == (False,) * len(raw)  # as in the file, all face out


def _mid(ps, k, u=0.5, v=0.5):
    d = ps.evaluate_points(np.array([k]), np.array([u]), np.array([v]))
    return d["position"][0], d["normal"][0]


def test_teacup_inner_wall_faces_the_cavity():
    """The cup's walls (from the data: tall patches that are quarter rings about the axis, not
    the thin handle): the inner one (smaller radius) has its normal towards the axis, the outer
    one away from it."""
    ps = tea_set.patch_set("TEACUP")
    P = ps.patches().reshape(len(ps), -1, 3)
    extent = np.ptp(P, axis=1)
    walls = np.flatnonzero((extent[:, 2] > 0.5 * np.ptp(P[..., 2])) & (extent[:, :2].min(axis=1) > 0.2))
    radius = {k: np.hypot(*_mid(ps, k)[0][:2]) for k in walls}
    inner = [k for k in walls if radius[k] < np.median(list(radius.values()))]
    outer = [k for k in walls if k not in inner]
    assert len(inner) == len(outer) == 4
    for k in walls:
        p, n = _mid(ps, k)
        radial = np.dot(p[:2], n[:2]) / np.hypot(*p[:2])
        assert (radial < -0.5) if k in inner else (radial > 0.5), (k, radial)


@pytest.mark.parametrize("model", tea_set.MODELS)
def test_shared_edges_agree_and_run_opposite_ways(model):
    """Every shared edge found from the data: both sides' points coincide (the Bernstein sums
    above along the edge), and the two patches traverse it in opposite directions (the
    orientation is consistent across every edge)."""
    ps = tea_set.patch_set(model)
    P = ps.patches()
    t = np.linspace(0.0, 1.0, 9)
    loop = {"v0": 1, "u1": 1, "v1": -1, "u0": -1}
    for ka, ea, kb, eb, rev in ps.shared_edges():
        a = reference(P[ka], *_edge(ea, t))[0]
        b = reference(P[kb], *_edge(eb, t[::-1] if rev else t))[0]
        assert np.abs(a - b).max() <= 1e-12 * ps.size()
        assert loop[ea] * loop[eb] * (-1 if rev else 1) == -1, (ka, ea, kb, eb)


def _edge(edge, t):
    c = np.full_like(t, 0.0 if edge.endswith("0") else 1.0)
    return (c, t) if edge[0] == "u" else (t, c)


def _brute_force_shared(ps):
    """Patch edges that coincide with another's, by comparing sampled curves (this test's own)."""
    t = np.linspace(0.0, 1.0, 9)
    curves = []
    for k, net in enumerate(ps.patches()):
        for e in EDGES:
            c = reference(net, *_edge(e, t))[0]
            if np.ptp(c, axis=0).max() > 1e-9:
                curves.append((k, e, c))
    found = set()
    for i, (k, e, c) in enumerate(curves):
        for k2, e2, c2 in curves[i + 1:]:
            if np.abs(c - c2).max() < 1e-9 or np.abs(c - c2[::-1]).max() < 1e-9:
                found.add((k, e, k2, e2))
    return found


@pytest.mark.parametrize("model,shared,open_edges", [("TEAPOT", 52, 16), ("TEACUP", 46, 12), ("TEASPOON", 28, 8)])
def test_shared_and_open_edges_from_the_data(model, shared, open_edges):
    """Shared edges as the brute force finds them; the rest of the patch edges are open: the
    cup's rings at the bottom of its inner wall and of its underside (the data has no disc
    there), its handle's two ends (on the body, with no shared edge); the spoon's two small end
    loops (bowl tip, handle end)."""
    ps = tea_set.patch_set(model)
    assert {(a, b, c, d) for a, b, c, d, _ in ps.shared_edges()} == _brute_force_shared(ps)
    assert len(ps.shared_edges()) == shared
    assert len(ps.open_edges()) == open_edges
    if model == "TEACUP":
        assert ps.open_edges() == ((8, "u0"), (9, "u0"), (10, "u0"), (11, "u0"), (12, "u0"), (12, "u1"),
                                   (13, "u0"), (13, "u1"), (22, "u1"), (23, "u1"), (24, "u1"), (25, "u1"))


@pytest.mark.parametrize("model,kinds", [("TEAPOT", {"translation": 48, "reflection": 4}),
                                         ("TEACUP", {"translation": 46}), ("TEASPOON", {"translation": 28})])
def test_how_d_q_can_join_across_shared_edges(model, kinds):
    """Every shared edge of the cup and the spoon is a unit step in u or v (h joins for an L that
    maps it onto B's periods: the default pattern has no open seam on either); the teapot's
    four reflected edges (lid and bottom centres) join only for mirror-symmetric patterns: the
    default Waves (a cosine, even in x) does, a pattern odd in x opens exactly those four."""
    ps = tea_set.patch_set(model)
    assert seams.edge_maps(ps) == kinds
    from analytic_bump.core import height

    assert seams.seam_report(height.HeightSettings(), patch_set=ps).open_seams(1e-8) == 0
    odd = height.HeightSettings(pattern="EXPRESSION", expression="sin(2*pi*4*x)")
    assert seams.seam_report(odd, patch_set=ps).open_seams(1e-8) == (4 if model == "TEAPOT" else 0)


def test_edge_map_kinds():
    assert seams.edge_map("u0", "u1", False) == "translation"
    assert seams.edge_map("v1", "v0", False) == "translation"
    assert seams.edge_map("u0", "u0", False) == "identity"
    assert seams.edge_map("v1", "v1", True) == "reflection"
    assert seams.edge_map("u0", "u1", True) == "reflection"
    assert seams.edge_map("u0", "v0", False) == "swap"


def test_patch_set_refuses_bad_nets():
    with pytest.raises(ValueError, match="K, 4, 4, 3"):
        PatchSet("X", np.zeros((2, 3, 4, 3)))
    with pytest.raises(ValueError, match="finite"):
        PatchSet("X", np.full((1, 4, 4, 3), np.nan))
    with pytest.raises(ValueError, match="unknown model"):
        tea_set.patch_set("MUG")


def test_imported_sets_are_kept_by_geometry():
    nets = file_nets("TEASPOON")
    a = tea_set.imported(nets)
    b = tea_set.imported(np.array(a.patches()), orient=False)
    assert a is b and a.model == tea_set.IMPORTED


def test_imported_sets_nobody_holds_are_let_go():
    nets = file_nets("TEASPOON")
    held = tea_set.imported(nets)
    for i in range(3 * tea_set.IMPORTED_SETS_KEPT):  # more distinct files than are kept
        tea_set.imported(nets + (i + 1) * 0.25, orient=False)
    gc.collect()
    assert len(tea_set._imported) <= tea_set.IMPORTED_SETS_KEPT + 1  # the recent ones and held
    assert tea_set.imported(np.array(held.patches()), orient=False) is held  # still in use


@pytest.mark.parametrize("model", tea_set.MODELS)
def test_creases_across_shared_edges(model):
    """Where the surface is not smooth across a shared edge the displaced twin must open: the
    cup's outer wall meets its foot at a crease of 121 degrees (patches 4-7 u1 / 14-17 u0);
    every other shared edge of the three models is smooth (the spoon's five largest kinks:
    0.01-0.02 degrees, the data's rounding).  Checked against normals from the sums above."""
    ps = tea_set.patch_set(model)
    found = seams.crease_angles(ps)
    creased = [(ka, ea, kb, eb) for ka, ea, kb, eb, a in found if a > 1.0]
    assert creased == ([(k, "u1", k + 10, "u0") for k in (4, 5, 6, 7)] if model == "TEACUP" else [])
    assert max(a for *_, a in found if a <= 1.0) < (0.05 if model == "TEASPOON" else 1e-3)
    t = np.linspace(0.05, 0.95, 5)  # inside: the edges' ends may be poles or degenerate points
    for ka, ea, kb, eb, angle in found:
        rev = next(r for a_, e_, b_, f_, r in ps.shared_edges() if (a_, e_, b_, f_) == (ka, ea, kb, eb))
        _, pu, pv = reference(ps.patches()[ka], *_edge(ea, t))
        na = np.cross(pu, pv)
        _, pu, pv = reference(ps.patches()[kb], *_edge(eb, t[::-1] if rev else t))
        nb = np.cross(pu, pv)
        cos = np.sum(na * nb, axis=1) / np.linalg.norm(na, axis=1) / np.linalg.norm(nb, axis=1)
        assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() <= angle + 0.05


def test_the_planner_plans_on_the_sets_own_patches():
    """A plan for the cup samples the cup (its cells' sample points lie on the cup's surface, not
    the teapot's), has its 26 patches and no collapsed cells, and a stored plan reads back
    with the same counts for the cup."""
    from analytic_bump.core import height, planner

    from .test_planner import look_at

    ps = tea_set.patch_set("TEACUP")
    cam = look_at((0.0, -6.0, 3.0), (0.0, 0.0, 0.4))
    plan = planner.plan(height.HeightSettings(pattern="DIMPLES", amplitude=0.02), cam, tolerance_px=2.0,
                        patch_set=ps)
    assert plan.patch_set is ps and plan.patches == tuple(range(26))
    pot = planner.plan(height.HeightSettings(pattern="DIMPLES", amplitude=0.02), cam, tolerance_px=2.0,
                       patches=range(26))
    assert not np.array_equal(pot.rates, plan.rates)  # the teapot's first 26 patches plan otherwise
    assert plan.collapsed == (None,) * len(plan.rates)
    s = planner._cell_samples(plan.patches, plan.split, planner.SAMPLES, ps)
    k, u, v = planner.cell_points(plan.patches, plan.split, (np.arange(planner.SAMPLES) + 0.5) / planner.SAMPLES)
    nets, _ = oriented_reference("TEACUP")
    p = np.concatenate([reference(nets[i], u[k == i], v[k == i])[0] for i in range(26)])
    assert np.abs(s["position"].reshape(-1, 3) - p).max() < 1e-12
    back = planner.Plan.from_dict(plan.to_dict(), ps)
    assert back.same_mesh(plan) and back.triangles == plan.triangles
    assert not back.same_mesh(planner.Plan.from_dict(plan.to_dict()))  # the teapot's is another mesh
