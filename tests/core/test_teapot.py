"""The teapot's patches: data, orientation, normals and their limits at the poles, seams."""

import numpy as np
import pytest

from analytic_bump.core import teapot

RNG = np.random.default_rng(7)


def test_data_shape_and_parts():
    assert teapot.raw_patches().shape == (32, 4, 4, 3)
    assert len(teapot.PATCH_PART) == 32
    counts = {p: len(teapot.patch_ids([p])) for p in teapot.PARTS}
    assert counts == {"RIM": 4, "BODY": 8, "LID": 8, "HANDLE": 4, "SPOUT": 4, "BOTTOM": 4}
    with pytest.raises(ValueError, match="unknown teapot part"):
        teapot.patch_ids(["KNOB"])


# sha256 of the canonical data file (Newell's teapot as given in ../shared/data/newell_teapot.txt
# beside the project's first checkout), recorded so that every clone checks its bundled copy.
CANONICAL_SHA256 = "d6ab553d5f876627106c3e87db014fb7022cf7442742f5ce1a06c5491fdc9e09"


def test_bundled_data_is_the_canonical_file():
    """Everywhere (no ../shared needed): the bundled copy's bytes are the canonical file's."""
    import hashlib

    assert hashlib.sha256(teapot.DATA_FILE.read_bytes()).hexdigest() == CANONICAL_SHA256


def test_canonical_file_beside_the_checkout_has_the_recorded_hash(repo_root):
    """Where ../shared exists (the project's own machines), it is still the file recorded."""
    import hashlib

    canonical = repo_root.parent / "shared" / "data" / "newell_teapot.txt"
    if canonical.exists():
        assert hashlib.sha256(canonical.read_bytes()).hexdigest() == CANONICAL_SHA256
        assert np.array_equal(teapot.parse(canonical.read_text()), teapot.raw_patches())


def test_parse_rejects_malformed_data():
    with pytest.raises(ValueError, match="malformed"):
        teapot.parse("1\n1,2,3\n3\n0,0,0\n")


def test_poles_are_the_lid_top_and_the_bottom_centre():
    edges = teapot.collapsed_edges()
    poles = [k for k, e in enumerate(edges) if e]
    assert poles == [20, 21, 22, 23, 28, 29, 30, 31]
    P = teapot.patches()
    for k in poles:
        (edge,) = edges[k]
        assert edge == "v0"
        apex = P[k, 0, 0]
        assert abs(apex[0]) < 1e-12 and abs(apex[1]) < 1e-12  # on the teapot's axis


def test_normals_are_unit_and_finite():
    g = teapot.evaluate_grid(24)
    n = g["normal"]
    assert np.isfinite(n).all()
    assert np.allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-12)


def test_normals_are_the_normalised_cross_product_away_from_poles():
    g = teapot.evaluate_grid(12)
    m = np.cross(g["dp_du"], g["dp_dv"])
    L = np.linalg.norm(m, axis=-1)
    ok = L > 1e-6
    assert np.allclose(g["normal"][ok], m[ok] / L[ok][:, None], atol=1e-12)


def test_limit_normal_at_poles_is_the_limit_from_inside():
    """At v = 0 of a pole patch, n equals the normal at v = 1e-7 (the limit), for every u."""
    u = np.linspace(0, 1, 41)
    for k in (20, 23, 28, 31):
        at = teapot.evaluate_points(np.full(41, k), u, np.zeros(41))["normal"]
        near = teapot.evaluate_points(np.full(41, k), u, np.full(41, 1e-7))["normal"]
        assert np.abs(at - near).max() < 1e-5
        # Rotational symmetry: at the pole the normal is the axis direction.
        expect = np.array([0, 0, 1.0]) if k < 28 else np.array([0, 0, -1.0])
        assert np.abs(at - expect).max() < 1e-9


def test_fast_grid_equals_the_point_evaluator_at_the_grid_points():
    """evaluate_grid (per-axis basis products, its own normal code) against evaluate_points
    (bezier.evaluate) at the grid's own (u, v), every patch, poles included.  N = 7 and 5: an
    odd N and a u/v mix-up cannot hide behind a symmetric grid."""
    for N in (7, 5):
        g = teapot.evaluate_grid(N, second=True)
        u, v = g["uv"][..., 0].ravel(), g["uv"][..., 1].ravel()
        for k in range(32):
            ref = teapot.evaluate_points(np.full(u.size, k), u, v)
            for name in ("position", "dp_du", "dp_dv", "d2p_du2", "d2p_dudv", "d2p_dv2", "normal"):
                got = g[name][k].reshape(-1, 3)
                # measured: <= 8.9e-15 (rounding of a different summation order)
                assert np.abs(got - ref[name]).max() <= 1e-12, (N, k, name)
        # the grid's u runs along its last axis, v along the one before
        assert np.array_equal(g["uv"][0, :, 0], np.linspace(0, 1, N + 1))
        assert np.array_equal(g["uv"][:, 0, 1], np.linspace(0, 1, N + 1))


def test_grid_pole_normals_are_the_axis():
    """The fast grid's limit normals at the collapsed row: +z at the lid's knob top, -z at the
    bottom centre (the teapot is rotationally symmetric about z there), for any resolution."""
    for N in (1, 4, 16):
        g = teapot.evaluate_grid(N)
        for k, edges in enumerate(teapot.collapsed_edges()):
            if not edges:
                continue
            expect = np.array([0.0, 0.0, 1.0]) if teapot.PATCH_PART[k] == "LID" else np.array([0.0, 0.0, -1.0])
            row = g["normal"][k, 0]  # v = 0 is the collapsed edge of every pole patch
            assert np.abs(row - expect).max() < 1e-9, (N, k, row)


def _triangles(res=24):
    P = teapot.evaluate_grid(res)["position"]
    a, b, c, d = P[:, :-1, :-1], P[:, :-1, 1:], P[:, 1:, 1:], P[:, 1:, :-1]
    return np.concatenate([np.stack([a, b, c], -2).reshape(-1, 3, 3), np.stack([a, c, d], -2).reshape(-1, 3, 3)])


def _inside(point, tris, dirs):
    """Majority vote of ray-crossing parity (Moller-Trumbore) over several directions."""
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    s = point - v0
    q = np.cross(s, e1)
    votes = 0
    for D in dirs:
        h = np.cross(D, e2)
        a = np.einsum("ij,ij->i", e1, h)
        ok = np.abs(a) > 1e-14
        f = 1.0 / np.where(ok, a, 1.0)
        bu = f * np.einsum("ij,ij->i", s, h)
        bv = f * (q @ D)
        t = f * np.einsum("ij,ij->i", e2, q)
        hit = ok & (bu >= 0) & (bv >= 0) & (bu + bv <= 1) & (t > 1e-9)
        votes += hit.sum() % 2
    return votes > len(dirs) / 2


def test_every_patch_normal_points_out_of_the_teapot():
    """The recorded per-patch orientation (SWAP_UV) is re-derived by ray parity."""
    tris = _triangles()
    dirs = RNG.normal(size=(15, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    for k in range(32):
        e = teapot.evaluate_points(np.array([k]), np.array([0.37]), np.array([0.53]))
        p, n = e["position"][0], e["normal"][0]
        assert not _inside(p + 1e-3 * n, tris, dirs), f"patch {k} normal points inwards"
        assert _inside(p - 1e-3 * n, tris, dirs), f"patch {k}: no inside behind it"


def test_shared_patch_edges_coincide_exactly():
    """Neighbouring patches share boundary control points, so their edges agree to rounding."""
    N = 16
    P = teapot.evaluate_grid(N)["position"]
    edges = []
    for k in range(32):
        for name, pts in (("u0", P[k, :, 0]), ("u1", P[k, :, -1]), ("v0", P[k, 0, :]), ("v1", P[k, -1, :])):
            if np.ptp(pts, axis=0).max() > 1e-9:
                edges.append((k, name, pts))
    matched = 0
    for i, (k, name, pts) in enumerate(edges):
        for k2, name2, pts2 in edges[i + 1:]:
            for other in (pts2, pts2[::-1]):
                if np.abs(pts - other).max() < 1e-3:
                    assert np.abs(pts - other).max() <= 1e-12, (k, name, k2, name2)
                    matched += 1
    # Counted once by hand from the data: the rings of rim, body, lid and bottom and the seams of
    # the handle and spout tubes (the handle and spout meet the body without shared edges).
    assert matched == 52
