"""Every operation record (core.expr.ops.OPS) is handled by every consumer: the parser (or the
graph's constructor for an operation the language has no syntax for), constant folding, the
numpy evaluator against an independent float64 computation, the differentiator against central
differences, crease detection, and the node emitter's tables.  A half-added operation fails
here; so does an operation this file has no independent reference for."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analytic_bump.core.expr import diff
from analytic_bump.core.expr import graph as g
from analytic_bump.core.expr.numpy_eval import evaluate
from analytic_bump.core.expr.ops import OPS
from analytic_bump.core.expr.parse import FUNCTIONS, parse_expression
from analytic_bump.nodes import emit

from .test_functions import _lookup3_reference

ARGS = ("x", "y", "z")


def _sign(a):
    return 1.0 if a > 0 else -1.0 if a < 0 else 0.0


def _pow(a, b):  # Blender's safe power: negative base, non-integer exponent -> 0
    return 0.0 if a < 0 and b != math.floor(b) else a ** b


# name -> (cases: (expression text or None, reference on Python floats, sample range per
# argument), smooth).  The text is written in the expression language where it has syntax for
# the operation (a named function is called by its record's name, see test_every_named_...);
# None builds the node with graph.apply.  References are written here, from the definitions
# (Blender's Math node conventions), not taken from the product.
REFERENCE = {
    "add": ([("x + y", lambda a, b: a + b, ((-2, 2), (-2, 2)))], True),
    "sub": ([("x - y", lambda a, b: a - b, ((-2, 2), (-2, 2)))], True),
    "mul": ([("x * y", lambda a, b: a * b, ((-2, 2), (-2, 2)))], True),
    "div": ([("x / y", lambda a, b: a / b if b else 0.0, ((-2, 2), (0.5, 2)))], True),
    "pow": ([("x ** 3", lambda a: a ** 3, ((-2, 2),)),
             ("x ** 2.5", lambda a: _pow(a, 2.5), ((0.2, 2),)),
             ("x ** -1.5", lambda a: _pow(a, -1.5), ((0.2, 2),))], True),
    "min": ([("min(x, y)", min, ((-2, 2), (-2, 2)))], False),
    "max": ([("max(x, y)", max, ((-2, 2), (-2, 2)))], False),
    "lt": ([(None, lambda a, b: 1.0 if a < b else 0.0, ((-2, 2), (-2, 2)))], False),
    "neg": ([("-x", lambda a: -a, ((-2, 2),))], True),
    "sin": ([("sin(x)", math.sin, ((-4, 4),))], True),
    "cos": ([("cos(x)", math.cos, ((-4, 4),))], True),
    "exp": ([("exp(x)", math.exp, ((-2, 2),))], True),
    "sqrt": ([("sqrt(x)", lambda a: math.sqrt(a) if a > 0 else 0.0, ((0.1, 4),))], True),
    "abs": ([("abs(x)", lambda a: -a if a < 0 else a, ((-2, 2),))], False),
    "floor": ([("floor(x)", lambda a: float(math.floor(a)), ((-3, 3),))], False),
    "fract": ([("fract(x)", lambda a: a - math.floor(a), ((-3, 3),))], False),
    "sign": ([("sign(x)", _sign, ((-2, 2),))], False),
    # a lattice hash: its arguments are integers, its derivative 0 by convention (no
    # finite difference means anything there)
    "hash3": ([(None, _lookup3_reference, ((-9, 9), (-9, 9), (-9, 9)))], False),
}

LATTICE = {"hash3"}  # sampled at integers, derivative only checked to be 0


def _node(name, text, arity):
    if text is None:
        return g.apply(name, *(g.var(v) for v in ARGS[:arity]))
    return parse_expression(text, [v for v in ARGS[:arity] if v not in ("x", "y")])


def _samples(name, ranges, n=400, seed=7):
    rng = np.random.default_rng(seed)
    if name in LATTICE:
        return [rng.integers(lo, hi, n).astype(np.float64) for lo, hi in ranges]
    return [rng.uniform(lo, hi, n) for lo, hi in ranges]


def test_every_operation_has_a_reference():
    assert set(REFERENCE) == set(OPS), set(OPS) ^ set(REFERENCE)


@pytest.mark.parametrize("name", sorted(OPS))
def test_record_is_complete(name):
    op = OPS[name]
    assert op.name == name and op.arity >= 1
    assert g.ARITY[name] == op.arity
    assert (op.switch is None) == REFERENCE[name][1] or name in LATTICE, "smoothness"
    assert (op.crease is None) == (op.switch is None)
    assert op.switch in (None, "integer", "zero", "order")
    # the node emitter: a Math operation with its label, or an emitter of its own
    if op.math is None:
        assert name in emit.NODE_EMITTERS
    else:
        assert op.math.isupper() and emit.OPERATIONS[name] == op.math
        operands = [f"<{k}>" for k in range(op.arity)]
        text = op.label.format(*operands)
        assert all(o in text for o in operands)
    if op.function is not None:
        assert op.function in FUNCTIONS


@pytest.mark.parametrize("name", sorted(OPS))
def test_parse_fold_evaluate(name):
    for text, reference, ranges in REFERENCE[name][0]:
        arity = len(ranges)
        node = _node(name, text, arity)
        assert node.op == name, (text, node)
        points = _samples(name, ranges)
        env = dict(zip(ARGS, points))
        got = evaluate([node], env)[0]
        want = np.array([reference(*p) for p in zip(*points)])
        # measured: identical on every case (a margin for another libm's last bit)
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=0, err_msg=text or name)
        # constant folding: the same value from constants
        for p in list(zip(*points))[:20]:
            folded = g.substitute(node, {v: float(c) for v, c in zip(ARGS, p)})
            assert folded.op == "const", (name, p)
            assert math.isclose(folded.value, reference(*p), rel_tol=1e-14, abs_tol=0), (name, p)


@pytest.mark.parametrize("name", sorted(OPS))
def test_derivative_matches_central_differences(name):
    h = 1e-6
    for text, reference, ranges in REFERENCE[name][0]:
        arity = len(ranges)
        node = _node(name, text, arity)
        names = ARGS[:arity]
        grads = diff.gradient(node, names)
        points = _samples(name, ranges)
        env = dict(zip(ARGS, points))
        if name in LATTICE:
            assert all(g.is_const(d, 0.0) for d in grads)
            continue
        # away from the creases and jumps the record reports
        far = diff.switching_distance([node], env, names) > 100 * h
        assert far.mean() > 0.8
        analytic = evaluate(grads, env)
        for k in range(arity):
            plus = [p + (h if j == k else 0.0) for j, p in enumerate(points)]
            minus = [p - (h if j == k else 0.0) for j, p in enumerate(points)]
            fd = np.array([(reference(*a) - reference(*b)) / (2 * h)
                           for a, b in zip(zip(*plus), zip(*minus))])
            err = np.abs(analytic[k] - fd)[far] / np.maximum(1.0, np.abs(fd[far]))
            # measured: at most 3.0e-10 (the difference quotient's rounding, ~1e-16 / 1e-6)
            assert err.max() < 1e-8, (text or name, k, err.max())


@pytest.mark.parametrize("name", sorted(n for n in OPS if OPS[n].switch is not None))
def test_creases_are_where_the_record_says(name):
    """Central differences over a crease disagree with the derivative: the points the
    record's switch puts near one are the points where they do (and only those)."""
    h = 1e-2
    text, reference, ranges = REFERENCE[name][0][0]
    arity = len(ranges)
    node = _node(name, text, arity)
    names = ARGS[:arity]
    points = _samples(name, ranges, n=4000)
    env = dict(zip(ARGS, points))
    near = diff.switching_distance([node], env, names) < h
    analytic = evaluate(diff.gradient(node, names), env)
    bad = np.zeros(len(points[0]), bool)
    for k in range(arity):
        plus = [p + (h if j == k else 0.0) for j, p in enumerate(points)]
        minus = [p - (h if j == k else 0.0) for j, p in enumerate(points)]
        fd = np.array([(reference(*a) - reference(*b)) / (2 * h)
                       for a, b in zip(zip(*plus), zip(*minus))])
        bad |= np.abs(analytic[k] - fd) > 1e-6
    assert bad.any() and near.any()
    assert not (bad & ~near).any(), "a crease the record does not report"


def test_every_named_operation_is_a_function_of_the_language():
    named = {op.function: name for name, op in OPS.items() if op.function is not None}
    for function, name in named.items():
        arity = OPS[name].arity
        text = f"{function}({', '.join(('x', 'y', 'k')[:arity])})"
        assert parse_expression(text, ["k"]).op == name
