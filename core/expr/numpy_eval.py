"""The numpy backend: evaluate expression-graph outputs on float64 arrays.

Edge cases follow Blender's Math node (see ``graph``), so this is the reference the node trees
are tested against: x/0 = 0, sqrt(x<0) = 0, pow(x<0, non-integer) = 0.
"""

from __future__ import annotations

import numpy as np

from .graph import function_of, topological
from .white_noise import white_noise3


def _safe_div(a, b):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b != 0.0, a / np.where(b != 0.0, b, 1.0), 0.0)


def _safe_pow(a, b):
    # Blender's safe_powf: negative base with a non-integer exponent gives 0.
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ok = (a >= 0.0) | (np.floor(b) == b)
        return np.where(ok, np.power(np.where(ok, a, 1.0), b), 0.0)


_OPS = {
    "add": np.add,
    "sub": np.subtract,
    "mul": np.multiply,
    "div": _safe_div,
    "pow": _safe_pow,
    "min": np.minimum,
    "max": np.maximum,
    "lt": lambda a, b: (a < b).astype(np.float64),
    "neg": np.negative,
    "sin": np.sin,
    "cos": np.cos,
    "exp": np.exp,
    "sqrt": lambda a: np.sqrt(np.maximum(a, 0.0)),
    "abs": np.abs,
    "floor": np.floor,
    "fract": lambda a: a - np.floor(a),
    "sign": np.sign,
    "hash3": white_noise3,
}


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
