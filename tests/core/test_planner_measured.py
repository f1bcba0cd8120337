"""core.planner's measured plan: the pattern's second differences it reads per cell and step,
and the verification's lattice samples, each checked against an independent measurement."""

import numpy as np
import pytest

from analytic_bump.core import height, planner, teapot, twin_error

from .test_planner import SETTINGS, look_at


def interpolation_error_per_step(settings):
    """The largest midpoint error along u per step (cells of a patch without a pole, aspect ratio
    1): the table's curvature times step^2 (the error is step^2 / 8 h_uu, and |D| = that)."""
    no_pole = [teapot.patch_set_or_teapot(None).pole_axes()[0]]
    table, _, _ = planner.pattern_second_differences(settings, 4, no_pole)
    steps = 0.25 * 0.5 ** np.arange(planner.SCALE_STEPS)
    k = np.arange(planner.SCALE_STEPS) * planner.STEPS_PER_OCTAVE
    ratio_one = int(np.flatnonzero(planner.RATIOS == 1.0)[0])
    return table[:, k, ratio_one, 0].max(axis=0) * steps ** 2


def test_a_crease_costs_its_gradient_jump_and_a_crest_its_curvature():
    """Halving a triangle's width quarters linear interpolation's error across a smooth crest
    and halves it across a crease (a gradient jump): the measured table says so at its finest
    steps, where a curvature bound would call the crease infinitely curved.  Measured: Waves
    3.99, Scales 1.91 (the last halving)."""
    smooth = interpolation_error_per_step(SETTINGS)
    crease = interpolation_error_per_step(height.HeightSettings(pattern="SCALES", amplitude=0.01,
                                                                matrix=(2.0, 0.0, 0.0, 2.0)))
    assert smooth[-2] / smooth[-1] == pytest.approx(4.0, rel=0.05)
    assert 1.6 < crease[-2] / crease[-1] < 2.4
    # Coarser never errs less (a step of whole periods sees no second difference itself).
    assert (np.diff(crease) <= 1e-15).all() and (np.diff(smooth) <= 1e-15).all()


def test_the_midpoint_error_is_the_difference_of_the_pattern_there():
    """The table's u entry at the finest step s is the largest |h(q) - (h(q - s/2) + h(q + s/2)) / 2|
    over the cell's points, times 8 / s^2: checked against a plain cosine's closed form,
    h = cos(2 pi 6 (u + v)) (Waves (1, 1), sharpness 0, L = 6 I), whose second difference along u
    is cos(theta) (1 - cos(6 pi s)), at most 1 - cos(6 pi s)."""
    cosine = height.HeightSettings(pattern="WAVES", amplitude=1.0, matrix=(6.0, 0.0, 0.0, 6.0),
                                   params={"waves_x": 1.0, "waves_y": 1.0, "sharpness": 0.0, "cross": 0.0})
    s = 0.25 * 0.5 ** (planner.SCALE_STEPS - 1)
    expected = 8 / s ** 2 * (1 - np.cos(6 * np.pi * s))
    measured = interpolation_error_per_step(cosine)[-1] / s ** 2
    # the cell's jittered points come within a few per cent of a crest (measured 0.998)
    assert 0.95 * expected <= measured <= 1.0001 * expected, (measured / expected)


def test_the_verification_measures_the_triangles_the_twin_is_built_from():
    """twin_error.lattice_errors (the plan's cells' lattice triangles, no twin built) agrees with
    screen_errors on the built twin (its own triangles, transition strips included).  Measured
    (960 x 540, whole pot, 1 px): p99 0.94 against the built twin's 0.86; with the other
    diagonal the lattice says 2.56."""
    cam = look_at((0.0, -11.4, 5.2), (0.0, 0.0, 1.2), width=960, height=540)
    plan = planner.plan(SETTINGS, cam, tolerance_px=1.0, measure=True)
    built = twin_error.screen_errors(SETTINGS, cam, plan.topology(), plan.patches, max_triangles=20000, seed=1)
    lattice, patch, uv = twin_error.lattice_errors(SETTINGS, cam, plan, triangles_=8192, seed=1)
    assert len(lattice) > 8000
    assert set(np.unique(patch)) <= set(plan.patches) and ((uv >= 0) & (uv <= 1)).all()
    ratio = np.percentile(lattice, 99) / np.percentile(built, 99)
    assert 0.8 <= ratio <= 1.25, ratio  # measured 1.10


def test_only_a_creased_pattern_reads_as_creased():
    """planner._crease_rows: a crease's measured curvature doubles with each halving of the step
    (Scales), a smooth crest's stays (a plain cosine): every row of the one, none of the other."""
    axis = [teapot.patch_set_or_teapot(None).pole_axes()[0]]
    cosine = height.HeightSettings(pattern="WAVES", amplitude=1.0, matrix=(6.0, 0.0, 0.0, 6.0),
                                   params={"waves_x": 1.0, "waves_y": 1.0, "sharpness": 0.0, "cross": 0.0})
    scales = height.HeightSettings(pattern="SCALES", amplitude=0.05, matrix=(2.0, 0.0, 0.0, 2.0))
    assert not planner._crease_rows(planner.pattern_second_differences(cosine, 4, axis)[0]).any()
    assert planner._crease_rows(planner.pattern_second_differences(scales, 4, axis)[0]).all()


@pytest.mark.slow
def test_a_creased_pattern_is_planned_to_the_p99_not_to_every_crease(monkeypatch):
    """Scales (a crease along every scale's rim), whole pot at 480 x 270, 1 px: the plan keeps
    the twin's p99 within the tolerance and its max within twice it, with far fewer triangles
    than holding every crease within the aim.  Measured: 1,107,971 triangles, p99 0.91, max
    1.48 px; every crease within the aim: 1,918,163 (0.58 times)."""
    settings = height.HeightSettings(pattern="SCALES", amplitude=0.05, matrix=(2.0, 0.0, 0.0, 2.0))
    cam = look_at((0.0, -11.4, 5.2), (0.0, 0.0, 1.2), width=480, height=270)
    plan = planner.plan(settings, cam, tolerance_px=1.0, measure=True, verify_triangles=planner.VERIFY_TRIANGLES)
    e = twin_error.screen_errors(settings, cam, plan.topology(), plan.patches, max_triangles=20000, seed=1)
    assert np.percentile(e, 99) <= 1.0 and e.max() <= 2.0, (np.percentile(e, 99), e.max())
    monkeypatch.setattr(planner, "CREASE_RATIO", np.inf)  # no row creases: every cell's max within AIM
    every_crease = planner.plan(settings, cam, tolerance_px=1.0, measure=True).triangles
    assert plan.triangles <= 0.75 * every_crease, (plan.triangles, every_crease)
