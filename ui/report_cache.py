# SPDX-License-Identifier: GPL-3.0-or-later
"""The panel's reports on an object's height settings (core.fold, core.seams), cached per
settings so that drawing stays cheap."""

from ..bump import sync
from ..core import fold, seams
from ..mesh import build as mesh_build

# A coarser grid than the comparison's (core.fold.RESOLUTION): 32 x 17^2 points, ~0.05-0.1 s
# per new setting, so that dragging a slider stays responsive.
PANEL_RESOLUTION = 16
# Distinct settings kept per report before the cache starts afresh (a slider drag makes many).
CACHE_SIZE = 32


def per_settings(report, sized: bool = False):
    """``report_for(ob)``: ``report(height_settings)`` of ``ob``'s height settings, computed once
    per distinct settings (None if they are invalid); ``sized``: ``report(height_settings,
    size)`` with the teapot's size (a fold depends on d against the teapot's curvature)."""
    cache: dict = {}

    def report_for(ob):
        try:
            hs = sync.height_settings(ob)
        except ValueError:
            return None
        args = (hs, teapot_size(ob)) if sized else (hs,)
        key = repr(args)
        if key not in cache:
            if len(cache) > CACHE_SIZE:
                cache.clear()
            cache[key] = report(*args)
        return cache[key]

    return report_for


def teapot_size(ob) -> float:
    """The size the teapot was added at (1 for a mesh that does not say)."""
    stored = ob.data.get(mesh_build.PARAMETERS_KEY) if ob.type == "MESH" else None
    return float(stored["size"]) if stored is not None else 1.0


fold_report_for = per_settings(lambda hs, size: fold.fold_report(hs, PANEL_RESOLUTION, size=size), sized=True)
seam_report_for = per_settings(seams.seam_report)
