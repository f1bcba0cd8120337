"""The user interface: the 3D View sidebar panel, presets, preferences, long-job runner."""

from . import jobs, panel, preferences, presets, twin_panel

CLASSES = (*preferences.CLASSES, *jobs.CLASSES, *presets.CLASSES, *panel.CLASSES, *twin_panel.CLASSES)
