"""The safe expression parser (core.expr.parse): what it accepts (checked numerically against
numpy) and what it rejects, each with its message."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analytic_bump.core.expr import graph as g
from analytic_bump.core.expr.numpy_eval import evaluate
from analytic_bump.core.expr.parse import (
    MAX_DEPTH, MAX_LENGTH, MAX_NODES, ExpressionError, parse_expression, parse_parameters,
)

rng = np.random.default_rng(5)
X = rng.uniform(-2, 2, 500)
Y = rng.uniform(-2, 2, 500)
K, A = 1.7, -0.3


def _fmod(a, b):
    return a - b * np.floor(a / b)


def _smooth(e0, e1, t):
    t = np.clip((t - e0) / (e1 - e0), 0, 1)
    return t * t * (3 - 2 * t)


ACCEPTED = [
    ("sin(2*pi*x)*cos(tau*y)", lambda x, y: np.sin(2 * np.pi * x) * np.cos(2 * np.pi * y)),
    ("-x**2 + 3*y - e", lambda x, y: -x ** 2 + 3 * y - np.e),
    ("2**-1 * x", lambda x, y: 0.5 * x),
    ("x ** 3 / 4 - +y", lambda x, y: x ** 3 / 4 - y),
    ("exp(-(x*x + y*y))", lambda x, y: np.exp(-(x * x + y * y))),
    ("sqrt(abs(x)) + sign(y)", lambda x, y: np.sqrt(np.abs(x)) + np.sign(y)),
    ("floor(3*x) + fract(y)", lambda x, y: np.floor(3 * x) + y - np.floor(y)),
    ("min(x, y, 0.5) + max(x, y)", lambda x, y: np.minimum(np.minimum(x, y), 0.5) + np.maximum(x, y)),
    ("clamp(x, -0.5, 0.25) + clamp(y)", lambda x, y: np.clip(x, -0.5, 0.25) + np.clip(y, 0, 1)),
    ("mix(x, y, 0.25)", lambda x, y: x + (y - x) * 0.25),
    ("smoothstep(-1, 1, x*y)", lambda x, y: _smooth(-1, 1, x * y)),
    ("pow(x, 2) + pow(abs(y), 0.5)", lambda x, y: x ** 2 + np.abs(y) ** 0.5),
    ("mod(x, 0.3) + x % 0.7 + y // 0.5", lambda x, y: _fmod(x, 0.3) + _fmod(x, 0.7) + np.floor(y / 0.5)),
    ("k*x + a*y", lambda x, y: K * x + A * y),
    ("2 ** x", lambda x, y: 2.0 ** x),
    ("e ** (k*y)", lambda x, y: np.exp(K * y)),
    ("x / (y - y + 1)", lambda x, y: x),  # a divisor the parser cannot fold is not refused
    ("(x\n + y)", lambda x, y: x + y),  # a newline inside the text
    ("1_000 * 0x10 * x", lambda x, y: 16000 * x),
    ("0.5", lambda x, y: 0.5 + 0 * x),
    ("x" + " + x" * 300, lambda x, y: 301 * x),  # a long flat sum needs no recursion
]


@pytest.mark.parametrize("text,ref", ACCEPTED, ids=[t[:30] for t, _ in ACCEPTED])
def test_accepted_expressions_evaluate_like_numpy(text, ref):
    node = parse_expression(text, ["k", "a"])
    (got,) = evaluate([node], dict(x=X, y=Y, k=K, a=A))
    with np.errstate(all="ignore"):
        np.testing.assert_allclose(got, ref(X, Y), rtol=1e-12, atol=1e-12)


def test_result_is_a_graph_in_x_y_and_parameters():
    node = parse_expression("sin(x) * k", ["k"])
    assert g.variables([node]) == {"x", "k"}
    assert parse_expression(" sin( x ) *k ", ["k"]) is node  # hash-consed: same text, same node
    assert parse_expression("pi") is g.const(math.pi)


REJECTED = [
    ("x / 0", "division by zero (at column 5)"),  # Blender's divide would make it 0: a mistake, refused
    ("x.real", "attribute access"),
    ("__import__('os').system('ls')", "attribute access"),
    ("__import__('os')", "unknown function '__import__'"),
    ("open('f')", "unknown function 'open'; allowed functions: abs, clamp"),
    ("tan(x)", "unknown function 'tan'"),
    ("(lambda: 1)()", "only the named functions can be called"),
    ("lambda t: t", "lambda is not allowed"),
    ("[t for t in x]", "comprehensions are not allowed"),
    ("sum(t for t in (x, y))", "unknown function 'sum'"),
    ("min(t for t in (x, y))", "comprehensions are not allowed"),
    ("'abc'", "strings are not allowed"),
    ("f'{x}'", "strings are not allowed"),
    ("b'1'", "strings are not allowed"),
    ("x[0]", "subscripts"),
    ("clamp(x, lo=0, hi=1)", "keyword arguments are not allowed"),
    ("min(*x)", "unpacking is not allowed"),
    ("1e999", "the number 1e999 is not finite"),
    ("1e300 * 1e300 * x", "not a finite number"),
    ("exp(1000) + x", "not a finite number"),
    ("10 ** 400", "not a finite number"),
    ("(" * 500 + "x" + ")" * 500, "nested too deeply"),
    ("-" * 5000 + "x", "nested too deeply"),
    ("sin(" * 70 + "x" + ")" * 70, "nested too deeply"),
    ("x" + "**x" * 100, "nested too deeply"),
    ("x" + "+x" * 1500, "too large"),
    ("x" * (MAX_LENGTH + 1), "too long"),
    ("z + 1", "unknown name 'z': give it a value in Parameters (e.g. z=1); allowed names: x, y, k, pi, tau, e"),
    ("sin", "'sin' is a function"),
    ("x +* y", "syntax error"),
    ("sin(x", "syntax error"),
    ("", "empty"),
    ("   ", "empty"),
    ("x ** y", "exponent of '**' must be a constant"),
    ("pow(x, k)", "exponent of pow() must be a constant"),
    ("(-2) ** x", "exponent of '**' must be a constant"),
    ("sin(x, y)", "sin() got 2 arguments; write sin(a)"),
    ("min(x)", "min() got 1 argument"),
    ("smoothstep(0, 1)", "smoothstep() got 2 arguments"),
    ("x < y", "comparisons are not supported"),
    ("x if y else 1", "is not supported"),
    ("x and y", "'and'/'or' are not supported"),
    ("True + x", "True is not a number"),
    ("None", "None is not a number"),
    ("1j * x", "complex numbers are not allowed"),
    ("x @ y", "the operator '@' is not supported"),
    ("~x", "the operator '~' is not supported"),
    ("x, y", "tuples are not allowed"),
    ("{x: 1}", "dicts are not allowed"),
    ("(t := x)", "assignment"),
    ("k(x)", "'k' is not a function"),
    ("x\x00", "NUL"),
]


@pytest.mark.parametrize("text,message", REJECTED, ids=[t[:30] for t, _ in REJECTED])
def test_rejections_name_the_problem(text, message):
    with pytest.raises(ExpressionError) as info:
        parse_expression(text, ["k"])
    assert message in str(info.value), str(info.value)
    assert isinstance(info.value, ValueError)


def test_messages_give_the_column():
    with pytest.raises(ExpressionError) as info:
        parse_expression("sin(x) + foo(y)")
    assert info.value.column == 10 and "column 10" in str(info.value)
    with pytest.raises(ExpressionError) as info:
        parse_expression("x + + * y")
    assert info.value.column is not None and "column" in str(info.value)


def test_limits_are_what_the_module_says():
    assert MAX_DEPTH == 64 and MAX_NODES == 2000
    parse_expression("(" * MAX_DEPTH + "x" + ")" * MAX_DEPTH)  # at the limit: fine
    parse_expression("sin(" * 60 + "x" + ")" * 60)


def test_reserved_parameter_names_are_refused_by_the_parser():
    for bad in ("x", "pi", "sin", "1k", ""):
        with pytest.raises(ExpressionError):
            parse_expression("x", [bad])


# -- parameter strings ----------------------------------------------------------------------

def test_parse_parameters():
    assert parse_parameters("k=3, a=0.5") == {"k": 3.0, "a": 0.5}
    assert parse_parameters("  ") == {}
    assert parse_parameters("") == {}
    assert parse_parameters(None) == {}
    got = parse_parameters("w = 2*pi/3; depth=-1e-3\n n = min(4, 5),")
    assert got == {"w": 2 * math.pi / 3, "depth": -1e-3, "n": 4.0}
    assert list(parse_parameters("b=1, a=2")) == ["b", "a"]  # order kept


PARAM_ERRORS = [
    ("k", "needs a value"),
    ("k=3, a", "'a' (at column 6) needs a value"),
    ("1k=3", "bad parameter name '1k'"),
    ("k-1=3", "bad parameter name"),
    ("=3", "bad parameter name ''"),
    ("x=1", "reserved"),
    ("pi=3", "reserved"),
    ("sin=2", "reserved"),
    ("lambda=2", "Python keyword"),
    ("k=1, k=2", "'k' is given twice"),
    ("k=1e999", "parameter 'k': the number 1e999 is not finite"),
    ("k=x+1", "parameter 'k': 'x' is not allowed here"),
    ("k=a", "unknown name 'a'"),
    ("k=", "parameter 'k': the value of 'k' is empty"),
    ("k=3 4", "syntax error"),
    ("k='s'", "strings are not allowed"),
    (", ".join(f"p{i}=1" for i in range(17)), "too many parameters"),
]


@pytest.mark.parametrize("text,message", PARAM_ERRORS, ids=[t[:20] for t, _ in PARAM_ERRORS])
def test_parse_parameters_errors(text, message):
    with pytest.raises(ExpressionError) as info:
        parse_parameters(text)
    assert message in str(info.value), str(info.value)
