"""The seam report: the jump of d∘q across shared patch edges and across B's edges."""

import numpy as np

from analytic_bump.core import height, seams, teapot


def test_shared_edges_are_found_and_coincide():
    edges = teapot.shared_edges()
    assert len(edges) == 52
    t = np.linspace(0, 1, 17)
    P = teapot.patches()
    from analytic_bump.core import bezier

    for ka, ea, kb, eb, rev in edges:
        a = teapot.edge_uv(ea, t)
        b = teapot.edge_uv(eb, t[::-1] if rev else t)
        pa = bezier.evaluate(P[ka], a[:, 0], a[:, 1])["position"]
        pb = bezier.evaluate(P[kb], b[:, 0], b[:, 1])["position"]
        assert np.abs(pa - pb).max() < 1e-12


def test_a_pattern_that_joins_reports_closed_seams():
    r = seams.seam_report(height.HeightSettings(pattern="DIMPLES", amplitude=0.01))
    assert r.open_seams(1e-9) == 0 and r.max_seam_jump < 1e-12
    assert r.period_jump_x < 1e-12 and r.period_jump_y < 1e-12


# Odd in x: opens where the bottom meets the body (u reversed); what Waves was before it used cos.
ODD_WAVES = dict(pattern="EXPRESSION", expression="sin(2*pi*4*x)")


def test_the_bottom_runs_against_the_body_so_odd_waves_open_there():
    """The bottom patches meet the body with reversed u, so sin(2 pi 4 x) jumps by 2 A there."""
    amp = 0.01
    r = seams.seam_report(height.HeightSettings(amplitude=amp, **ODD_WAVES))
    assert r.open_seams(1e-6) == 4
    w = r.worst
    assert {w.patch_a, w.patch_b} & {28, 29, 30, 31}
    assert abs(r.max_seam_jump - 2 * amp) < 1e-3 * amp
    assert "4 open" in r.lines()[0]


def test_a_non_integer_matrix_opens_more_seams():
    closed = seams.seam_report(height.HeightSettings(pattern="ROUGH", matrix=(1, 0, 0, 1)))
    opened = seams.seam_report(height.HeightSettings(pattern="ROUGH", matrix=(1.5, 0, 0, 1)))
    assert opened.open_seams(1e-6) > closed.open_seams(1e-6)
    # Worst first, and the largest jump is the worst seam's.
    jumps = [s.max_jump for s in opened.seams]
    assert jumps == sorted(jumps, reverse=True) and len(set(jumps)) > 1
    assert opened.max_seam_jump == max(jumps) == opened.worst.max_jump


def test_the_largest_jump_is_the_worst_seams():
    """(The teapot's symmetry makes the first seams of a report tie, so a report of two.)"""
    a, b = seams.SeamJump(4, "u1", 5, "u0", 0.3), seams.SeamJump(0, "v1", 4, "v0", 0.1)
    report = seams.SeamReport((a, b), 0.0, 0.0, 0.01)
    assert report.max_seam_jump == 0.3 and report.worst is a
    assert seams.SeamReport((), 0.0, 0.0, 0.01).max_seam_jump == 0.0


def test_jumps_scale_with_the_amplitude():
    a = seams.seam_report(height.HeightSettings(amplitude=0.01, **ODD_WAVES)).max_seam_jump
    b = seams.seam_report(height.HeightSettings(amplitude=0.03, **ODD_WAVES)).max_seam_jump
    assert a > 0.01 and np.isclose(b, 3 * a)


def test_the_default_settings_join_at_every_seam():
    """A fresh material (HeightSettings(), the add-on's defaults) joins across all 52 shared
    edges, and so does Waves for any whole wave counts, Cross, Sharpness and diagonal integer L:
    cos is even, and the bottom meets the body mirrored (measured: largest jump 1e-17)."""
    assert seams.seam_report(height.HeightSettings()).open_seams(1e-12) == 0
    for params in ({"waves_x": 3, "waves_y": 2, "cross": 0.5},
                   {"waves_x": -5, "waves_y": 7, "cross": 0.3, "sharpness": 0.9}):
        for matrix in ((1, 0, 0, 1), (3, 0, 0, 2)):
            r = seams.seam_report(height.HeightSettings(pattern="WAVES", amplitude=0.05, params=params, matrix=matrix))
            assert r.max_seam_jump < 1e-12, (params, matrix, r.lines())
