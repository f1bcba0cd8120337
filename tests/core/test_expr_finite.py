"""Expressions that are not finite are refused when parsed or validated, saying why and where,
without numpy warnings (docs/settings.md)."""

import warnings

import numpy as np
import pytest

from analytic_bump.core import height
from analytic_bump.core.expr.parse import ExpressionError, parse_expression


@pytest.mark.parametrize("text, message, column", [
    ("1/0", "division by zero", 3),
    ("x/0", "division by zero", 3),
    ("sin(x)/(1-1)", "division by zero: '1-1' is 0", 9),
    ("x//0", "division by zero", 4),
    ("x % 0", "division by zero", 5),
    ("mod(x, 0)", "division by zero", 8),
    ("sqrt(-1)", "sqrt of a negative number (-1)", 1),
    ("x + sqrt(1-2)", "sqrt of a negative number: '1-2' is -1", 5),
    ("pow(0, -1)", "0 to the power -1 is not finite", 1),
    ("0**-2", "0 to the power -2 is not finite", 1),
    ("(-2)**0.5", "non-integer power 0.5", 1),
])
def test_constant_non_finite_parts_are_refused_at_parse_time(text, message, column):
    with pytest.raises(ExpressionError) as info:
        parse_expression(text)
    assert message in str(info.value) and info.value.column == column, str(info.value)
    assert f"column {column}" in str(info.value)


@pytest.mark.parametrize("text, where", [
    ("pow(x, -1)", "(0, 0)"),
    ("x**-2 + y", "(0, 0)"),
    ("pow(x - 0.5, -1)", "(0.5, 0)"),
    ("0.1*pow(y - 1, -3)", "(0, 1)"),  # the far edge of B is sampled exactly
    ("exp(1000*x)", "(x, y) = ("),
])
def test_expressions_not_finite_on_B_are_refused_saying_where(text, where):
    hs = height.HeightSettings(pattern="EXPRESSION", expression=text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy RuntimeWarning reaches the console
        with pytest.raises(ExpressionError, match="not finite on B") as info:
            hs.validate()
    assert where in str(info.value), str(info.value)


def test_the_sampled_grid_is_where_B_is():
    """pow(x - 2, -1) is finite on [0, 1]² but not on B = [0, 4] x [0, 1]."""
    height.HeightSettings(pattern="EXPRESSION", expression="0.01*pow(x - 2, -1)").validate()
    hs = height.HeightSettings(pattern="EXPRESSION", expression="0.01*pow(x - 2, -1)", period_max=(4.0, 1.0))
    with pytest.raises(ExpressionError, match=r"at \(x, y\) = \(2, 0\)"):
        hs.validate()


@pytest.mark.parametrize("text", ["sqrt(x)", "1/(x - 0.5)", "x/2", "pow(y, 0.5)", "abs(x - 0.5)**0.5",
                                  "0.5*sin(2*pi*x)*cos(2*pi*y)", "sqrt(2)*x"])
def test_finite_expressions_still_pass(text):
    hs = height.HeightSettings(pattern="EXPRESSION", expression=text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hs.validate()
    h, gu, gv = height.evaluate(hs, np.array([[0.3, 0.7]]))
    assert np.isfinite([h, gu, gv]).all()
