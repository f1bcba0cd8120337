"""Fuzzing the expression parser (core.expr.parse) with hypothesis.

Properties, for any text: the parser returns a graph or raises ExpressionError (nothing else:
no SyntaxError, RecursionError, OverflowError, ...); it never compiles or evaluates code (eval,
exec and compile-to-bytecode are watched while it runs); it answers in bounded time.  For valid
random expressions built together with an independent float64 ``math`` evaluation, the numpy
value matches that evaluation and the symbolic gradient matches central finite differences
wherever the expression is smooth.

Bounded and reproducible: the "ab" hypothesis profile (tests/conftest.py) derandomizes and caps
the examples; ``HYPOTHESIS_PROFILE=explore`` runs many more, randomly.
"""

from __future__ import annotations

import builtins
import contextlib
import math
import time
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from analytic_bump.core.expr import diff
from analytic_bump.core.expr.numpy_eval import evaluate
from analytic_bump.core.expr.parse import MAX_DEPTH, ExpressionError, parse_expression, parse_parameters

PARAMETERS = ("k", "a")
K, A = 1.3, -0.7
# CPU seconds (time.process_time: other processes on a loaded machine do not count) for one
# call of the parser.  The largest input it accepts (8000 characters) takes ~20 ms; wall-clock
# time was seen at 5.8 s for a trivial one with 7 Blender runs beside it, hence CPU time.
SECONDS_PER_CALL = 5.0

# Examples per test and the seed come from the hypothesis profile (tests/conftest.py).
FUZZ = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


class ExecutedCode(AssertionError):
    pass


@contextlib.contextmanager
def no_code_execution():
    """eval/exec and compile() to bytecode raise while the parser runs; ast.parse (compile with
    PyCF_ONLY_AST) is what the parser is meant to use, and passes."""
    real_compile, real_eval, real_exec = builtins.compile, builtins.eval, builtins.exec

    def compile_(source, filename, mode, flags=0, *args, **kw):
        import ast

        if not flags & ast.PyCF_ONLY_AST:
            raise ExecutedCode(f"compile() to bytecode of {source!r}")
        return real_compile(source, filename, mode, flags, *args, **kw)

    def refuse(name):
        def f(*args, **kw):
            raise ExecutedCode(f"{name}{args!r}")
        return f

    builtins.compile, builtins.eval, builtins.exec = compile_, refuse("eval"), refuse("exec")
    try:
        yield
    finally:
        builtins.compile, builtins.eval, builtins.exec = real_compile, real_eval, real_exec


def parse_or_reject(text: str):
    """The graph, or None when the parser rejected the text with its own error."""
    t0 = time.process_time()
    try:
        # nothing on the console either: Python's SyntaxWarnings for odd literals stay inside
        with no_code_execution(), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                return parse_expression(text, PARAMETERS)
            finally:
                assert not caught, [str(w.message) for w in caught]
    except ExpressionError as err:
        assert str(err), "an ExpressionError without a message"
        return None
    finally:
        assert time.process_time() - t0 < SECONDS_PER_CALL, f"parser took too long on {text[:80]!r}"


# -- random token streams ------------------------------------------------------------------

NAMES = ["x", "y", "k", "a", "pi", "tau", "e", "sin", "cos", "exp", "sqrt", "abs", "sign", "floor",
         "fract", "min", "max", "clamp", "mix", "smoothstep", "pow", "mod", "z", "__import__", "os",
         "eval", "exec", "open", "globals", "__class__", "__builtins__", "lambda", "if", "else",
         "for", "in", "not", "and", "or", "is", "None", "True", "await", "yield", "import", "del",
         "print", "breakpoint", "π", "ｘ", "ℯ", "x_1", "_"]
NUMBERS = ["0", "1", "2", "0.5", ".5", "5.", "1e308", "1e309", "1e-308", "5e-324", "1e-400", "1e400",
           "9" * 400, "9" * 5000, "0x1F", "0o17", "0b101", "1_000", "1__0", "1j", "2.5j", "00",
           "07", "1e", "1.2.3", "0x", "inf", "nan", "-0.0", "4.9e-324", "1.7976931348623157e308"]
SYMBOLS = ["+", "-", "*", "/", "%", "//", "**", "@", "<<", ">>", "|", "&", "^", "~", "<", ">",
           "==", "!=", "<=", ">=", "=", ":=", "(", ")", "[", "]", "{", "}", ",", ".", ":", ";",
           "'", '"', "'''", "f'", "b'", "r'", "#", "\\", "\n", "\t", "\r", "\x0c", "...", "!",
           "$", "?", "`", "->", "*" * 3, "\u00a0", "\u2028", "\ufeff", "\U0001f375", "\x00", "\x7f"]

token = st.one_of(st.sampled_from(NAMES), st.sampled_from(NUMBERS), st.sampled_from(SYMBOLS),
                  st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.integers(min_value=-(10 ** 30), max_value=10 ** 30).map(str),
                  st.text(max_size=4))
token_stream = st.lists(token, max_size=40).flatmap(
    lambda toks: st.sampled_from(["", " "]).map(lambda sep: sep.join(toks)))


@FUZZ
@given(token_stream)
def test_random_token_streams_parse_or_are_rejected_cleanly(text):
    parse_or_reject(text)


@FUZZ
@given(st.text(max_size=200))
def test_arbitrary_unicode_parses_or_is_rejected_cleanly(text):
    parse_or_reject(text)


@FUZZ
@given(st.text(max_size=120))
def test_parameter_strings_parse_or_are_rejected_cleanly(text):
    t0 = time.process_time()
    try:
        with no_code_execution():
            values = parse_parameters(text)
    except ExpressionError:
        return
    finally:
        assert time.process_time() - t0 < SECONDS_PER_CALL
    assert all(math.isfinite(v) for v in values.values())


# -- deep nesting and extreme literals ------------------------------------------------------

NESTINGS = {
    "parentheses": ("(", "x", ")"),
    "brackets": ("[", "x", "]"),
    "braces": ("{", "x", "}"),
    "calls": ("sin(", "x", ")"),
    "unary minus": ("-", "x", ""),
    "unary plus": ("+", "x", ""),
    "not": ("not ", "x", ""),
    "invert": ("~", "x", ""),
    "powers": ("x**", "2", ""),
    "right sums": ("x+(", "y", ")"),
    "lambdas": ("lambda: ", "x", ""),
    "unclosed": ("(", "x", ""),
    "closers": ("", "x", ")"),
    "mixed": ("sin(-(", "x", "))"),
}


@FUZZ
@given(st.sampled_from(sorted(NESTINGS)), st.integers(min_value=1, max_value=4000))
def test_deep_nesting_parses_or_is_rejected_cleanly(kind, depth):
    head, leaf, tail = NESTINGS[kind]
    node = parse_or_reject(head * depth + leaf + tail * depth)
    levels = 2 if kind == "mixed" else 1  # syntax levels per repetition: sin( -( is two
    if kind in ("parentheses", "calls", "mixed", "right sums") and depth * levels <= MAX_DEPTH // 2:
        assert node is not None, (kind, depth)  # shallow valid nesting is accepted


@pytest.mark.parametrize("depth", [1, 31, 32, 33, 63, 64, 65, 200, 999, 1001, 2500, 4000])
@pytest.mark.parametrize("kind", sorted(NESTINGS))
def test_nesting_at_the_limits_parses_or_is_rejected_cleanly(kind, depth):
    """The depths at the parser's limit (MAX_DEPTH), at Python's recursion limit (~1000) and
    past what CPython's own parser takes, for every kind of nesting."""
    test_deep_nesting_parses_or_is_rejected_cleanly.hypothesis.inner_test(kind, depth)


@FUZZ
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_finite_literals_keep_their_value(v):
    text = repr(v)
    node = parse_or_reject(text)
    assert node is not None, text
    (got,) = evaluate([node], dict(x=0.0, y=0.0, k=K, a=A))
    assert got == v or (v == 0 and got == 0)


@FUZZ
@given(st.sampled_from(["1e999", "-1e999", "9" * 400 + ".0", "1e308*10", "1e308+1e308", "2**10000",
                        "exp(1000)", "1/0*1e400", "10**400", "pow(10, 400)", "-(2.0**1024)",
                        "1e-400", "5e-324/2", "(-1)**0.5", "0**-1"]),
       st.sampled_from(["{}", "x*{}", "{}+y", "sin({})"]))
def test_huge_and_tiny_literals_are_finite_or_rejected(literal, template):
    node = parse_or_reject(template.format(literal))
    if node is not None and "x" not in template and "y" not in template:
        # a constant expression is folded at parse time: finite, or rejected with a message
        # (x*1e308*10 is a valid expression that overflows for x != 0, as exp(1000*x) does)
        (got,) = evaluate([node], dict(x=0.0, y=0.25, k=K, a=A))
        assert np.isfinite(got).all(), (literal, template, got)


# -- valid random expressions, with an independent float64 evaluation ------------------------

def _leaf():
    return st.one_of(
        st.sampled_from([("x", lambda x, y: x), ("y", lambda x, y: y), ("k", lambda x, y: K),
                         ("a", lambda x, y: A), ("pi", lambda x, y: math.pi), ("e", lambda x, y: math.e)]),
        st.floats(min_value=-3, max_value=3, allow_nan=False).map(lambda c: (f"({c!r})", lambda x, y: c)),
    )


def _smoothstep(e0, e1, t):
    t = min(max((t - e0) / (e1 - e0), 0.0), 1.0)
    return t * t * (3 - 2 * t)


def _parenthesized(options):
    # every generated sub-expression is closed in parentheses, so the text's precedence is the
    # tree's (without them, "x * (x) % 1.3" would read as (x*x) % 1.3)
    return [(f"({text})", fn) for text, fn in options]


def _unary(child):
    s, f = child
    return _parenthesized([
        (f"sin({s})", lambda x, y: math.sin(f(x, y))),
        (f"cos(0.7*{s})", lambda x, y: math.cos(0.7 * f(x, y))),
        (f"exp(0.3*sin({s}))", lambda x, y: math.exp(0.3 * math.sin(f(x, y)))),
        (f"sqrt(0.2 + ({s})**2)", lambda x, y: math.sqrt(0.2 + f(x, y) ** 2)),
        (f"abs({s})", lambda x, y: abs(f(x, y))),
        (f"-({s})", lambda x, y: -f(x, y)),
        (f"+({s})", lambda x, y: f(x, y)),
        (f"fract({s})", lambda x, y: f(x, y) - math.floor(f(x, y))),
        (f"floor({s})", lambda x, y: float(math.floor(f(x, y)))),
        (f"sign({s})", lambda x, y: math.copysign(1.0, f(x, y)) if f(x, y) != 0 else 0.0),
        (f"clamp({s}, -0.5, 0.8)", lambda x, y: min(max(f(x, y), -0.5), 0.8)),
        (f"clamp({s})", lambda x, y: min(max(f(x, y), 0.0), 1.0)),
        (f"smoothstep(-1, 1.5, {s})", lambda x, y: _smoothstep(-1.0, 1.5, f(x, y))),
        (f"pow({s}, 3)", lambda x, y: f(x, y) ** 3),
        (f"({s})**2", lambda x, y: f(x, y) ** 2),
        (f"mod({s}, 0.7)", lambda x, y: f(x, y) - 0.7 * math.floor(f(x, y) / 0.7)),
        (f"({s}) % 1.3", lambda x, y: f(x, y) - 1.3 * math.floor(f(x, y) / 1.3)),
        (f"({s}) // 0.6", lambda x, y: float(math.floor(f(x, y) / 0.6))),
        (f"2 ** sin({s})", lambda x, y: 2.0 ** math.sin(f(x, y))),
    ])


def _binary(left, right):
    (s, f), (t, h) = left, right
    return _parenthesized([
        (f"({s} + {t})", lambda x, y: f(x, y) + h(x, y)),
        (f"({s} - {t})", lambda x, y: f(x, y) - h(x, y)),
        (f"({s} * {t})", lambda x, y: f(x, y) * h(x, y)),
        (f"({s} / (2.5 + sin({t})))", lambda x, y: f(x, y) / (2.5 + math.sin(h(x, y)))),
        (f"min({s}, {t})", lambda x, y: min(f(x, y), h(x, y))),
        (f"max({s}, {t}, 0.1)", lambda x, y: max(f(x, y), h(x, y), 0.1)),
        (f"mix({s}, {t}, 0.3)", lambda x, y: f(x, y) + (h(x, y) - f(x, y)) * 0.3),
    ])


_X = ("x", lambda x, y: x)
N_UNARY, N_BINARY = len(_unary(_X)), len(_binary(_X, _X))
expressions = st.recursive(
    _leaf(),
    lambda children: st.one_of(
        st.tuples(children, st.integers(0, N_UNARY - 1)).map(lambda c: _unary(c[0])[c[1]]),
        st.tuples(children, children, st.integers(0, N_BINARY - 1)).map(lambda c: _binary(c[0], c[1])[c[2]])),
    max_leaves=12,
)

RNG = np.random.default_rng(11)
PX = RNG.uniform(-2, 2, 64)
PY = RNG.uniform(-2, 2, 64)
STEP = 1e-5  # central differences: truncation ~ STEP^2 |f'''|, rounding ~ 1e-16 |f| / STEP


def _value_tolerance(ref):
    # numpy and math differ by a few ulps per operation; 12 leaves, at most ~25 operations
    return 1e-12 * (1.0 + abs(ref))


@FUZZ
@given(expressions)
def test_valid_expressions_match_float64_and_finite_differences(expr):
    text, ref = expr
    node = parse_or_reject(text)
    assert node is not None, text
    env = dict(x=PX, y=PY, k=K, a=A)
    (val,) = evaluate([node], env)
    assert np.isfinite(val).all(), text
    # Away from creases and jumps (found from the graph) the value is the float64 one; at a
    # crease numpy and math may take different branches for the same rounding-level input.
    far = diff.switching_distance([node], env, ("x", "y")) > 1e-3
    for i in np.flatnonzero(far):
        r = ref(PX[i], PY[i])
        assert abs(val[i] - r) <= _value_tolerance(r), (text, PX[i], PY[i], val[i], r)
    # The gradient, where the expression is smooth over the finite-difference stencil.
    smooth = diff.switching_distance([node], env, ("x", "y")) > 100 * STEP
    gx, gy = evaluate(list(diff.gradient(node, ("x", "y"))), env)
    for name, grad in (("x", gx), ("y", gy)):
        def central(step):
            plus = evaluate([node], dict(env, **{name: env[name] + step}))[0]
            minus = evaluate([node], dict(env, **{name: env[name] - step}))[0]
            return (plus - minus) / (2 * step)

        fd, fd_half = central(STEP), central(STEP / 2)
        # The difference of the two steps estimates the truncation error of fd_half (1/3 of
        # it, for an O(step^2) rule): fast oscillations such as sin(x**9) get a wider band, a
        # wrong derivative (an error of order |grad|) does not.
        truncation = np.abs(fd - fd_half)
        err = np.abs(grad - fd_half)[smooth]
        # measured: beyond the truncation estimate, relative errors <= ~3e-8 over the explore
        # profile's 5000 expressions (rounding ~1e-16 |f| / STEP); 1e-6 is a 30x margin
        bound = 1e-6 * (1.0 + np.abs(fd_half) + np.abs(val)) + truncation
        bound = bound[smooth]
        assert (err <= bound).all(), (text, name, float((err / bound).max()))
