"""The operations of the expression graph: one record each, read by every consumer.

An ``Op`` says everything the graph's users need to know about one operation: how many
arguments it takes, its value at constant arguments (folding) and the identities that simplify
it, its value on float64 arrays (``numpy_eval``), how an adjoint flows back through it
(``diff.gradient``), where it switches branch (``diff.switching_functions``, the creases a
pattern's description names), the Blender Math node operation and label the node emitters
give it (``nodes.emit``), and the name an expression calls it by (``parse``).  Adding an
operation is one entry in ``OPS``; tests/core/test_expr_ops.py checks every consumer handles
every entry.

Edge cases follow Blender's Math node so that all backends agree: x/0 = 0 (``safe_divide``),
sqrt(x < 0) = 0 (``safe_sqrtf``), pow(x < 0, non-integer) = 0 (``safe_powf``),
fract(x) = x - floor(x) for negative x too, sign(0) = 0.

This module sits below ``graph``: the functions that build nodes (``simplify``,
``derivative``) receive the ``graph`` module as their first argument ``g``, so that ``graph``
can build its constructors from this table without an import circle.  No bpy here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .white_noise import white_noise3


@dataclass(frozen=True)
class Op:
    """One operation of the expression graph.

    ``fold(*floats)``: the value at constant arguments (Python floats), Blender's edge cases;
    it may raise OverflowError, which the parser reports.
    ``numpy(*arrays)``: the same on float64 arrays.
    ``derivative(g, n, adj, k) -> (piece, negated)``: what node ``n`` with adjoint ``adj`` adds
    to the adjoint of its argument ``k`` (minus ``piece`` if ``negated``: signs are carried,
    not built as neg nodes); None: the operation is piecewise constant, derivative 0.
    ``simplify(g, *args) -> Node | None``: identities tried before folding (x + 0 = x, ...).
    ``switch``: where the value or its derivative jumps: "integer" (where the argument is an
    integer), "zero" (where it is 0), "order" (where the first argument equals the second);
    None for a smooth operation.  ``crease``: how a pattern's description names that.
    ``singular(n)``: the node whose zero set is where the derivative is unbounded or a
    Blender guard kicks in (None: nowhere).
    ``math``: the Blender Math node operation (None: ``nodes.emit`` builds it otherwise);
    ``math_constant``: a constant for the Math node's next input (neg is x × −1);
    ``label``: the node label, formatted with the operands' short texts.
    ``function``: the name an expression calls it by (None: written as an operator, or not
    available in expressions); ``variadic``: the call takes any number of arguments, folded
    from the left.
    """

    name: str
    arity: int
    fold: Callable[..., float]
    numpy: Callable[..., np.ndarray]
    derivative: Callable | None
    math: str | None
    label: str | None
    simplify: Callable | None = None
    switch: str | None = None
    crease: str | None = None
    singular: Callable | None = None
    math_constant: float | None = None
    function: str | None = None
    variadic: bool = False


def _is_const(n, value: float | None = None) -> bool:
    return n.op == "const" and (value is None or n.value == value)


# -- folding (Python floats) and identities --------------------------------------------------

def _fold_div(a: float, b: float) -> float:
    return a / b if b != 0.0 else 0.0  # Blender's safe divide


def _fold_pow(a: float, b: float) -> float:
    # Blender's safe_powf: a negative base with a non-integer exponent gives 0 (Python would
    # return a complex number); overflow raises OverflowError like the other folds.
    if a < 0.0 and b != math.floor(b):
        return 0.0
    return math.pow(a, b)


def _simplify_add(g, a, b):
    if _is_const(a, 0.0):
        return b
    if _is_const(b, 0.0):
        return a
    return None


def _simplify_sub(g, a, b):
    if _is_const(b, 0.0):
        return a
    if a is b:
        return g.const(0.0)
    if a.op == "add" and b in a.args:  # (p + b) - b = p,  (b + p) - b = p
        return a.args[1] if a.args[0] is b else a.args[0]
    return None


def _simplify_mul(g, a, b):
    if _is_const(a, 0.0) or _is_const(b, 0.0):
        return g.const(0.0)
    if _is_const(a, 1.0):
        return b
    if _is_const(b, 1.0):
        return a
    c, x = (a, b) if _is_const(a) else (b, a) if _is_const(b) else (None, None)
    if c is not None and x.op == "mul":  # c1 (c2 x) = (c1 c2) x: one node, not two
        if _is_const(x.args[0]):
            return g.mul(c.value * x.args[0].value, x.args[1])
        if _is_const(x.args[1]):
            return g.mul(x.args[0], c.value * x.args[1].value)
    return None


def _simplify_div(g, a, b):
    if _is_const(b, 0.0) or _is_const(a, 0.0):
        return g.const(0.0)  # Blender's safe divide; 0 / b = 0
    if _is_const(b, 1.0):
        return a
    return None


def _simplify_pow(g, a, b):
    if not _is_const(b):
        raise ValueError("the exponent of ** must be a constant")
    if b.value == 0.0:
        return g.const(1.0)
    if b.value == 1.0:
        return a
    return None


def _simplify_neg(g, a):
    return a.args[0] if a.op == "neg" else None


def _simplify_same(g, a, b):  # min(a, a) = max(a, a) = a
    return a if a is b else None


# -- numpy, with Blender's guards -------------------------------------------------------------

def _safe_div(a, b):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b != 0.0, a / np.where(b != 0.0, b, 1.0), 0.0)


def _safe_pow(a, b):
    # Blender's safe_powf: negative base with a non-integer exponent gives 0.
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ok = (a >= 0.0) | (np.floor(b) == b)
        return np.where(ok, np.power(np.where(ok, a, 1.0), b), 0.0)


# -- derivative rules: (g, n, adj, k) -> (piece, negated) for argument k ----------------------

def _d_add(g, n, adj, k):
    return adj, False


def _d_sub(g, n, adj, k):
    return adj, k == 1


def _d_mul(g, n, adj, k):
    return g.mul(adj, n.args[1 - k]), False


def _d_div(g, n, adj, k):
    # d(a/b) = da / b - (a/b) db / b, both safe divides (0 where b = 0, like the value)
    a, b = n.args
    if k == 0:
        return g.div(adj, b), False
    return g.mul(adj, g.div(n, b)), True  # -(a/b)/b, reusing the value node a/b


def _d_pow(g, n, adj, k):
    # the exponent c is a constant (never active), so k == 0
    a, c = n.args[0], n.args[1].value
    if c >= 1.0 and c == int(c):
        d = g.mul(c, g.power(a, c - 1.0))
    else:  # c a^c / a with safe divide: 0 at a = 0 (where the true derivative is 0 or infinite)
        d = g.mul(c, g.div(n, a))
    return g.mul(adj, d), False


def _d_select(g, n, adj, k):
    # min picks a where a < b; max picks a where b < a (ties go to b, either is valid)
    a, b = n.args
    sel = g.less_than(a, b) if n.op == "min" else g.less_than(b, a)
    return g.mul(adj, sel if k == 0 else g.sub(1.0, sel)), False


def _d_neg(g, n, adj, k):
    return adj, True


def _d_sin(g, n, adj, k):
    return g.mul(adj, g.cos(n.args[0])), False


def _d_cos(g, n, adj, k):
    return g.mul(adj, g.sin(n.args[0])), True


def _d_exp(g, n, adj, k):
    return g.mul(adj, n), False


def _d_sqrt(g, n, adj, k):
    return g.mul(adj, g.div(0.5, n)), False  # safe divide: 0 where sqrt(x) = 0


def _d_abs(g, n, adj, k):
    return g.mul(adj, g.sign(n.args[0])), False


def _d_fract(g, n, adj, k):
    return adj, False


def _singular_pow(n):
    c = n.args[1].value
    return n.args[0] if c < 0 or c != int(c) else None


def _fold_hash3(a, b, c):
    return float(white_noise3(a, b, c))


_OPS = (
    Op("add", 2, lambda a, b: a + b, np.add, _d_add, "ADD", "{0} + {1}", simplify=_simplify_add),
    Op("sub", 2, lambda a, b: a - b, np.subtract, _d_sub, "SUBTRACT", "{0} − {1}",
       simplify=_simplify_sub),
    Op("mul", 2, lambda a, b: a * b, np.multiply, _d_mul, "MULTIPLY", "{0} × {1}",
       simplify=_simplify_mul),
    Op("div", 2, _fold_div, _safe_div, _d_div, "DIVIDE", "{0} ÷ {1}", simplify=_simplify_div,
       singular=lambda n: n.args[1]),
    # the exponent must be a constant (simplify refuses another)
    Op("pow", 2, _fold_pow, _safe_pow, _d_pow, "POWER", "{0} ^ {1}", simplify=_simplify_pow,
       singular=_singular_pow),
    Op("min", 2, min, np.minimum, _d_select, "MINIMUM", "min({0}, {1})", simplify=_simplify_same,
       switch="order", crease="min", function="min", variadic=True),
    Op("max", 2, max, np.maximum, _d_select, "MAXIMUM", "max({0}, {1})", simplify=_simplify_same,
       switch="order", crease="max", function="max", variadic=True),
    # 1.0 if a < b else 0.0
    Op("lt", 2, lambda a, b: 1.0 if a < b else 0.0, lambda a, b: (a < b).astype(np.float64), None,
       "LESS_THAN", "{0} < {1}", switch="order", crease="comparisons"),
    Op("neg", 1, lambda a: -a, np.negative, _d_neg, "MULTIPLY", "−{0}", simplify=_simplify_neg,
       math_constant=-1.0),
    Op("sin", 1, math.sin, np.sin, _d_sin, "SINE", "sin {0}", function="sin"),
    Op("cos", 1, math.cos, np.cos, _d_cos, "COSINE", "cos {0}", function="cos"),
    Op("exp", 1, math.exp, np.exp, _d_exp, "EXPONENT", "exp {0}", function="exp"),
    Op("sqrt", 1, lambda a: math.sqrt(a) if a > 0 else 0.0, lambda a: np.sqrt(np.maximum(a, 0.0)),
       _d_sqrt, "SQRT", "√{0}", singular=lambda n: n.args[0], function="sqrt"),
    Op("abs", 1, abs, np.abs, _d_abs, "ABSOLUTE", "|{0}|", switch="zero", crease="abs",
       function="abs"),
    Op("floor", 1, math.floor, np.floor, None, "FLOOR", "floor {0}", switch="integer",
       crease="floor (jumps)", function="floor"),
    Op("fract", 1, lambda a: a - math.floor(a), lambda a: a - np.floor(a), _d_fract, "FRACT",
       "fract {0}", switch="integer", crease="fract (jumps)", function="fract"),
    Op("sign", 1, lambda a: (a > 0) - (a < 0), np.sign, None, "SIGN", "sign {0}", switch="zero",
       crease="sign", function="sign"),
    # Blender's White Noise Texture, 3D, Value: a hash of the float bits in [0, 1], meant for
    # integer lattice coordinates; piecewise constant.  nodes.emit builds it as Combine XYZ +
    # White Noise Texture.
    Op("hash3", 3, _fold_hash3, white_noise3, None, None, None),
)

OPS: dict[str, Op] = {op.name: op for op in _OPS}

__all__ = ["Op", "OPS"]
