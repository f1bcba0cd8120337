# SPDX-License-Identifier: GPL-3.0-or-later
"""The panel's reports on an object's height settings (core.fold, core.seams), cached per
settings so that drawing stays cheap."""

from ..bump import sync
from ..core import fold, seams
from ..mesh import build

# A coarser grid than the comparison's (core.fold.RESOLUTION): 32 x 17^2 points, ~0.05-0.1 s
# per new setting, so that dragging a slider stays responsive.
PANEL_RESOLUTION = 16
# Distinct settings kept per report before the cache starts afresh (a slider drag makes many).
CACHE_SIZE = 32


def per_settings(report):
    """``report_for(ob)``: ``report(height_settings, size, patch_set)`` of ``ob``'s height
    settings, the size it was added at (a fold depends on d against the surface's curvature) and
    its patches (the teapot's for a mesh that records none), computed once per distinct
    settings, size and patches (None if they are invalid)."""
    cache: dict = {}

    def report_for(ob):
        try:
            hs = sync.height_settings(ob)
        except ValueError:
            return None
        patch_set = _patch_set(ob)
        size = teapot_size(ob)
        key = (repr(hs), size, None if patch_set is None else patch_set.key)
        if key not in cache:
            if len(cache) > CACHE_SIZE:
                cache.clear()
            cache[key] = report(hs, size, patch_set)
        return cache[key]

    return report_for


def teapot_size(ob) -> float:
    """The size the teapot was added at (1 for a mesh that does not say)."""
    stored = ob.data.get(build.PARAMETERS_KEY) if ob.type == "MESH" else None
    return float(stored["size"]) if stored is not None else 1.0


def _patch_set(ob):
    try:
        return build.object_patch_set(ob)
    except ValueError:  # an unreadable record: the panel shows no report rather than fail
        return None


fold_report_for = per_settings(lambda hs, size, ps: fold.fold_report(hs, PANEL_RESOLUTION, size=size, patch_set=ps))
seam_report_for = per_settings(lambda hs, size, ps: seams.seam_report(hs, patch_set=ps))
