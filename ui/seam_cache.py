# SPDX-License-Identifier: GPL-3.0-or-later
"""Seam reports for the panel, cached per settings so drawing stays cheap."""

from ..bump import sync
from ..core import seams

_cache: dict = {}


def report_for(ob):
    """The seam report of ``ob``'s height settings (None if they are invalid)."""
    try:
        hs = sync.height_settings(ob)
    except ValueError:
        return None
    key = repr(hs)
    if key not in _cache:
        if len(_cache) > 32:
            _cache.clear()
        _cache[key] = seams.seam_report(hs)
    return _cache[key]
