"""Progress on the mouse cursor for work that holds the interface (Blender's own way: nothing
else redraws until the operator returns): ``with shown(context) as progress:`` gives the
``progress(fraction)`` callback that the builders call."""

from __future__ import annotations

import contextlib

STEPS = 100  # the cursor counts to this


@contextlib.contextmanager
def shown(context):
    wm = context.window_manager
    wm.progress_begin(0, STEPS)
    try:
        yield lambda fraction: wm.progress_update(int(round(STEPS * fraction)))
    finally:
        wm.progress_end()
