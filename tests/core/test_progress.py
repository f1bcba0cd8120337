"""``core.progress``: a stage's own 0..1 reported as its part of the whole."""

import pytest

from analytic_bump.core import progress


def test_a_span_maps_its_stage_onto_its_part_and_clamps():
    seen = []
    report = progress.span(seen.append, 0.25, 0.75)
    for f in (0.0, 0.5, 1.0, 1.5, -1.0):
        report(f)
    assert seen == [0.25, 0.5, 0.75, 0.75, 0.25]


def test_stages_fill_the_whole_in_turn():
    seen = []
    first, second, third = progress.stages(seen.append, (0.5, 0.9, 1.0))
    first(0.5), first(1.0), second(0.5), third(1.0)
    assert seen == pytest.approx([0.25, 0.5, 0.7, 1.0], abs=1e-15)


def test_no_progress_to_report_to_gives_none():
    assert progress.span(None, 0.0, 1.0) is None
    assert progress.stages(None, (0.5, 1.0)) == [None, None]
