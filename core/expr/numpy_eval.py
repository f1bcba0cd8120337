"""The numpy backend: evaluate expression-graph outputs on float64 arrays.

Edge cases follow Blender's Math node (see ``graph``), so this is the reference the node trees
are tested against: x/0 = 0, sqrt(x<0) = 0, pow(x<0, non-integer) = 0.
"""

from __future__ import annotations

import numpy as np

from .graph import function_of, topological
from .ops import OPS

# op name -> its numpy implementation (the records' own; kept as a table for the tests that
# round every operation to float32)
_OPS = {op.name: op.numpy for op in OPS.values()}


def evaluate(outputs, env: dict) -> list[np.ndarray]:
    """Values of ``outputs`` (a sequence of Nodes) given ``env``: input name -> scalar or array.

    Arrays broadcast against each other; the results are float64 arrays of the broadcast shape.
    A missing input raises KeyError naming it.
    """
    outputs = list(outputs)
    values: dict[int, np.ndarray] = {}
    calls: dict[tuple, list] = {}  # (function, arguments) -> all its outputs, evaluated once
    shape = np.broadcast_shapes(*(np.shape(v) for v in env.values())) if env else ()
    with np.errstate(over="ignore", invalid="ignore"):
        for n in topological(outputs):
            if n.op == "const":
                values[n.id] = np.float64(n.value)
            elif n.op == "var":
                if n.name not in env:
                    raise KeyError(f"no value for input {n.name!r}")
                values[n.id] = np.asarray(env[n.name], dtype=np.float64)
            elif n.op == "call":
                fn, k = function_of(n)
                site = (fn.key, tuple(a.id for a in n.args))
                if site not in calls:
                    inner = dict(zip(fn.params, (values[a.id] for a in n.args)))
                    calls[site] = evaluate(fn.outputs, inner)
                values[n.id] = calls[site][k]
            else:
                values[n.id] = _OPS[n.op](*(values[a.id] for a in n.args))
    return [np.broadcast_to(values[o.id], shape).astype(np.float64) for o in outputs]


__all__ = ["evaluate"]
