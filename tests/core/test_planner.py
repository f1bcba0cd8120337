"""core.planner: the screen-space guarantee of the adaptive twin, measured -- the twin's
triangles (core.adaptive_topology at the planned rates) are sampled between their vertices and
compared with the exact p^ = p + h n projected by the camera (core.twin_error, which knows
nothing of the planner's bound) -- for cameras near, inside the pot's bounding box, very far,
orthographic and looking away; plus the rules around it."""

import math

import numpy as np
import pytest

from analytic_bump.core import height, planner, twin_error

SETTINGS = height.HeightSettings(pattern="WAVES", amplitude=0.02, matrix=(6.0, 0.0, 0.0, 6.0),
                                 params={"waves_x": 1.0, "waves_y": 1.0})
W, H = 960, 540


def look_at(eye, target=(0.0, 0.0, 1.5), kind="PERSP", lens_mm=50.0, ortho_scale=10.0, width=W, height=H):
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, (0.0, 0.0, 1.0))
    r /= np.linalg.norm(r)
    R = np.stack([r, np.cross(r, f), -f])  # camera axes (x right, y up, z back) in world rows
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = R, -R @ eye
    return planner.Camera(m, width, height, kind, focal_px=lens_mm / 36.0 * width,
                          ortho_px_per_unit=width / ortho_scale, clip_start=0.05)


def elevated(distance, elevation_deg=18.0, azimuth_deg=0.0):
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    return (distance * math.cos(el) * math.sin(az), -distance * math.cos(el) * math.cos(az),
            1.5 + distance * math.sin(el))


CAMERAS = {
    "front": look_at(elevated(30.0)),
    "inside_bbox": look_at((2.7, -1.5, 1.4), (0.0, 0.0, 1.2)),  # |(x, y)| = 3.1 > the body's 2
    "very_far": look_at(elevated(3000.0)),
    "ortho": look_at(elevated(30.0, 35.0, 40.0), kind="ORTHO"),
    "looking_away": look_at(elevated(30.0), target=(0.0, -60.0, 12.0)),
}


def cell_of(plan, patch, uv):
    S = plan.split
    where = {k: i for i, k in enumerate(plan.patches)}
    k = np.array([where[int(p)] for p in patch])
    i = np.minimum((uv[:, 0] * S).astype(int), S - 1)
    j = np.minimum((uv[:, 1] * S).astype(int), S - 1)
    return (k * S + j) * S + i


@pytest.mark.parametrize("name", list(CAMERAS))
def test_the_bound_holds_on_screen(name):
    cam = CAMERAS[name]
    tol = 2.0
    plan = planner.plan(SETTINGS, cam, tolerance_px=tol)
    topo = plan.topology()
    err, patch, uv = twin_error.screen_errors(SETTINGS, cam, topo, plan.patches, max_triangles=20000, where=True)
    if name == "looking_away":
        assert len(err) == 0 and not plan.visible.any()
        assert (plan.rates >= 2).all()  # never none: shadows and reflections still need it
        return
    assert len(err) > 1000, len(err)  # something was seen
    cells = cell_of(plan, patch, uv)
    ok = ~plan.saturated[cells]
    assert ok.mean() > 0.9
    # measured (seed 0, 20,000 triangles of each plan, 2 px, quads along the chosen diagonals):
    # max 0.98 (front), 1.38 (inside the bounding box), 0.03 (very far), 1.21 (ortho) px
    assert err[ok].max() <= tol, (name, err[ok].max())


def test_a_far_camera_needs_few_triangles_and_looking_away_is_coarse():
    near = planner.plan(SETTINGS, CAMERAS["front"], tolerance_px=2.0)
    far = planner.plan(SETTINGS, CAMERAS["very_far"], tolerance_px=2.0)
    away = planner.plan(SETTINGS, CAMERAS["looking_away"], tolerance_px=2.0)
    assert far.triangles < near.triangles / 20
    assert away.triangles < near.triangles / 4  # 4x the tolerance, pixel size by distance


def test_back_facing_cells_are_planned_coarser():
    """(Gentle slopes: a steep pattern tilts some bump of nearly every cell towards the camera.)"""
    gentle = height.HeightSettings(pattern="WAVES", amplitude=0.004, matrix=(6.0, 0.0, 0.0, 6.0),
                                   params={"waves_x": 1.0, "waves_y": 1.0})
    front = planner.plan(gentle, look_at(elevated(30.0, 10.0, 0.0)), tolerance_px=0.5)
    back = planner.plan(gentle, look_at(elevated(30.0, 10.0, 180.0)), tolerance_px=0.5)
    # cells seen from the front in one plan and hidden (back-facing) in the other
    swap = front.visible & ~back.visible
    assert swap.sum() > 20
    assert (back.rates[swap].prod(axis=1) < front.rates[swap].prod(axis=1)).mean() > 0.9


def test_rates_agree_across_shared_edges():
    plan = planner.plan(SETTINGS, CAMERAS["front"], tolerance_px=1.0)
    from analytic_bump.core import adaptive_topology as at

    for ca, ea, cb, eb in planner.cell_edges(plan.patches, plan.split):
        assert plan.edge_rates[ca, at.EDGES.index(ea)] == plan.edge_rates[cb, at.EDGES.index(eb)]
    assert len(np.unique(plan.rates)) > 5  # rates do vary


def test_the_cap_is_refused_before_anything_is_built():
    with pytest.raises(planner.PlanTooLarge, match="triangles at this pixel size"):
        planner.plan(SETTINGS, CAMERAS["front"], tolerance_px=0.2, max_triangles=100_000)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_pixel_size_is_refused(bad):
    with pytest.raises(ValueError, match="pixel size"):
        planner.plan(SETTINGS, CAMERAS["front"], tolerance_px=bad)


def test_union_takes_the_finer_rate_per_cell():
    a = planner.plan(SETTINGS, look_at(elevated(30.0, 10.0, 0.0)), tolerance_px=1.0)
    b = planner.plan(SETTINGS, look_at(elevated(30.0, 10.0, 180.0)), tolerance_px=1.0)
    u = planner.union([a, b])
    assert np.array_equal(u.rates, np.maximum(a.rates, b.rates))
    assert u.triangles >= max(a.triangles, b.triangles)
    round_trip = planner.Plan.from_dict(u.to_dict())
    assert np.array_equal(round_trip.rates, u.rates) and round_trip.triangles == u.triangles
    # Twins stored before the rates were written flat hold a list per cell: read alike.
    nested = planner.Plan.from_dict({**u.to_dict(), "rates": u.rates.tolist(), "edge_rates": u.edge_rates.tolist()})
    assert nested.same_mesh(u) and (nested.vertices, nested.faces, nested.triangles) == (u.vertices, u.faces, u.triangles)


def test_same_mesh_compares_what_the_mesh_is_built_from():
    """Plans of the same rates and cuts build the same mesh whatever their bounds say; a
    different rate, edge rate or cut does not (``dataclasses.replace`` edits one field)."""
    import dataclasses

    a = planner.plan(SETTINGS, look_at(elevated(30.0, 10.0, 0.0)), tolerance_px=1.0)
    nudged = planner.plan(SETTINGS, look_at(elevated(30.0 + 1e-6, 10.0, 0.0)), tolerance_px=1.0)
    assert not np.array_equal(nudged.bound_px, a.bound_px) and np.array_equal(nudged.rates, a.rates)
    assert a.same_mesh(nudged) and a.same_mesh(planner.Plan.from_dict(a.to_dict()))
    rates, edges, cuts = a.rates.copy(), a.edge_rates.copy(), a.diagonals.copy()
    rates[7, 1] += 1
    edges[3, 2] += 1
    cuts[0] = -cuts[0]
    for changed in (dict(rates=rates), dict(edge_rates=edges), dict(diagonals=cuts), dict(patches=a.patches[::-1])):
        assert not a.same_mesh(dataclasses.replace(a, **changed)), changed
    # No cuts recorded (a plan stored before them) means every cell cut +1.
    ones = dataclasses.replace(a, diagonals=np.ones(len(a.rates), dtype=np.int64))
    assert ones.same_mesh(dataclasses.replace(a, diagonals=None))


def test_features_under_the_tolerance_are_left_to_the_shading():
    """A pattern 100 times finer and lower than the default resolves to far fewer triangles
    than the same pattern tall enough to see: its whole height is under a pixel."""
    tiny = height.HeightSettings(pattern="WAVES", amplitude=1e-4, matrix=(60.0, 0.0, 0.0, 60.0))
    tall = height.HeightSettings(pattern="WAVES", amplitude=2e-2, matrix=(60.0, 0.0, 0.0, 60.0))
    cam = CAMERAS["front"]
    assert planner.plan(tiny, cam).triangles * 10 < planner.plan(tall, cam, max_triangles=10 ** 9).triangles


def waves(wx, wy):
    return height.HeightSettings(pattern="WAVES", amplitude=0.02, matrix=(6.0, 0.0, 0.0, 6.0),
                                 params={"waves_x": float(wx), "waves_y": float(wy)})


@pytest.mark.parametrize("wx, wy, expected", [(1, 1, -1), (1, -1, 1), (1, 0, 1), (0, 1, 1)])
def test_quads_split_along_the_wave_crests(wx, wy, expected):
    """Waves across (1, 1) have crests along -u+v: diagonal -1; across (1, -1) crests run along
    +u+v: +1; waves along an axis bend the same along both diagonals: Blender's default, +1."""
    plan = planner.plan(waves(wx, wy), CAMERAS["front"], tolerance_px=2.0)
    assert (plan.diagonals == expected).all()
    assert (planner.Plan.from_dict(plan.to_dict()).diagonals == plan.diagonals).all()


def test_the_chosen_diagonal_errs_less_than_the_other():
    """The choice measured (core.twin_error, independent of it): same plan, diagonals flipped.
    Measured (front camera, 2 px, seed 0, 20,000 triangles): median 0.033 px chosen, 0.086 px
    flipped; p99 0.294 / 0.683 px.  Kept as quads, which Blender cuts the other way where they
    fold, the two would be 0.035 / 0.082 and 0.576 / 0.570 px: why the twin is triangles."""
    cam = CAMERAS["front"]
    plan = planner.plan(SETTINGS, cam, tolerance_px=2.0)
    flipped = planner._finish(plan.patches, plan.split, plan.rates, plan.visible, plan.bound_px, plan.saturated,
                              plan.tolerance_px, plan.offscreen_scale, 10 ** 9, -plan.diagonals)
    errs = [twin_error.screen_errors(SETTINGS, cam, p.topology(), p.patches, max_triangles=20000)
            for p in (plan, flipped)]
    medians = [float(np.median(e)) for e in errs]
    p99 = [float(np.percentile(e, 99)) for e in errs]
    assert medians[0] < 0.6 * medians[1], medians  # measured ratio 0.39
    assert p99[0] < 0.7 * p99[1], p99  # measured ratio 0.43
    as_quads = twin_error.screen_errors(SETTINGS, cam, plan.topology(quads=True), plan.patches, max_triangles=20000)
    assert p99[0] < 0.7 * float(np.percentile(as_quads, 99))  # measured 0.294 against 0.576


def test_cell_maxima_match_a_loop_over_the_samples():
    rng = np.random.default_rng(3)
    patches = (4, 9, 17)
    patch = rng.choice(patches, 500)
    uv = rng.random((500, 2))
    uv[:5] = 1.0  # on the far edges: the last cell
    err = rng.random(500)
    got = twin_error.cell_maxima(err, patch, uv, patches, 3)
    want = np.zeros(len(patches) * 9)
    for e, k, (u, v) in zip(err, patch, uv):
        c = patches.index(int(k)) * 9 + min(int(v * 3), 2) * 3 + min(int(u * 3), 2)
        want[c] = max(want[c], e)
    assert np.array_equal(got, want)
    with pytest.raises(ValueError, match="outside"):
        twin_error.cell_maxima(err, np.full(500, 5), uv, patches, 3)


def test_a_plan_from_cell_rates_counts_like_the_uniform_one():
    plan = planner.from_cell_rates(np.full(32 * 4, 5), split=2)  # 5 per cell, 10 per patch edge
    assert plan.triangles == planner.uniform(10).triangles
    with pytest.raises(ValueError, match="cells"):
        planner.from_cell_rates(np.full(7, 5), split=2)


def test_error_triangles_flip_folded_quads_as_blender_does():
    """A quad whose 0-2 halves face opposite ways (corner 3 pulled across the 0-2 diagonal) is
    cut 1-3 instead, as Blender's tessellation cuts it; flat quads keep 0-2."""
    from analytic_bump.core import adaptive_topology

    topo = adaptive_topology.build([(4, 4)], [(4, 4, 4, 4)], (None,), quads=True)
    flat = np.column_stack([topo.vertex_uv, np.zeros(topo.vertex_count)])
    plain = twin_error.triangles(topo)
    assert np.array_equal(twin_error.triangles(topo, flat), plain)
    sizes = np.diff(np.append(topo.loop_starts, len(topo.corner_verts)))
    q = topo.loop_starts[sizes == 4][0]
    a, b, c, d = topo.corner_verts[q:q + 4]
    folded = flat.copy()
    folded[d] = flat[a] + 0.9 * (flat[b] - flat[a]) + 0.2 * (flat[c] - flat[b])  # beside b, same side of a-c
    got = {tuple(sorted(t)) for t in twin_error.triangles(topo, folded).tolist()}
    assert tuple(sorted((b, c, d))) in got and tuple(sorted((b, d, a))) in got
    assert tuple(sorted((a, b, c))) not in got
    assert len(got) == len(plain)


# p^ = p + h n for closed-form heights h(u, v) on every patch: (h, h_u, h_v, h_uu, h_uv, h_vv) at
# (u, v), and the bounds the planner would be given (max |h|, max |h_u|, max |h_v|).
def _offset(u, v):  # a constant height: the offset surface, folded where 0.2 exceeds the curvature radius
    zero = np.zeros_like(u)
    return (np.full_like(u, 0.2),) + (zero,) * 5


def _ridges(u, v):  # a = 0.05, ridges along u + v, three per patch edge
    a, w = 0.05, 6 * np.pi
    s, c = np.sin(w * (u + v)), np.cos(w * (u + v))
    return a * s, a * w * c, a * w * c, -a * w * w * s, -a * w * w * s, -a * w * w * s


def _fine(sign):  # low and steep (a = 0.002, 30 per patch edge) along u + v or u - v
    def fn(u, v):
        a, w = 0.002, 60 * np.pi
        s, c = np.sin(w * (u + sign * v)), np.cos(w * (u + sign * v))
        return a * s, a * w * c, sign * a * w * c, -a * w * w * s, -sign * a * w * w * s, -a * w * w * s
    return fn, (0.002, 0.002 * 60 * np.pi, 0.002 * 60 * np.pi)


HEIGHTS = {"offset": (_offset, (0.2, 0.0, 0.0)), "ridges": (_ridges, (0.05, 0.05 * 6 * np.pi, 0.05 * 6 * np.pi)),
           "fine_plus": _fine(1), "fine_minus": _fine(-1)}


def _displaced_at_samples(height_fn, step=1e-4):
    """At the planner's cell samples: n, and p^ = p + h n's first and second derivatives by
    central differences of p^ itself (teapot.evaluate_points and h; nothing of the planner's)."""
    from analytic_bump.core import teapot

    n = planner.SAMPLES
    k, u, v = planner.cell_points(tuple(range(32)), planner.SPLIT, (np.arange(n) + 0.5) / n)

    def p_hat(a, b):
        d = teapot.evaluate_points(k, u + a * step, v + b * step)
        return d["position"] + height_fn(u + a * step, v + b * step)[0][:, None] * d["normal"]

    c = p_hat(0, 0)
    e, w_, nn, s_ = p_hat(1, 0), p_hat(-1, 0), p_hat(0, 1), p_hat(0, -1)
    out = {"u": (e - w_) / (2 * step), "v": (nn - s_) / (2 * step), "uu": (e - 2 * c + w_) / step ** 2,
           "vv": (nn - 2 * c + s_) / step ** 2,
           "uv": (p_hat(1, 1) - p_hat(1, -1) - p_hat(-1, 1) + p_hat(-1, -1)) / (4 * step * step)}
    normal = teapot.evaluate_points(k, u, v)["normal"]
    shape = (len(k) // (n * n), n * n)
    return out, normal, height_fn(u, v), shape


@pytest.mark.parametrize("name", list(HEIGHTS))
def test_displaced_derivative_bounds_hold_at_the_samples(name):
    """|p^_a| <= P_a and |p^_ab - h_ab n| <= R_ab at every sample, p^'s derivatives by finite
    differences.  (The h n_ab term: n_ab is up to 30 times |n_a| |n_b| on the teapot, at its rim,
    spout tip and foot, where the curvature changes fastest.)"""
    fn, (hmax, hu, hv) = HEIGHTS[name]
    d, normal, h, shape = _displaced_at_samples(fn)
    Pu, Pv, Ruu, Ruv, Rvv = planner.displaced_derivative_bounds(
        planner._cell_samples(tuple(range(32)), planner.SPLIT, planner.SAMPLES), hmax, hu, hv)
    _, _, _, huu, huv, hvv = h
    rest = {"uu": d["uu"] - huu[:, None] * normal, "uv": d["uv"] - huv[:, None] * normal,
            "vv": d["vv"] - hvv[:, None] * normal}
    # Finite differences err by ~1e-7 here (step 1e-4); the bounds' own slack is far larger.
    for got, bound in ((d["u"], Pu), (d["v"], Pv), (rest["uu"], Ruu), (rest["uv"], Ruv), (rest["vv"], Rvv)):
        assert (np.linalg.norm(got, axis=-1).reshape(shape) <= bound * (1 + 1e-6) + 1e-6).all()


@pytest.mark.parametrize("name", list(HEIGHTS))
def test_the_displaced_normals_tilt_stays_within_its_bound(name):
    """The angle between n and p^_u x p^_v (finite differences) is at most displaced_tilt: the
    planner's test of which cells may face the camera."""
    fn, (hmax, hu, hv) = HEIGHTS[name]
    d, normal, _, shape = _displaced_at_samples(fn)
    tilt = planner.displaced_tilt(planner._cell_samples(tuple(range(32)), planner.SPLIT, planner.SAMPLES),
                                  hmax, hu, hv)
    m = np.cross(d["u"], d["v"])
    cos = np.einsum("ti,ti->t", m, normal) / np.linalg.norm(m, axis=-1)
    angle = np.arccos(np.clip(cos, -1.0, 1.0)).reshape(shape)
    # Finite differences err by up to 7e-6 rad where the tangents nearly vanish (k -> 1).
    assert (angle <= tilt + 1e-4).all()
    # Turned inside out (facing away from n): only where the height exceeds the curvature
    # radius, which the bound calls pi (measured: 666 samples of the offset, 309 of the ridges,
    # at the rim, spout tip and foot; none of the low fine ridges).
    folded = angle > np.pi / 2
    assert (tilt[folded] == np.pi).all()
    assert folded.any() == (name in ("offset", "ridges"))


@pytest.mark.parametrize("camera", ["front", "ortho", "close"])
def test_a_height_beyond_the_curvature_radius_is_planned_where_it_shows(camera):
    """A constant height of 0.2 (an offset surface) is wider than the teapot's tightest curves
    (rim, spout tip, the body's foot): the offset folds over there and faces the camera where the
    teapot itself faces away; close to the camera it also carries points into the frame and
    turns them towards the camera.  Every sample the measurement sees lies in a cell the plan
    calls visible, within the tolerance.  Measured (0.5 px, 20,000 triangles; close: 1 px, 60,000): max
    0.29 px front, 0.35 ortho, 0.26 close; with the normal's tilt bounded by the pattern's slopes alone,
    cells under the body's foot were planned as hidden, at 4x the tolerance, and erred by up to
    1.07 px; with the projection read at p instead of within reach of p^, close cells of the lid
    were."""
    offset = height.HeightSettings(pattern="EXPRESSION", expression="1", amplitude=0.2)
    # close: 12 mm, 2 units from the lid, where 0.2 carries a point 10% of the distance.
    cam = look_at((1.6, -1.3, 1.5), (0.0, 0.0, 1.2), lens_mm=12.0) if camera == "close" else CAMERAS[camera]
    tol = 1.0 if camera == "close" else 0.5  # (the close plan at 1 px: 1.6 million triangles)
    plan = planner.plan(offset, cam, tolerance_px=tol)
    # (most of the close plan's triangles are off screen: 60,000 of them give 1,564 samples)
    err, patch, uv = twin_error.screen_errors(offset, cam, plan.topology(), plan.patches,
                                              max_triangles=60000 if camera == "close" else 20000, where=True)
    assert len(err) > 1000
    cells = cell_of(plan, patch, uv)
    assert plan.visible[cells].all()
    assert err.max() <= tol, err.max()


@pytest.mark.parametrize("pattern", ["constant", "waves"])
def test_the_faded_heights_bounds_hold_in_every_cell(pattern):
    """|h|, |h_a|, |h_ab| <= faded_height_bounds at 13 x 13 points of every cell, h = w d with
    the pole fade w (width 0.1) at the lid's knob and the bottom's centre; the derivatives by
    central differences of height.evaluate's gradient.  A constant d makes the bound tight where
    the fade bends most (h_vv = amplitude w'', up to 6 / 0.1^2: measured 0.93 of the bound, h_v
    0.95, the pattern margin's 1/1.05); Waves: 0.95 for each (its own slopes and bends peak away
    from the poles; the product rule's cross terms are not reached)."""
    from analytic_bump.core import teapot

    settings = height.HeightSettings(pattern="EXPRESSION", expression="1", amplitude=0.02, pole_fade=0.1) \
        if pattern == "constant" else height.HeightSettings(pattern="WAVES", amplitude=0.02, pole_fade=0.1,
                                                             params={"waves_x": 1.0, "waves_y": 1.0})
    t = np.concatenate([np.linspace(0.0, 1.0, 11), [0.004, 0.996]])  # and next to the poles, where w'' peaks
    n = len(t)
    cell_patch = planner.cells(tuple(range(32)), planner.SPLIT)[0]
    k, u, v = planner.cell_points(tuple(range(32)), planner.SPLIT, t)
    uv = np.stack([u, v], axis=-1)
    axes = np.array([teapot.pole_axis(int(p)) for p in cell_patch])
    pole = np.repeat(axes, n * n, axis=0)
    step = 1e-6
    h, gu, gv = height.evaluate(settings, uv, pole)
    _, gu_e, gv_e = height.evaluate(settings, uv + (step, 0.0), pole)
    _, gu_w, gv_w = height.evaluate(settings, uv - (step, 0.0), pole)
    _, gu_n, gv_n = height.evaluate(settings, uv + (0.0, step), pole)
    _, gu_s, gv_s = height.evaluate(settings, uv - (0.0, step), pole)
    got = {"h": h, "u": gu, "v": gv, "uu": (gu_e - gu_w) / (2 * step), "vv": (gv_n - gv_s) / (2 * step),
           "uv": (gu_n - gu_s) / (2 * step)}
    bound = planner.faded_height_bounds(settings, axes)
    ratio = {}
    for key, values in got.items():
        b = np.broadcast_to(np.asarray(bound[key], dtype=np.float64).reshape(-1, 1), (len(cell_patch), n * n))
        ok = np.isfinite(values).reshape(b.shape)  # (a step past the patch's edge may leave B)
        ratio[key] = float((np.abs(values).reshape(b.shape)[ok] / np.maximum(b[ok], 1e-300)).max())
        assert ratio[key] <= 1 + 1e-4, (key, ratio[key])
    if pattern == "constant":
        assert ratio["vv"] > 0.9 and ratio["v"] > 0.9  # the fade's own bends, nearly reached


@pytest.mark.parametrize("kind", ["PERSP", "ORTHO"])
def test_projection_factors_bound_the_projection_within_the_reach(kind):
    """|D pi| <= c1, |D pi d| <= cn and |D^2 pi (v, v)| <= c2 at points up to ``reach`` from
    each given point, D pi by finite differences of Camera.project (a close camera: points 1 to
    4 units away, reach 0.3)."""
    rng = np.random.default_rng(5)
    cam = look_at((2.4, -1.8, 1.6), (0.0, 0.0, 1.2), kind=kind, lens_mm=18.0, ortho_scale=4.0)
    from analytic_bump.core import teapot

    k = rng.integers(0, 32, 400)
    d = teapot.evaluate_points(k, rng.random(400), rng.random(400))
    world, normal = d["position"], d["normal"]
    W = cam.world_to_camera
    cam_pts = world @ W[:3, :3].T + W[:3, 3]
    keep = -cam_pts[:, 2] > 0.5
    world, normal, cam_pts = world[keep], normal[keep], cam_pts[keep]
    reach = 0.3
    c1, c2, cn = planner.projection_factors(cam, cam_pts, normal @ W[:3, :3].T, reach)
    step = 1e-5

    def screen(q):
        x, y, _ = cam.project(q)
        return np.stack([x, y], axis=-1)

    for _ in range(4):
        offset = rng.normal(size=world.shape)
        offset *= reach * rng.random((len(world), 1)) / np.linalg.norm(offset, axis=-1, keepdims=True)
        q = world + offset
        J = np.stack([(screen(q + step * e) - screen(q - step * e)) / (2 * step) for e in np.eye(3)], axis=-1)
        assert (np.linalg.norm(J, ord=2, axis=(1, 2)) <= c1 * (1 + 1e-6)).all()
        assert (np.linalg.norm(np.einsum("tij,tj->ti", J, normal), axis=-1) <= cn * (1 + 1e-6) + 1e-9).all()
        v = rng.normal(size=world.shape)
        v /= np.linalg.norm(v, axis=-1, keepdims=True)
        h = 1e-3
        second = (screen(q + h * v) - 2 * screen(q) + screen(q - h * v)) / h ** 2
        assert (np.linalg.norm(second, axis=-1) <= c2 * (1 + 1e-3) + 1e-6).all()


def test_the_measured_plan_is_calibrated_and_smaller_than_the_uniform_twin_within_the_tolerance():
    """plan(measure=True, verify_triangles=...) plans to the tolerance instead of the a-priori
    bound: its twin's measured p99 lies between 0.4 and 1 tolerance, its max within 2, and it has
    fewer triangles than the smallest uniform twin whose p99 is within the tolerance, and far
    fewer than the a-priori plan.  Measured (640 x 360, 12 units, 1 px, seed 1, 8,000
    triangles): p99 0.84, max 1.27 px, 39,816 triangles against uniform 40's 102,080 (p99 0.90:
    2.56x) and the a-priori plan's 326,944 (8.2x)."""
    cam = look_at(elevated(12.0), width=640, height=360)
    tol = 1.0
    plan = planner.plan(SETTINGS, cam, tolerance_px=tol, measure=True, verify_triangles=4096)
    err = twin_error.screen_errors(SETTINGS, cam, plan.topology(), plan.patches, max_triangles=8000, seed=1)
    p99 = np.percentile(err, 99)
    assert 0.4 * tol <= p99 <= tol, p99
    assert err.max() <= 2 * tol, err.max()  # measured 1.27
    assert plan.measured["samples"] > 1000 and plan.measured["p99_px"] <= tol
    uniform = next(u for u in (planner.uniform(n) for n in (24, 28, 32, 40, 48))
                   if np.percentile(twin_error.screen_errors(SETTINGS, cam, u.topology(quads=True), u.patches,
                                                             max_triangles=8000, seed=1), 99) <= tol)
    assert uniform.triangles >= 2.2 * plan.triangles, (uniform.triangles, plan.triangles)  # measured 2.56x
    assert planner.plan(SETTINGS, cam, tolerance_px=tol).triangles >= 6 * plan.triangles  # measured 8.2x


def test_cycles_dice_count_follows_its_rule():
    """Cycles' rule (each base quad's sides split into segments of the dicing rate on screen,
    4x off screen, two triangles per diced quad), counted independently for one patch with a
    loop over its 16 x 16 base quads; and a camera so far away that every side is under a pixel
    dices each base quad once."""
    from analytic_bump.core import teapot

    cam = CAMERAS["front"]
    r, k = 16, 5
    t = np.linspace(0.0, 1.0, r + 1)
    total = 0
    for j in range(r):
        for i in range(r):
            corners = [(t[i], t[j]), (t[i + 1], t[j]), (t[i + 1], t[j + 1]), (t[i], t[j + 1])]
            p = teapot.evaluate_points(np.full(4, k), np.array([c[0] for c in corners]),
                                       np.array([c[1] for c in corners]))["position"]
            x, y, z = cam.project(p)
            seen = any(0 <= a <= cam.width and 0 <= b <= cam.height and d > cam.clip_start for a, b, d in zip(x, y, z))
            rate = 1.0 if seen else 4.0
            side = [math.hypot(x[(s + 1) % 4] - x[s], y[(s + 1) % 4] - y[s]) for s in range(4)]
            total += 2 * max(1, math.ceil(max(side[0], side[2]) / rate)) * max(1, math.ceil(max(side[1], side[3]) / rate))
    assert planner.cycles_dice_count(cam, patches=[k]) == total
    assert planner.cycles_dice_count(CAMERAS["very_far"]) == 2 * 16 * 16 * 32
