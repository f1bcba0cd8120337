# SPDX-License-Identifier: GPL-3.0-or-later
"""The panel's reports on an object's height settings (core.fold, core.seams), cached per
settings so that drawing stays cheap."""

from ..bump import sync
from ..core import fold, seams

# A coarser grid than the comparison's (core.fold.RESOLUTION): 32 x 17^2 points, ~0.05-0.1 s
# per new setting, so that dragging a slider stays responsive.
PANEL_RESOLUTION = 16
# Distinct settings kept per report before the cache starts afresh (a slider drag makes many).
CACHE_SIZE = 32


def per_settings(report):
    """``report_for(ob)``: ``report(height_settings)`` of ``ob``'s height settings, computed once
    per distinct settings (None if they are invalid)."""
    cache: dict = {}

    def report_for(ob):
        try:
            hs = sync.height_settings(ob)
        except ValueError:
            return None
        key = repr(hs)
        if key not in cache:
            if len(cache) > CACHE_SIZE:
                cache.clear()
            cache[key] = report(hs)
        return cache[key]

    return report_for


fold_report_for = per_settings(lambda hs: fold.fold_report(hs, PANEL_RESOLUTION))
seam_report_for = per_settings(seams.seam_report)
