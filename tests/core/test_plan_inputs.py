"""``core.plan_inputs``: which of an adaptive twin's plan inputs differ, in the panel's words,
on hand-made records (what the Blender side records is checked in
tests/blender/test_adaptive_twin.py)."""

import json

from analytic_bump.core import plan_inputs

RECORD = {
    "frame": [1920, 1080, 1.0, 1.0],
    "teapot": {"size": 1.0, "parts": ["body", "lid"]},
    "height": {"pattern": "WAVES", "amplitude": 0.02, "matrix": (6.0, 0.0, 0.0, 6.0), "params": {"waves_x": 1.0}},
    "camera": {"matrix": [1.0, 0.0, 0.0, 7.3] + [0.0] * 12, "type": "PERSP", "lens": 50.0},
    "twin": [1.0] + [0.0] * 15,
}


def changed(**edits):
    current = json.loads(json.dumps(RECORD))  # as read back from the custom property: tuples are lists
    for key, edit in edits.items():
        edit(current[key]) if callable(edit) else current.__setitem__(key, edit)
    return plan_inputs.differences(RECORD, current)


def test_nothing_changed_through_json_and_within_the_tolerance():
    assert changed() == []
    assert changed(twin=[1.0 + 1e-9] + [1e-9] * 15) == []  # float32 rounding of a recomputed matrix is ~1e-7 relative


def test_each_input_is_named_when_it_changes_and_in_one_order():
    assert changed(frame=[960, 540, 1.0, 1.0]) == ["the render size changed"]
    assert changed(camera=lambda c: c["matrix"].__setitem__(3, 7.4)) == ["the camera moved or changed"]
    assert changed(camera=lambda c: c.__setitem__("type", "ORTHO")) == ["the camera moved or changed"]
    assert changed(height=lambda h: h["params"].__setitem__("waves_x", 2.0)) == ["the height settings changed"]
    assert changed(height=lambda h: h.__setitem__("pattern", "SCALES")) == ["the height settings changed"]
    assert changed(teapot=lambda t: t.__setitem__("parts", ["body"])) == ["the teapot's size or parts changed"]
    assert changed(twin=[2.0] + [0.0] * 15, frame=[1, 1, 1.0, 1.0]) == ["the render size changed", "the twin moved"]


def test_an_input_gone_counts_as_changed_one_not_recorded_is_not_compared():
    current = dict(RECORD)
    del current["camera"]  # the scene lost its camera
    assert plan_inputs.differences(RECORD, current) == ["the scene has no camera now"]
    del current["teapot"]  # not a teapot's mesh any more: as changed
    assert plan_inputs.differences(RECORD, current) == ["the scene has no camera now", "the teapot's size or parts changed"]
    older = {k: v for k, v in RECORD.items() if k != "height"}  # recorded with fewer inputs
    assert plan_inputs.differences(older, {**RECORD, "height": {"pattern": "ROUGH"}}) == []


def test_same_tells_kinds_apart():
    assert plan_inputs.same([1, 2.0], (1.0, 2))
    assert not plan_inputs.same([1, 2], [1, 2, 3])
    assert not plan_inputs.same({"a": 1}, {"a": 1, "b": 2})
    assert not plan_inputs.same(True, 1)  # a flag is not a number
    assert not plan_inputs.same("1", 1)
    assert not plan_inputs.same(float("nan"), float("nan"))  # a NaN recorded is never "as planned"
    assert plan_inputs.same(None, None) and not plan_inputs.same(None, 0.0)
