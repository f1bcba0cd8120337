"""Symbolic differentiation of expression graphs (reverse mode), and crease detection.

``gradient(node, names)`` runs one adjoint sweep (reverse-mode automatic differentiation, done
symbolically: every adjoint is itself a graph node), so all partial derivatives come out of a
single pass and share their subexpressions through the graph's hash-consing.  New nodes are
tagged with the stage "gradient".

Derivative conventions (each operation's ``derivative`` in ``ops``, matching the Blender
Math-node semantics of ``graph``):

* floor, sign, lt: derivative 0 (they are piecewise constant); fract' = 1;
* abs' = sign; min/max pass the adjoint to the selected argument (selection by ``lt``);
* sqrt' = 0.5 / sqrt(x) with Blender's safe divide, so it is 0 where sqrt(x) = 0;
* div: d(a/b) = da / b - (a/b) db / b, both safe divides (0 where b = 0, like the value);
* pow with a constant exponent c: c a^(c-1) for a positive integer c, otherwise
  c (a^c) / a with safe divide (0 at a = 0, where the true derivative is 0 or infinite).

``switching_distance`` estimates, for numeric tests, how far each point is from the nearest
place where some node of the graph switches branch (a crease or jump), so finite differences
can skip those points.
"""

from __future__ import annotations

import numpy as np

from . import graph as g
from .graph import Node, stage
from .ops import OPS

# ops whose derivative is identically zero (piecewise constant): nothing flows through them
_ZERO_DERIVATIVE = frozenset({"const"} | {op.name for op in OPS.values() if op.derivative is None})

# ops that switch branch (the record's ``switch`` says where)
NON_SMOOTH = frozenset(op.name for op in OPS.values() if op.switch is not None)


def _active(order: list[Node], names: frozenset) -> set[int]:
    """Ids of nodes whose value depends differentiably on one of ``names``."""
    active: set[int] = set()
    for n in order:
        if n.op == "var":
            if n.name in names:
                active.add(n.id)
        elif n.op not in _ZERO_DERIVATIVE and any(a.id in active for a in n.args):
            active.add(n.id)
    return active


def _local(n: Node, adj: Node, active: set[int]):
    """Contributions (argument, piece, negated) of node ``n`` with adjoint ``adj`` to its
    active arguments: the argument's adjoint gains -piece if ``negated`` else +piece (signs
    are carried, not built as neg nodes, so a - b and -a fold into the accumulation as sub).
    Every piece is built before any is accumulated."""
    if n.op == "call":  # through the function's own derivative outputs
        fn, k = g.function_of(n)
        out = []
        for j, a in enumerate(n.args):
            if a.id in active:
                index = fn.derivatives.get((k, j))
                if index is None:
                    raise ValueError(f"{fn.label}: output {fn.names[k]!r} has no derivative "
                                     f"with respect to {fn.params[j]!r}")
                out.append((a, g.mul(adj, g.call(fn, index, n.args)), False))
        return out
    rule = OPS[n.op].derivative
    return [(a, *rule(g, n, adj, k)) for k, a in enumerate(n.args) if a.id in active]


def _accumulate(prev, piece: Node, negated: bool):
    """(node, sign) + (-1)^negated piece, as (node, negative?) with no neg nodes."""
    if prev is None:
        return piece, negated
    node, neg = prev
    if neg == negated:
        return g.add(node, piece), neg
    # -node + piece  or  node - piece
    return (g.sub(piece, node), False) if neg else (g.sub(node, piece), False)


def gradient(node: Node, names) -> tuple[Node, ...]:
    """Partial derivatives of ``node`` with respect to the input variables ``names``.

    Returns one node per name, in order (the constant 0 for a name the node does not depend on).
    Derivatives through piecewise-constant ops are 0, so e.g. ``wrap`` has derivative 1.
    """
    names = tuple(names)
    node = g.as_node(node)
    order = g.topological([node])
    active = _active(order, frozenset(names))
    # adjoint of a node = +-node (sign carried separately, applied once at the end)
    adjoint: dict[int, tuple[Node, bool]] = {}
    with stage("gradient"):
        if node.id in active:
            adjoint[node.id] = (g.const(1.0), False)
        for n in reversed(order):
            entry = adjoint.get(n.id)
            if entry is None or n.op == "var":
                continue
            adj, negative = entry
            for arg, piece, negated in _local(n, adj, active):
                if arg.id in active:
                    adjoint[arg.id] = _accumulate(adjoint.get(arg.id), piece, negated != negative)
        zero = g.const(0.0)
        inputs = {n.name: n for n in order if n.op == "var"}
        out = []
        for name in names:
            entry = adjoint.get(inputs[name].id) if name in inputs else None
            if entry is None:
                out.append(zero)
            else:
                out.append(g.neg(entry[0]) if entry[1] else entry[0])
    return tuple(out)


def function(label: str, params, build, differentiable=(), names=None) -> g.Function:
    """A ``graph.Function`` of ``build(*vars)`` (one node or a tuple) over ``params`` (names),
    with the derivatives of every output with respect to ``differentiable`` (a subset of
    ``params``) appended as further outputs, named "d<name>/d<param>", so that
    ``gradient`` can differentiate through a call.  A call whose other arguments depend on the
    differentiation variables raises ValueError in ``gradient``."""
    params = tuple(params)
    differentiable = tuple(differentiable)
    if not set(differentiable) <= set(params):
        raise ValueError("differentiable parameters must be parameters")
    outs = build(*(g.var(p) for p in params))
    outs = tuple(outs) if isinstance(outs, (tuple, list)) else (outs,)
    names = tuple(names) if names is not None else tuple(f"Out {k}" for k in range(len(outs)))
    all_outputs, all_names, derivatives = list(outs), list(names), {}
    for k, out in enumerate(outs):
        for p, d in zip(differentiable, gradient(out, differentiable)):
            derivatives[(k, params.index(p))] = len(all_outputs)
            all_outputs.append(d)
            all_names.append(f"d{names[k]}/d{p}")
    return g.define_function(label, params, all_outputs, all_names, derivatives)


# -- crease detection for numeric checks ---------------------------------------------------

def switching_functions(outputs, singular: bool = True) -> list[tuple[Node, tuple]]:
    """(node, parts) pairs: ``node`` changes branch where s crosses its switch, with
    s = parts[0] (one part) or parts[0] - parts[1] (two parts).

    For floor/fract the switch is where s is an integer; for the others where s = 0
    (abs/sign: the argument; min/max/lt: a - b).  With ``singular``, also the places where the
    derivative is unbounded or the Blender guards kick in: div (denominator), sqrt (argument),
    pow with a non-integer or negative exponent (base).  No graph nodes are created.
    """
    out = []
    for n in g.topological(g.inline(outputs)):  # creases inside functions count too
        op = OPS.get(n.op)  # None for const and var
        if op is None:
            continue
        if op.switch in ("integer", "zero"):
            out.append((n, (n.args[0],)))
        elif op.switch == "order":
            out.append((n, n.args))
        elif singular and op.singular is not None:
            part = op.singular(n)
            if part is not None:
                out.append((n, (part,)))
    return out


def switching_distance(outputs, env: dict, names, singular: bool = True) -> np.ndarray:
    """Estimated distance, in the space of the inputs ``names``, from each point of ``env`` to
    the nearest switching surface of any non-smooth node reachable from ``outputs``.

    Each switching function s is linearised: distance = |s - switch| / |grad s|, with grad s
    from ``gradient`` (its own creases ignored: that is a first-order estimate, good for
    excluding thin bands around creases in finite-difference tests).  Switches whose function
    does not depend on ``names`` at all (e.g. a clamp of a parameter) cannot be crossed by
    moving the inputs and are ignored.  Returns +inf where nothing switches.
    """
    from .numpy_eval import evaluate  # local: keeps diff importable without numpy_eval

    names = tuple(names)
    pairs = switching_functions(outputs, singular)
    shape = np.broadcast_shapes(*(np.shape(v) for v in env.values())) if env else ()
    best = np.full(shape, np.inf)
    parts = {}  # part node id -> (node, its gradient nodes)
    for _, ps in pairs:
        for p in ps:
            if p.id not in parts:
                parts[p.id] = (p, gradient(p, names))
    live = {i for i, (_, gr) in parts.items() if not all(g.is_const(d, 0.0) for d in gr)}
    nodes, index = [], {}
    for i in live:
        p, gr = parts[i]
        index[i] = len(nodes)
        nodes.append(p)
        nodes.extend(gr)
    values = evaluate(nodes, env) if nodes else []
    k = 1 + len(names)

    def value_and_grad(p):
        if p.id not in live:  # does not move with the inputs
            return evaluate([p], env)[0], None
        j = index[p.id]
        return values[j], values[j + 1:j + k]

    for n, ps in pairs:
        if not any(p.id in live for p in ps):
            continue  # the switch does not move with these inputs: it cannot be crossed
        s, gs = value_and_grad(ps[0])
        gs = list(gs) if gs is not None else [0.0] * len(names)
        if len(ps) == 2:
            s2, gs2 = value_and_grad(ps[1])
            s = s - s2
            if gs2 is not None:
                gs = [a - b for a, b in zip(gs, gs2)]
        rate = np.sqrt(sum(v * v for v in gs))
        if OPS[n.op].switch == "integer":
            s = s - np.floor(s + 0.5)
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(rate > 0, np.abs(s) / rate, np.where(s == 0, 0.0, np.inf))
        best = np.minimum(best, d)
    return best


__all__ = ["gradient", "function", "switching_functions", "switching_distance", "NON_SMOOTH"]
