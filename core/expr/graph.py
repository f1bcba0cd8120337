"""A small, hash-consed expression graph: the single definition of every height pattern.

Nodes are immutable and unique by structure: building the same sub-expression twice returns
the same object, so common subexpressions are shared automatically (one node in a Blender tree,
one array in numpy).  Every node is created after its arguments, so sorting by ``Node.id`` is a
topological order -- the emitters rely on that.

The operations (one record each in ``ops``) are chosen to map one-to-one onto Blender's Math
node (present in both ShaderNodeTree and GeometryNodeTree) with Blender's conventions for the
edge cases, so that the three backends agree:

* ``div`` by exactly zero gives 0 (Blender's ``safe_divide``);
* ``sqrt`` of a negative number gives 0 (Blender's ``safe_sqrtf``);
* ``pow`` is only built with a constant exponent (the parser and ``__pow__`` enforce it).

No bpy here: this module is imported by tests and scripts that run without Blender.
"""

from __future__ import annotations

import math
import sys
import threading
import weakref

from .ops import OPS

# op name -> arity (None: any): the records of ``ops`` plus the graph's own leaves and calls.
# 'const' carries a float value, 'var' a name (an input: x, y, u, v, a pattern parameter, L,
# t, ...), 'call' is output ``k`` of a Function (see ``call``).
ARITY = {"const": 0, "var": 0, **{op.name: op.arity for op in OPS.values()}, "call": None}

# Graph stages, used to frame the emitted node trees (q, f, pattern, gradient, ...).
STAGES = ("input", "q", "f", "pattern", "fade", "gradient", "output")

_local = threading.local()

# ``Node._table`` is not swept of freed nodes' entries below this size.
TABLE_SWEEP_FLOOR = 4096


def _current_stage() -> str:
    return getattr(_local, "stage", "pattern")


class stage:
    """Context manager: nodes first created inside ``with stage("q"):`` are tagged "q"."""

    def __init__(self, name: str):
        if name not in STAGES:
            raise ValueError(f"unknown stage {name!r}")
        self.name = name

    def __enter__(self):
        self._saved = _current_stage()
        _local.stage = self.name
        return self

    def __exit__(self, *exc):
        _local.stage = self._saved
        return False


class Node:
    """One operation in the graph.  Create nodes with the module functions, not directly."""

    __slots__ = ("op", "args", "value", "name", "id", "stage", "__weakref__")

    # structural key -> weak reference to the node, so a graph nobody holds is freed (a node
    # holds its arguments: they live while it does, and two live equal nodes are still one
    # object).  Ids only grow, so a key never names a dead node's id for a new node.  The
    # entries of freed nodes are swept when the table has doubled since the last sweep, so it
    # holds at most about twice the live nodes (a callback per node, or a WeakValueDictionary,
    # made graph building a tenth slower).
    _table: dict = {}
    _sweep_at = TABLE_SWEEP_FLOOR
    _counter = 0
    _lock = threading.Lock()

    def __new__(cls, op: str, args: tuple = (), value: float | None = None, name: str | None = None):
        if op not in ARITY:
            raise ValueError(f"unknown op {op!r}")
        if ARITY[op] is not None and len(args) != ARITY[op]:
            raise ValueError(f"{op} takes {ARITY[op]} arguments, got {len(args)}")
        if op == "const":
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"non-finite constant {value!r}")
            # -0.0 and 0.0 are one constant (stored as +0.0, so the structural key, and the
            # content hashes built on it, do not depend on which one was made first)
            value = value + 0.0
            key = (op, value)
        elif op == "var":
            key = (op, name)
        elif op == "call":
            key = (op, name, tuple(a.id for a in args))
        else:
            key = (op, tuple(a.id for a in args))
        with cls._lock:
            ref = cls._table.get(key)
            node = ref() if ref is not None else None
            if node is not None:
                return node
            node = object.__new__(cls)
            node.op = op
            node.args = tuple(args)
            node.value = value
            node.name = name
            node.id = Node._counter
            node.stage = _current_stage()
            Node._counter += 1
            cls._table[key] = weakref.ref(node)
            if len(cls._table) > cls._sweep_at:
                cls._sweep()
            return node

    @classmethod
    def _sweep(cls) -> None:
        """Drop the entries of freed nodes (called with the lock held)."""
        dead = [key for key, ref in cls._table.items() if ref() is None]
        for key in dead:
            del cls._table[key]
        cls._sweep_at = max(TABLE_SWEEP_FLOOR, 2 * len(cls._table))

    # Nodes are unique by structure, so identity is equality.
    def __hash__(self):
        return self.id

    def __eq__(self, other):
        return self is other

    def __repr__(self):
        if self.op == "const":
            return f"{self.value!r}"
        if self.op == "var":
            return self.name
        if self.op == "call":
            fn, k = function_of(self)
            return f"{fn.label}[{k}]({', '.join(map(repr, self.args))})"
        return f"{self.op}({', '.join(map(repr, self.args))})"

    # -- operator sugar, so patterns read like formulas -------------------------------------
    def __add__(self, o):
        return add(self, o)

    def __radd__(self, o):
        return add(o, self)

    def __sub__(self, o):
        return sub(self, o)

    def __rsub__(self, o):
        return sub(o, self)

    def __mul__(self, o):
        return mul(self, o)

    def __rmul__(self, o):
        return mul(o, self)

    def __truediv__(self, o):
        return div(self, o)

    def __rtruediv__(self, o):
        return div(o, self)

    def __neg__(self):
        return neg(self)

    def __pow__(self, o):
        return power(self, o)


def as_node(x) -> Node:
    if isinstance(x, Node):
        return x
    if isinstance(x, bool):
        raise TypeError("booleans are not expression values")
    if isinstance(x, (int, float)):
        return const(x)
    raise TypeError(f"cannot make an expression node from {type(x).__name__}")


def const(value: float) -> Node:
    return Node("const", value=value)


def var(name: str) -> Node:
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"bad input name {name!r}")
    return Node("var", name=name)


def is_const(n: Node, value: float | None = None) -> bool:
    return n.op == "const" and (value is None or n.value == value)


# -- constructors with light constant folding (keeps emitted trees small) -----------------

def apply(op: str, *args) -> Node:
    """The node of ``op`` (a key of ``ops.OPS``) at ``args``: simplified by the record's
    identities, folded to a constant when every argument is one."""
    record = OPS.get(op)
    if record is None:
        raise ValueError(f"unknown op {op!r}")
    args = tuple(as_node(a) for a in args)
    if record.simplify is not None:
        simple = record.simplify(_graph, *args)
        if simple is not None:
            return simple
    if all(a.op == "const" for a in args):
        return const(record.fold(*(a.value for a in args)))
    return Node(op, args)


def _constructor(op: str, name: str, doc: str | None = None):
    def f(*args) -> Node:
        return apply(op, *args)

    f.__name__ = f.__qualname__ = name
    f.__doc__ = doc or f"``{op}`` of the arguments (see ``ops.OPS``)."
    return f


add = _constructor("add", "add")
sub = _constructor("sub", "sub")
mul = _constructor("mul", "mul")
div = _constructor("div", "div")
neg = _constructor("neg", "neg")
power = _constructor("pow", "power", "a ** b; the exponent b must be a constant.")
sin = _constructor("sin", "sin")
cos = _constructor("cos", "cos")
exp = _constructor("exp", "exp")
sqrt = _constructor("sqrt", "sqrt")
abs_ = _constructor("abs", "abs_")
floor = _constructor("floor", "floor")
fract = _constructor("fract", "fract")
sign = _constructor("sign", "sign")
minimum = _constructor("min", "minimum")
maximum = _constructor("max", "maximum")
less_than = _constructor("lt", "less_than", "1.0 if a < b else 0.0.")
hash3 = _constructor("hash3", "hash3", """Blender's White Noise Texture (3D, Value) at (a, b, c):
    a deterministic value in [0, 1] hashed from the float32 bits (``white_noise``).  Meant for
    integer-valued lattice coordinates (exact in float32 on every backend); piecewise
    constant, derivative 0.""")


# -- functions: a sub-graph emitted once (a node group) and called with arguments -----------

class Function:
    """A graph with named parameters, called from other graphs by ``call``: the node emitters
    build it once as its own node group and instance it per call (so a repeated structure,
    e.g. one noise octave, is built once, not six times), numpy evaluates it per call.

    ``outputs`` are graph nodes over the variables ``params`` only; ``names`` their socket
    names; ``derivatives`` maps (output k, parameter j) to the output index holding
    d output_k / d param_j (``diff.function`` fills it in), which is how ``diff.gradient``
    differentiates through a call.  ``key`` is a content hash of all of it.
    """

    __slots__ = ("label", "params", "outputs", "names", "derivatives", "key")

    def __init__(self, label, params, outputs, names, derivatives, key):
        self.label, self.params, self.outputs = label, params, outputs
        self.names, self.derivatives, self.key = names, derivatives, key

    def __repr__(self):
        return f"Function({self.label!r}, {self.params})"


_FUNCTIONS: dict[str, Function] = {}


def define_function(label: str, params, outputs, names=None, derivatives=None) -> Function:
    """The Function of ``outputs`` (graph nodes) over the variables ``params`` (names)."""
    import hashlib

    params = tuple(params)
    outputs = tuple(as_node(o) for o in outputs)
    names = tuple(names) if names is not None else tuple(f"Out {k}" for k in range(len(outputs)))
    derivatives = dict(derivatives or {})
    if len(names) != len(outputs) or len(set(names)) != len(names):
        raise ValueError("a function needs one unique name per output")
    free = variables(outputs) - set(params)
    if free:
        raise ValueError(f"function {label!r} reads undeclared inputs {sorted(free)}")
    text = "\n".join([label, repr(params), repr(names), repr(sorted(derivatives.items())),
                      structural_key(outputs)])
    key = hashlib.sha1(text.encode()).hexdigest()[:16]
    fn = _FUNCTIONS.get(key)
    if fn is None:
        fn = _FUNCTIONS[key] = Function(label, params, outputs, names, derivatives, key)
    return fn


def call(fn: Function, k: int, args) -> Node:
    """Output ``k`` of ``fn`` at ``args`` (one graph node per output; the emitters make one
    group node per (fn, args) and take each output from it)."""
    args = tuple(as_node(a) for a in args)
    if len(args) != len(fn.params):
        raise ValueError(f"{fn.label} takes {len(fn.params)} arguments, got {len(args)}")
    if not 0 <= k < len(fn.outputs):
        raise ValueError(f"{fn.label} has no output {k}")
    return Node("call", args, name=f"{fn.key}:{k}")


def function_of(node: Node) -> tuple[Function, int]:
    """(Function, output index) of a 'call' node."""
    key, k = node.name.rsplit(":", 1)
    return _FUNCTIONS[key], int(k)


def inline(outputs) -> list[Node]:
    """``outputs`` with every call replaced by the function's graph at its arguments."""
    memo: dict[int, Node] = {}
    for n in topological(outputs):
        if n.op in ("const", "var"):
            memo[n.id] = n
            continue
        args = tuple(memo[a.id] for a in n.args)
        if n.op == "call":
            fn, k = function_of(n)
            body = inline([fn.outputs[k]])[0]
            memo[n.id] = substitute(body, dict(zip(fn.params, args)))
        else:
            memo[n.id] = n if args == n.args else _rebuild(n, args)
    return [memo[o.id] for o in outputs]


# -- derived helpers (expanded into the core ops, so differentiation needs no new rules) ----

def clamp(x, lo=0.0, hi=1.0) -> Node:
    return minimum(maximum(x, lo), hi)


def mix(a, b, t) -> Node:
    """Linear interpolation a + (b - a) t (GLSL mix)."""
    a, b = as_node(a), as_node(b)
    return a + (b - a) * t


def smoothstep(e0, e1, x) -> Node:
    """GLSL smoothstep: 0 below e0, 1 above e1, C1 cubic between."""
    t = clamp((as_node(x) - e0) / (as_node(e1) - e0))
    return t * t * (3.0 - 2.0 * t)


def wrap(x, lo, hi) -> Node:
    """Floored modulo into [lo, hi): lo + (x - lo) - (hi - lo) * floor((x - lo) / (hi - lo))."""
    x, lo, hi = as_node(x), as_node(lo), as_node(hi)
    w = hi - lo
    r = x - lo
    return lo + (r - w * floor(r / w))


pi = math.pi


def topological(outputs) -> list[Node]:
    """Every node reachable from ``outputs``, arguments before users (sorted by id)."""
    seen: dict[int, Node] = {}
    stack = list(outputs)
    while stack:
        n = stack.pop()
        if n.id in seen:
            continue
        seen[n.id] = n
        stack.extend(n.args)
    return [seen[k] for k in sorted(seen)]


def variables(outputs) -> set[str]:
    """Names of the 'var' nodes the outputs depend on."""
    return {n.name for n in topological(outputs) if n.op == "var"}


def substitute(node: Node, mapping: dict[str, Node]) -> Node:
    """Replace 'var' nodes by name (e.g. x -> f(q(u, v))), rebuilding only what changes."""
    mapping = {k: as_node(v) for k, v in mapping.items()}
    memo: dict[int, Node] = {}
    for n in topological([node]):
        if n.op == "var":
            memo[n.id] = mapping.get(n.name, n)
        elif n.op == "const":
            memo[n.id] = n
        else:
            args = tuple(memo[a.id] for a in n.args)
            memo[n.id] = n if args == n.args else _rebuild(n, args)
    return memo[node.id]


def _rebuild(n: Node, args: tuple) -> Node:
    if n.op == "call":
        return Node("call", args, name=n.name)
    return apply(n.op, *args)


def _structural_order(outputs) -> list[Node]:
    """Every node reachable from ``outputs``, arguments before users, in an order given by the
    structure alone (depth first, arguments left to right): unlike ``topological`` it does not
    depend on which nodes happened to be made first, so a graph built again after its nodes were
    freed (``Node._table`` is weak) has the same key."""
    order: list[Node] = []
    seen: set[int] = set()
    for output in outputs:
        if output.id in seen:
            continue
        seen.add(output.id)
        stack = [(output, iter(output.args))]
        while stack:
            node, args = stack[-1]
            for a in args:
                if a.id not in seen:
                    seen.add(a.id)
                    stack.append((a, iter(a.args)))
                    break
            else:  # every argument placed: the node follows them
                stack.pop()
                order.append(node)
    return order


def structural_key(outputs) -> str:
    """A text form of the graph independent of node ids and of what was built before: the
    basis of content hashes."""
    order = _structural_order(outputs)
    index = {n.id: i for i, n in enumerate(order)}
    lines = []
    for n in order:
        if n.op == "const":
            lines.append(f"c {n.value!r}")
        elif n.op == "var":
            lines.append(f"v {n.name}")
        elif n.op == "call":  # the name carries the function's content hash
            lines.append(f"call {n.name} " + " ".join(str(index[a.id]) for a in n.args))
        else:
            lines.append(n.op + " " + " ".join(str(index[a.id]) for a in n.args))
    lines.append("out " + " ".join(str(index[o.id]) for o in outputs))
    return "\n".join(lines)


_graph = sys.modules[__name__]  # handed to the records' simplify rules, which build nodes
