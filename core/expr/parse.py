"""A safe parser for user height expressions: text -> expression graph.

The text is parsed with Python's ``ast`` module (``mode="eval"``) and only a whitelist of node
kinds is converted; nothing is ever evaluated with eval/exec.  Allowed:

* variables ``x``, ``y`` (coordinates in the period rectangle B), constants ``pi``, ``tau``,
  ``e``, and the parameter names the caller passes;
* numbers (finite), ``+ - * /``, unary ``-``/``+``, ``%`` (floored modulo, as in Python),
  ``//`` (floor of the quotient), ``**`` with a constant exponent (a positive constant base
  with a variable exponent is also accepted: ``b ** t`` = exp(t ln b));
* the functions in ``FUNCTIONS``: the operations with a name (``ops.OPS``: sin cos exp sqrt
  abs sign floor fract min max) and clamp mix smoothstep pow mod.

Every rejection raises ``ExpressionError`` whose message names the problem and, where it has
one, the column (1-based).  Size limits (text length, AST node count, nesting depth) are checked
before any recursion, so pathological input gives a message, never RecursionError/MemoryError.

``parse_parameters("k=3, a=0.5")`` reads the operator's parameter string.
"""

from __future__ import annotations

import ast
import keyword
import math
import warnings

from . import graph as g
from .ops import OPS

MAX_LENGTH = 8000  # characters of expression text
MAX_NODES = 2000  # AST nodes
MAX_DEPTH = 64  # nesting: parentheses, calls, unary/power chains (a + b + c ... is flat)
MAX_PARAMETERS = 16
MAX_NAME_LENGTH = 32

VARIABLES = ("x", "y")
CONSTANTS = {"pi": math.pi, "tau": math.tau, "e": math.e}


class ExpressionError(ValueError):
    """A user expression or parameter string was rejected; ``str(err)`` says why."""

    def __init__(self, message: str, column: int | None = None):
        super().__init__(message)
        self.message = message
        self.column = column


def _mod(a, b):
    # floored modulo (Python's %, GLSL's mod): a - b floor(a / b); b = 0 gives a (safe divide)
    a, b = g.as_node(a), g.as_node(b)
    return a - b * g.floor(a / b)


def _pow(a, b):
    b = g.as_node(b)
    a = g.as_node(a)
    if g.is_const(b):
        return g.power(a, b)
    if g.is_const(a) and a.value > 0.0:
        return g.exp(b * math.log(a.value))  # b^t = exp(t ln b)
    raise ValueError("exponent")


def _variadic(op):
    def f(*args):
        out = args[0]
        for a in args[1:]:
            out = op(out, a)
        return out

    return f


def _clamp(*args):
    return g.clamp(*args) if len(args) == 3 else g.clamp(args[0], 0.0, 1.0)


def _op_function(op):
    """(argument counts, builder, signature) of an operation an expression calls by name; a
    variadic one takes two or more arguments, folded from the left."""
    params = ", ".join("abcdefgh"[:op.arity]) + (", ..." if op.variadic else "")
    signature = f"{op.function}({params})"
    if op.variadic:
        return (op.arity, None), _variadic(lambda a, b: g.apply(op.name, a, b)), signature
    return (op.arity, op.arity), lambda *args: g.apply(op.name, *args), signature


# name -> (allowed argument counts (min, max; None = unbounded), builder, signature for messages):
# the operations that have a name (``ops.OPS``), then helpers built from them
FUNCTIONS = {
    **{op.function: _op_function(op) for op in OPS.values() if op.function is not None},
    "clamp": ((1, 3), _clamp, "clamp(x, lo, hi) or clamp(x)"),
    "mix": ((3, 3), g.mix, "mix(a, b, t)"),
    "smoothstep": ((3, 3), g.smoothstep, "smoothstep(e0, e1, x)"),
    "pow": ((2, 2), _pow, "pow(a, constant)"),
    "mod": ((2, 2), _mod, "mod(a, b)"),
}

RESERVED = frozenset(VARIABLES) | frozenset(CONSTANTS) | frozenset(FUNCTIONS)

_BINOPS = {
    ast.Add: g.add,
    ast.Sub: g.sub,
    ast.Mult: g.mul,
    ast.Div: g.div,
    ast.Mod: _mod,
    ast.FloorDiv: lambda a, b: g.floor(g.div(a, b)),
    ast.Pow: _pow,
}

_SYMBOLS = {
    ast.MatMult: "@", ast.LShift: "<<", ast.RShift: ">>", ast.BitOr: "|", ast.BitXor: "^",
    ast.BitAnd: "&", ast.Invert: "~", ast.Not: "not",
}

# AST node kinds with a dedicated rejection message
_REJECT = {
    ast.Attribute: "attribute access ('.') is not allowed",
    ast.Subscript: "subscripts ('[...]') are not allowed",
    ast.Lambda: "lambda is not allowed",
    ast.ListComp: "comprehensions are not allowed",
    ast.SetComp: "comprehensions are not allowed",
    ast.DictComp: "comprehensions are not allowed",
    ast.GeneratorExp: "comprehensions are not allowed",
    ast.JoinedStr: "strings are not allowed",
    ast.Compare: "comparisons are not supported (use min, max, clamp, smoothstep or sign)",
    ast.BoolOp: "'and'/'or' are not supported",
    ast.IfExp: "'... if ... else ...' is not supported (use mix, min, max or smoothstep)",
    ast.NamedExpr: "assignment (':=') is not allowed",
    ast.Starred: "'*' unpacking is not allowed",
    ast.Tuple: "tuples are not allowed (a comma outside a function call?)",
    ast.List: "lists are not allowed",
    ast.Set: "sets are not allowed",
    ast.Dict: "dicts are not allowed",
    ast.Slice: "slices are not allowed",
}


def _fail(message: str, node=None, column: int | None = None):
    if node is not None and getattr(node, "col_offset", None) is not None:
        column = node.col_offset + 1
    if column is not None:
        message = f"{message} (at column {column})"
    raise ExpressionError(message, column)


def _precheck(text: str, what: str = "expression") -> str:
    if not isinstance(text, str):
        raise ExpressionError(f"the {what} must be text, not {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(
            f"the {what} is too long ({len(text)} characters; the limit is {MAX_LENGTH})"
        )
    if "\x00" in text:
        raise ExpressionError(f"the {what} contains a NUL character")
    depth = 0
    for i, ch in enumerate(text):
        if ch in "([{":
            depth += 1
            if depth > MAX_DEPTH:
                _fail(f"the {what} is nested too deeply (more than {MAX_DEPTH} levels of "
                      "parentheses)", column=i + 1)
        elif ch in ")]}":
            depth -= 1
    text = text.strip()
    if not text:
        raise ExpressionError(f"the {what} is empty")
    return text


def _parse_ast(text: str) -> ast.expr:
    # A newline would end the expression; parse the text as one logical line.
    src = " ".join(text.splitlines())
    try:
        # Python warns about some malformed literals ("1if", "0x1for") on stderr before
        # parsing them: the user gets this function's answer, not a warning on the console.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SyntaxWarning)
            tree = ast.parse(src, mode="eval")
    except SyntaxError as err:
        msg = err.msg or "invalid syntax"
        _fail(f"syntax error: {msg}", column=err.offset)
    except (RecursionError, MemoryError):
        raise ExpressionError(
            f"the expression is nested too deeply to parse (the limit is {MAX_DEPTH} levels)"
        ) from None
    except ValueError as err:
        raise ExpressionError(f"cannot parse the expression: {err}") from None
    return tree.body


def _check_size(root: ast.expr):
    """Node count and nesting depth, iteratively (no recursion on user input)."""
    count = 0
    stack = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise ExpressionError(
                f"the expression is too large (more than {MAX_NODES} syntax nodes)"
            )
        if depth > MAX_DEPTH:
            _fail(f"the expression is nested too deeply (more than {MAX_DEPTH} levels)", node)
        for child in ast.iter_child_nodes(node):
            # the left operand of a binary operator continues the same level: a + b + c is flat
            same = isinstance(node, ast.BinOp) and child is node.left
            if isinstance(child, (ast.operator, ast.unaryop, ast.expr_context)):
                continue
            stack.append((child, depth if same else depth + 1))


class _Converter:
    def __init__(self, text: str, parameters, allow_coordinates: bool = True):
        self.text = text  # the source as parsed, for quoting numbers in messages
        self.names: dict[str, g.Node] = {}
        if allow_coordinates:
            for v in VARIABLES:
                self.names[v] = g.var(v)
        for p in parameters:
            self.names[p] = g.var(p)
        self.allow_coordinates = allow_coordinates

    def allowed_names(self) -> str:
        names = list(self.names) + list(CONSTANTS)
        return ", ".join(names)

    def convert(self, node: ast.expr) -> g.Node:
        if isinstance(node, ast.BinOp):
            # walk the left spine iteratively: long sums need no recursion
            chain = []
            while isinstance(node, ast.BinOp):
                chain.append(node)
                node = node.left
            value = self.convert(node)
            for b in reversed(chain):
                value = self._binop(b, value, self.convert(b.right))
            return value
        if isinstance(node, ast.Constant):
            return self._constant(node)
        if isinstance(node, ast.Name):
            return self._name(node)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return self._fold(node, g.neg, self.convert(node.operand))
            if isinstance(node.op, ast.UAdd):
                return self.convert(node.operand)
            _fail(f"the operator '{_SYMBOLS.get(type(node.op), '?')}' is not supported", node)
        if isinstance(node, ast.Call):
            return self._call(node)
        for kind, message in _REJECT.items():
            if isinstance(node, kind):
                _fail(message, node)
        _fail(f"'{type(node).__name__}' is not allowed in an expression", node)

    def _fold(self, node, fn, *args):
        """Build a node; constant folding that overflows becomes a clear error."""
        try:
            return fn(*args)
        except (OverflowError, ZeroDivisionError, ValueError, TypeError):
            _fail("a constant part of the expression is not a finite number", node)

    def _constant(self, node: ast.Constant) -> g.Node:
        v = node.value
        if isinstance(v, bool) or v is None or v is Ellipsis:
            _fail(f"{v!r} is not a number", node)
        if isinstance(v, (str, bytes)):
            _fail("strings are not allowed", node)
        if isinstance(v, complex):
            _fail("complex numbers are not allowed", node)
        try:
            f = float(v)
        except OverflowError:
            f = math.inf
        if not math.isfinite(f):
            written = ast.get_source_segment(self.text, node) or repr(v)
            _fail(f"the number {written} is not finite", node)
        return g.const(f)

    def _name(self, node: ast.Name) -> g.Node:
        n = node.id
        if n in self.names:
            return self.names[n]
        if n in CONSTANTS:
            return g.const(CONSTANTS[n])
        if n in FUNCTIONS:
            _fail(f"'{n}' is a function: call it, e.g. {FUNCTIONS[n][2]}", node)
        if n in VARIABLES and not self.allow_coordinates:
            _fail(f"'{n}' is not allowed here: a parameter value must be a constant", node)
        if self.allow_coordinates:  # the expression: its own names are declared in Parameters
            _fail(f"unknown name '{n}': give it a value in Parameters (e.g. {n}=1); allowed names: "
                  f"{self.allowed_names()}", node)
        _fail(f"unknown name '{n}'; allowed names: {self.allowed_names()}", node)

    def _binop(self, node: ast.BinOp, a: g.Node, b: g.Node) -> g.Node:
        fn = _BINOPS.get(type(node.op))
        if fn is None:
            _fail(f"the operator '{_SYMBOLS.get(type(node.op), '?')}' is not supported", node)
        if isinstance(node.op, ast.Pow) and not g.is_const(b) and not (
            g.is_const(a) and a.value > 0
        ):
            _fail("the exponent of '**' must be a constant number", node.right)
        if isinstance(node.op, (ast.Div, ast.FloorDiv, ast.Mod)):
            self._check_divisor(b, node.right)
        if isinstance(node.op, ast.Pow):
            self._check_power(a, b, node)
        return self._fold(node, fn, a, b)

    # Blender's Math node makes x/0 = 0, sqrt(x < 0) = 0 and pow(x < 0, non-integer) = 0, so such
    # a graph renders; but written with constants it is a mistake, not a height: refused here,
    # where the text can be pointed at.  (Where the variables make it so, validation samples
    # d̃ over B: ``core.height``.)
    def _check_divisor(self, b: g.Node, where) -> None:
        if g.is_const(b, 0.0):
            written = self._written(where)
            _fail("division by zero" + ("" if written == "0" else f": '{written}' is 0"), where)

    def _check_power(self, a: g.Node, b: g.Node, node) -> None:
        if not g.is_const(b):
            return
        if g.is_const(a, 0.0) and b.value < 0:
            _fail(f"0 to the power {b.value:g} is not finite", node)
        if g.is_const(a) and a.value < 0 and b.value != math.floor(b.value):
            _fail(f"a negative number ({a.value:g}) to the non-integer power {b.value:g} is not a real number", node)

    def _written(self, node) -> str:
        return ast.get_source_segment(self.text, node) or "?"

    def _call(self, node: ast.Call) -> g.Node:
        if not isinstance(node.func, ast.Name):
            if isinstance(node.func, ast.Attribute):
                _fail("attribute access ('.') is not allowed", node.func)
            _fail("only the named functions can be called, e.g. sin(x)", node)
        name = node.func.id
        if name not in FUNCTIONS:
            if name in self.names or name in CONSTANTS:
                _fail(f"'{name}' is not a function", node)
            _fail(f"unknown function '{name}'; allowed functions: "
                  + ", ".join(sorted(FUNCTIONS)), node)
        (lo, hi), fn, signature = FUNCTIONS[name]
        if node.keywords:
            _fail(f"keyword arguments are not allowed (in {name}(); write {signature})", node)
        for a in node.args:
            if isinstance(a, ast.Starred):
                _fail("'*' unpacking is not allowed", a)
        args = [self.convert(a) for a in node.args]
        n = len(args)
        if n < lo or (hi is not None and n > hi):
            _fail(f"{name}() got {n} argument{'s' if n != 1 else ''}; write {signature}", node)
        if name == "pow" and not g.is_const(args[1]) and not (
            g.is_const(args[0]) and args[0].value > 0
        ):
            _fail("the exponent of pow() must be a constant number", node.args[1])
        if name == "pow":
            self._check_power(args[0], args[1], node)
        if name == "mod":
            self._check_divisor(args[1], node.args[1])
        if name == "sqrt" and g.is_const(args[0]) and args[0].value < 0:
            written = self._written(node.args[0])
            value = f"{args[0].value:g}"
            _fail("sqrt of a negative number" + (f" ({value})" if written == value else f": '{written}' is {value}"),
                  node)
        return self._fold(node, fn, *args)


def _check_parameter_names(parameters) -> tuple[str, ...]:
    out = []
    for p in parameters:
        if not isinstance(p, str) or not p.isidentifier():
            raise ExpressionError(f"bad parameter name {p!r}")
        if p in RESERVED:
            raise ExpressionError(f"parameter name '{p}' is reserved (x, y, pi, tau, e and "
                                  "function names cannot be parameters)")
        out.append(p)
    return tuple(out)


def parse_expression(text: str, parameters=()) -> g.Node:
    """The expression graph of ``text``, a function of x, y and the names in ``parameters``.

    Raises ExpressionError with a message naming the problem (and its column).
    """
    parameters = _check_parameter_names(parameters)
    src = _precheck(text)
    root = _parse_ast(src)
    _check_size(root)
    conv = _Converter(" ".join(src.splitlines()), parameters)
    return conv.convert(root)


parse = parse_expression


def _constant_value(text: str, what: str) -> float:
    src = _precheck(text, what)
    root = _parse_ast(src)
    _check_size(root)
    conv = _Converter(" ".join(src.splitlines()), (), allow_coordinates=False)
    node = conv.convert(root)
    if not g.is_const(node):  # pragma: no cover - every name is rejected above
        raise ExpressionError(f"the {what} must be a constant")
    return float(node.value)


def _split_items(text: str):
    """Split at top-level ',' ';' or newlines (not inside parentheses); yield (column, item)."""
    depth, start = 0, 0
    for i, ch in enumerate(text + ","):
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch in ",;\n" and depth <= 0:
            item = text[start:i]
            yield start + 1 + len(item) - len(item.lstrip()), item
            start = i + 1


def parse_parameters(text: str) -> dict[str, float]:
    """Read a parameter string like ``"k=3, a=0.5"`` (also ';' or newlines between items).

    Values may be constant expressions (``w = 2*pi/3``).  Raises ExpressionError for: a missing
    '=', a bad or reserved name (x, y, pi, tau, e, function names), a duplicate, a value that is
    not a finite constant, too many parameters.
    """
    if text is None:
        return {}
    if not isinstance(text, str):
        raise ExpressionError(f"the parameters must be text, not {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"the parameter text is too long ({len(text)} characters; "
                              f"the limit is {MAX_LENGTH})")
    out: dict[str, float] = {}
    for column, item in _split_items(text):
        if not item.strip():
            continue
        if "=" not in item:
            raise ExpressionError(f"parameter '{item.strip()}' (at column {column}) needs a "
                                  "value: write name=value, e.g. k=3")
        name, value = item.split("=", 1)
        name = name.strip()
        if not name.isidentifier() or len(name) > MAX_NAME_LENGTH:
            raise ExpressionError(f"bad parameter name '{name}' (at column {column}): use "
                                  f"letters, digits and '_' (not first a digit), at most "
                                  f"{MAX_NAME_LENGTH} characters")
        if keyword.iskeyword(name):
            raise ExpressionError(f"parameter name '{name}' is a Python keyword")
        if name in RESERVED:
            raise ExpressionError(f"parameter name '{name}' is reserved: x, y, pi, tau, e and "
                                  "the function names cannot be parameters")
        if name in out:
            raise ExpressionError(f"parameter '{name}' is given twice")
        try:
            out[name] = _constant_value(value, f"value of '{name}'")
        except ExpressionError as err:
            raise ExpressionError(f"parameter '{name}': {err.message}") from None
        if len(out) > MAX_PARAMETERS:
            raise ExpressionError(f"too many parameters (the limit is {MAX_PARAMETERS})")
    return out


__all__ = [
    "ExpressionError", "parse_expression", "parse", "parse_parameters", "FUNCTIONS",
    "RESERVED", "CONSTANTS", "VARIABLES", "MAX_LENGTH", "MAX_NODES", "MAX_DEPTH",
]
