"""core.options: the one table of ranges the settings, the operators and the scripts check
against (docs/settings.md)."""

import math

import numpy as np
import pytest

from analytic_bump.core import height, options


@pytest.mark.parametrize("name, value, message", [
    ("amplitude", math.nan, "Amplitude must be a finite number, got nan"),
    ("amplitude", math.inf, "Amplitude must be a finite number, got inf"),
    ("amplitude", 3.4028234663852886e38, "must be a finite number, got inf"),  # Blender's stored inf
    ("amplitude", 10.5, "Amplitude = 10.5 is outside [-10, 10]"),
    ("shear", -1001.0, "Shear = -1001 is outside [-1000, 1000]"),
    ("matrix", (1, 0, 0), "Matrix L must be 4 numbers, got 3"),
    ("matrix", (1, 0, "a", 1), "Matrix L[2] must be a number"),
    ("scale", (1.0, -math.inf), "Scale[1] must be a finite number"),
    ("pole_fade", -0.01, "Pole Fade = -0.01 is outside [0, 1]"),
    ("scales_rows", 2.5, "Scales Rows must be a whole number"),
    ("scales_rows", 1, "Scales Rows = 1 is outside [2, 256]"),
])
def test_refused_with_a_message(name, value, message):
    with pytest.raises(ValueError, match=None) as info:
        options.check(name, value)
    assert message in str(info.value), str(info.value)


def test_accepted_values_come_back_as_numbers():
    assert options.check("amplitude", -10) == -10.0
    assert options.check("matrix", (1, 2, 2, 4)) == (1.0, 2.0, 2.0, 4.0)
    assert options.check("scales_rows", 6.0) == 6 and isinstance(options.check("scales_rows", 6.0), int)
    assert options.check("not_a_setting", "anything") == "anything"


def test_the_ranges_are_the_validations():
    """The table's ranges are those core.height validates with (one set of numbers)."""
    assert options.OPTIONS["amplitude"].max == height.AMPLITUDE_LIMIT
    assert options.OPTIONS["matrix"].max == height.COORDINATE_LIMIT
    for option in options.param_options():
        assert option.name in options.OPTIONS


def test_mapping_is_checked_on_the_L_it_makes():
    su, sv, r, k = 3.0, -2.0, 0.4, 0.75
    rot = np.array([[math.cos(r), -math.sin(r)], [math.sin(r), math.cos(r)]])
    want = (rot @ np.array([[1.0, k], [0.0, 1.0]]) @ np.diag([su, sv])).ravel()
    np.testing.assert_allclose(options.check_mapping((su, sv), r, k), want, rtol=0, atol=1e-14)
    with pytest.raises(ValueError, match=r"Scale, Rotation and Shear would make L\[1\] = 18000, outside"):
        options.check_mapping((9e3, 9e3), 0.0, 2.0)
    with pytest.raises(ValueError, match="Rotation must be a finite number"):
        options.check_mapping(rotation=math.nan)


@pytest.mark.parametrize("size", [0.0, -1.0, math.nan, math.inf, 2e6])
def test_the_teapot_size_is_positive_and_bounded(size):
    with pytest.raises(ValueError, match="Size"):
        options.check_size(size)
    assert options.check_size(1e-6) == 1e-6


# -- the scripts' flags: declared and mapped onto the height settings here, once ----------------

def _height_flags(*argv, **kw):
    import argparse

    parser = argparse.ArgumentParser()
    options.add_height_flags(parser, **kw)
    return options.height_keywords(parser.parse_args(list(argv)))


def test_the_height_flags_map_onto_the_settings():
    from analytic_bump.core import patterns

    assert options.PATTERN_IDS == (*patterns.LIBRARY, "EXPRESSION")
    kw = _height_flags("--pattern", "scales", "--amplitude", "0.02", "--matrix", "1,0 0 2", "--offset", "0.5 0",
                       "--period-min", "0 0", "--period-max", "1 1", "--pole-fade", "0", "--param", "rows = 6")
    assert kw == {"pattern": "SCALES", "amplitude": 0.02, "matrix": (1.0, 0.0, 0.0, 2.0), "offset": (0.5, 0.0),
                  "period_min": (0.0, 0.0), "period_max": (1.0, 1.0), "pole_fade": 0.0, "params": {"rows": 6.0}}
    height.HeightSettings(**kw).validate()
    assert _height_flags() == {"pattern": None, "params": {}}  # nothing given: nothing set
    assert _height_flags(pattern_default="SCALES")["pattern"] == "SCALES"
    kw = _height_flags("--pattern", "EXPRESSION", "--expression", "k*x", "--expression-params", "k=2")
    assert kw["expression"] == "k*x" and kw["expression_params"] == "k=2"


@pytest.mark.parametrize("argv, message", [
    (("--pattern", "EXPRESSION"), "--pattern EXPRESSION needs --expression"),
    (("--pattern", "EXPRESSION", "--expression", "  "), "--pattern EXPRESSION needs --expression"),
    (("--param", "rows"), "--param expects NAME=VALUE, got 'rows'"),
    (("--param", "rows=nan"), "--param rows: expected a finite number, got 'nan'"),
    (("--param", "rows=six"), "--param rows: expected a number, got 'six'"),
])
def test_the_height_flags_refuse_with_one_line(argv, message):
    with pytest.raises(ValueError) as exc:
        _height_flags(*argv)
    assert str(exc.value) == message


def test_the_comparison_defaults_are_in_their_ranges():
    # what the operator, compare.run.Options and scripts/compare.py default to
    assert {o.name: o.default for o in options.COMPARISON_OPTIONS} == {
        "resolution": 32, "twin_resolution": 128, "width": 1536, "height": 320, "samples": 32}
    for option in options.COMPARISON_OPTIONS:
        assert option.check(option.default) == option.default
