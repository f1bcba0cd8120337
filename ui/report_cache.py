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
    """``report_for(ob)``: ``report(height_settings, patch_set)`` of ``ob``'s height settings
    and patches (the teapot's for a mesh that records none), computed once per distinct
    settings and patches (None if they are invalid)."""
    cache: dict = {}

    def report_for(ob):
        try:
            hs = sync.height_settings(ob)
        except ValueError:
            return None
        patch_set = _patch_set(ob)
        key = (repr(hs), None if patch_set is None else patch_set.key)
        if key not in cache:
            if len(cache) > CACHE_SIZE:
                cache.clear()
            cache[key] = report(hs, patch_set)
        return cache[key]

    return report_for


def _patch_set(ob):
    data = getattr(ob, "data", None)
    if data is None or not hasattr(data, "get") or data.get(build.PARAMETERS_KEY) is None:
        return None
    try:
        return build.patch_set_of(data)
    except ValueError:
        return None


fold_report_for = per_settings(lambda hs, ps: fold.fold_report(hs, PANEL_RESOLUTION, patch_set=ps))
seam_report_for = per_settings(lambda hs, ps: seams.seam_report(hs, patch_set=ps))
