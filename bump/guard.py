# SPDX-License-Identifier: GPL-3.0-or-later
"""Refuse a bad value set on ``Object.analytic_bump``: NaN, ±inf, or outside its range in
``core.options`` (from Python, a driver of the user's own, a preset or the panel).

Blender gives an update callback no way to refuse an assignment, and a hard min/max would
clamp silently (NaN it does not even clamp).  So each numeric setting's callback is wrapped:
a value that fails ``core.options`` is put back to the last value the settings accepted,
the reason goes into the settings' ``error`` (the panel shows it; a script can read it) and
onto the console, and nothing downstream runs: the nodes keep what they had.  The accepted
values are kept in ``ACCEPTED`` (a hidden string property, so they are saved with the file
and follow undo).
"""

from __future__ import annotations

import json

from ..core import mapping, options
from . import mapping as bump_mapping
from .properties import plain_value

ACCEPTED = "accepted_values"  # hidden StringProperty of the settings: {name: last accepted value}
_restoring = 0
_REFUSED = ": refused, "


def _accepted(s) -> dict:
    try:
        return json.loads(getattr(s, ACCEPTED) or "{}")
    except ValueError:
        return {}


def _stored(value):
    return list(value) if isinstance(value, tuple) else value


def _remember(s, name, value) -> None:
    known = _accepted(s)
    value = _stored(value)
    if known.get(name) != value:
        known[name] = value
        setattr(s, ACCEPTED, json.dumps(known))


def _previous(s, name):
    """The value to put back: the last accepted one; for settings never accepted in this file
    (an older file), what the others imply (L from Scale/Rotation/Shear and back), else the
    property's default."""
    known = _accepted(s)
    if name in known:
        return known[name]
    if name in bump_mapping.MAPPING_NAMES:
        su, sv, r, k = mapping.decompose(tuple(s.matrix))
        shear = max(-options.SHEAR_LIMIT, min(options.SHEAR_LIMIT, k))
        return {"scale": (su, sv), "rotation": r, "shear": shear}[name]
    if name == "matrix":
        return mapping.compose(s.scale[0], s.scale[1], s.rotation, s.shear)
    prop = s.bl_rna.properties[name]
    return tuple(prop.default_array) if getattr(prop, "is_array", False) else prop.default


def refusal(s, name, value) -> str:
    """Why ``value`` of setting ``name`` cannot be taken ('' when it can)."""
    try:
        options.check(name, value)
        if name in bump_mapping.MAPPING_NAMES:
            bump_mapping.composed(s)
    except ValueError as exc:
        return str(exc)
    return ""


def refuse(s, name, message) -> None:
    """Put ``name`` back to its previous value and say why."""
    global _restoring
    old = _previous(s, name)
    _restoring += 1
    try:
        setattr(s, name, old)
    finally:
        _restoring -= 1
    text = f"{message}{_REFUSED}{options.OPTIONS[name].label} kept at {_shown(old)}"
    s.error = text
    print(f"Analytic Bump: {s.id_data.name}: {text}")


def _shown(value) -> str:
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(f"{v:g}" for v in value) + ")"
    return f"{value:g}"


def guarded(name, callback):
    """``callback`` run only for a value of ``name`` that ``core.options`` accepts."""

    def update(self, context):
        if _restoring:
            return
        value = plain_value(getattr(self, name))
        if not bump_mapping.is_composing():  # Scale/Rotation/Shear following L: derived, not set
            message = refusal(self, name, value)
            if message:
                refuse(self, name, message)
                return
        if _REFUSED in self.error and _accepted(self).get(name) == _stored(value):
            return  # the put-back value again (an element assignment calls twice): keep the message
        _remember(self, name, value)
        if callback is not None:
            callback(self, context)

    return update


__all__ = ["ACCEPTED", "guarded", "refusal", "refuse"]
