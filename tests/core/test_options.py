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
