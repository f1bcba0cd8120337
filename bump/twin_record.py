# SPDX-License-Identifier: GPL-3.0-or-later
"""The displaced twin's record: what the add-on keeps on a twin object, read and written here
only.  Three custom properties of the object, under the names files saved before this record
already use (so that they load as they are):

- ``TWIN_KEY``: the object is a twin, its teapot there or deleted (not its AB Displace
  modifier, which Copy Modifiers puts on any object, nor its ``source`` pointer, which a
  deleted teapot clears);
- ``PIXEL_SIZE_KEY``: an adaptive twin's tolerance in pixels (absent: a uniform twin);
- ``INPUTS_KEY``: what its plan was made from (``twin_plan.plan_inputs``, as JSON).

What its mesh was built from (the teapot's parts and size, an adaptive plan) stays on the mesh,
where ``mesh.build`` and ``mesh.adaptive`` write it."""

from __future__ import annotations

import dataclasses
import json

TWIN_KEY = "analytic_bump_twin"
PIXEL_SIZE_KEY = "analytic_bump_pixel_size"
INPUTS_KEY = "analytic_bump_plan_inputs"


@dataclasses.dataclass(frozen=True)
class TwinRecord:
    """One twin's record: ``tagged`` (the object is a twin), ``pixel_size`` (adaptive: the
    tolerance it was planned for; None: uniform), ``plan_inputs`` (what the plan was made
    from; None when unknown)."""

    tagged: bool = False
    pixel_size: float | None = None
    plan_inputs: dict | None = None

    @property
    def adaptive(self) -> bool:
        return self.pixel_size is not None


def read(ob) -> TwinRecord:
    """``ob``'s record (an empty one for None or an object that is not a twin)."""
    if ob is None:
        return TwinRecord()
    pixel_size = ob.get(PIXEL_SIZE_KEY)
    text = ob.get(INPUTS_KEY)
    try:
        inputs = json.loads(text) if isinstance(text, str) else None
    except ValueError:
        inputs = None
    return TwinRecord(tagged=bool(ob.get(TWIN_KEY)),
                      pixel_size=None if pixel_size is None else float(pixel_size),
                      plan_inputs=inputs if isinstance(inputs, dict) else None)


def write(ob, record: TwinRecord) -> None:
    """Store ``record`` on ``ob`` (a uniform record removes the adaptive keys)."""
    if record.tagged:
        ob[TWIN_KEY] = True
    elif TWIN_KEY in ob:
        del ob[TWIN_KEY]
    if record.pixel_size is None:
        for key in (PIXEL_SIZE_KEY, INPUTS_KEY):
            if key in ob:
                del ob[key]
        return
    ob[PIXEL_SIZE_KEY] = float(record.pixel_size)
    if record.plan_inputs is None:
        if INPUTS_KEY in ob:
            del ob[INPUTS_KEY]
    else:
        ob[INPUTS_KEY] = json.dumps(record.plan_inputs)


def tag(ob) -> None:
    """Mark ``ob`` a twin, the rest of its record as it is."""
    ob[TWIN_KEY] = True


def is_tagged(ob) -> bool:
    return ob is not None and bool(ob.get(TWIN_KEY))


def is_twin(ob) -> bool:
    """Whether ``ob`` is a displaced twin (its teapot there or deleted): tagged, or, in a file
    from before the tag, following a teapot (``twin.tag_untagged_twins`` tags those on load)."""
    return ob is not None and (is_tagged(ob) or ob.analytic_bump.source is not None)


def is_orphan(ob) -> bool:
    """A displaced twin whose teapot was deleted: it keeps its AB Displace modifier and its
    material as they were (``animation.mute_orphaned_drivers``), with no settings to follow."""
    return ob is not None and ob.analytic_bump.source is None and ob.type == "MESH" and is_tagged(ob)


def orphan_message(ob) -> str:
    """What the operators say when asked to work on a twin whose teapot was deleted."""
    return (f"{ob.name!r} is the twin of a deleted teapot: with no patches or settings to follow it "
            "is kept as it was (add the twin again from a teapot)")
