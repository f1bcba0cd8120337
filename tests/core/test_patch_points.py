"""core.bezier.evaluate_patch / core.teapot.evaluate_patch_points (the adaptive twin's fast
scattered evaluation): the same values as the per-point evaluator, derivatives matching finite
differences of the position, and the pole limit normals."""

import numpy as np

from analytic_bump.core import bezier, teapot


def test_evaluate_patch_matches_the_per_point_evaluator_and_finite_differences():
    rng = np.random.default_rng(3)
    for k in range(32):
        u, v = rng.random(200), rng.random(200)
        fast = bezier.evaluate_patch(teapot.patches()[k], u, v)
        ref = bezier.evaluate(teapot.patches()[k], u, v)
        for key in ref:
            assert np.abs(fast[key] - ref[key]).max() <= 1e-12 * teapot.size(), (k, key)
        h = 1e-6
        fu = (bezier.evaluate_patch(teapot.patches()[k], u + h, v)["position"]
              - bezier.evaluate_patch(teapot.patches()[k], u - h, v)["position"]) / (2 * h)
        fv = (bezier.evaluate_patch(teapot.patches()[k], u, v + h)["dp_du"]
              - bezier.evaluate_patch(teapot.patches()[k], u, v - h)["dp_du"]) / (2 * h)
        # central differences at h = 1e-6: measured errors up to 1.5e-10 of the teapot's size
        assert np.abs(fu - fast["dp_du"]).max() <= 2e-9 * teapot.size()
        assert np.abs(fv - fast["d2p_dudv"]).max() <= 2e-9 * teapot.size()


def test_patch_points_normals_match_including_poles():
    for k in range(32):
        t = np.linspace(0.0, 1.0, 17)
        u, v = np.meshgrid(t, t)
        u, v = u.ravel(), v.ravel()  # grid points: the collapsed edges included
        fast = teapot.evaluate_patch_points(k, u, v)["normal"]
        ref = teapot.evaluate_points(np.full(len(u), k), u, v)["normal"]
        assert np.isfinite(fast).all()
        assert np.abs(fast - ref).max() <= 1e-12, k
