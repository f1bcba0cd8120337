# SPDX-License-Identifier: GPL-3.0-or-later
"""The metrics as a text table (for the script's output and the README), and as JSON."""

import math

from .scene import LABELS, METHODS


def json_safe(obj):
    """``obj`` with NaN/inf floats as None (JSON has no NaN/inf: they are written as null)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def _deg(x):
    return "—" if x is None else f"{x:.3f}°"


def table(metrics: dict, markdown: bool = False) -> str:
    head = ["method", "median", "p95", "max", "render s", "triangles", "NaN px"]
    rows = []
    for m in [m for m in METHODS if m in metrics["methods"]] + [m for m in metrics["methods"] if m not in METHODS]:
        e = metrics["methods"][m]
        a = e["angle_deg"]
        rows.append([LABELS.get(m, m), _deg(a["median"]), _deg(a["p95"]), _deg(a["max"]), f"{e['render_s']:.2f}",
                     f"{e['triangles']:,}", str(e["nan_pixels"])])
    fold = metrics.get("fold")
    note = [] if not fold else [
        f"The exact surface p + d·n folds on {100 * fold['folded']:.3g}% and turns grazing (tilt >= "
        f"{fold['grazing_tilt_deg']:g}°) on {100 * fold['grazing']:.3g}% of the teapot's area."]
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines + note)
    widths = [max(len(str(r[i])) for r in [head] + rows) for i in range(len(head))]
    fmt = "  ".join("{:<%d}" % w if i == 0 else "{:>%d}" % w for i, w in enumerate(widths))
    return "\n".join([fmt.format(*head)] + [fmt.format(*r) for r in rows] + note)
