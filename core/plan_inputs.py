"""What an adaptive twin's plan was made from, and what of it has changed since (pure Python).

A plan holds for the scene camera, the frame size, the twin's placement, the height settings and
the teapot's size and parts it was made for.  The Blender side records those as plain values
(``bump.twin_plan.plan_inputs``) when it plans; ``differences`` says, in words, which of them
differ now: the sidebar's "out of date" lines and ``bump.twin_plan.out_of_date``.
"""

from __future__ import annotations

import math

# What each recorded input is, as the panel says it when it changed (in this order).
CHANGES = {
    "camera": "the camera moved or changed",
    "frame": "the render size changed",
    "twin": "the twin moved",
    "height": "the height settings changed",
    "teapot": "the teapot's size or parts changed",
}
# How the panel says it where an input is gone altogether (the others: as changed).
GONE = {"camera": "the scene has no camera now"}
# And where the twin's own vertices were moved since it was built (Edit Mode, Apply Scale): the
# plan's bound no longer holds, and Re-plan builds the mesh again from the patches.
EDITED = "the twin's mesh was edited (Re-plan builds it again)"
# Floats are compared to within this, relative and absolute: values come back from a JSON custom
# property exactly (repr round-trips), and matrix_world of an object that did not move is
# recomputed to the same float32 bits; 1e-6 of a unit is far below anything a plan resolves.
TOLERANCE = 1e-6


def differences(recorded: dict, current: dict) -> list[str]:
    """The ``CHANGES`` phrases of the inputs in ``recorded`` that ``current`` holds otherwise, or
    lacks (``GONE``'s phrase where it has one); inputs ``recorded`` does not have are not
    compared (a plan recorded with fewer)."""
    return [GONE.get(key, phrase) if key not in current else phrase for key, phrase in CHANGES.items()
            if key in recorded and (key not in current or not same(recorded[key], current[key]))]


def same(a, b) -> bool:
    """Equal plain values (dicts, lists or tuples, numbers, strings, None), numbers to within
    ``TOLERANCE``; a list equals a tuple of the same items (JSON has no tuples)."""
    if isinstance(a, dict) or isinstance(b, dict):
        return isinstance(a, dict) and isinstance(b, dict) and a.keys() == b.keys() \
            and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
        return isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)) and len(a) == len(b) \
            and all(same(x, y) for x, y in zip(a, b))
    if _number(a) and _number(b):
        return math.isclose(a, b, rel_tol=TOLERANCE, abs_tol=TOLERANCE)
    return type(a) is type(b) and a == b


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)
