"""The side-by-side comparison of analytic bump, true displacement and Blender's Bump node:
scene, data views, error poster, metrics (Blender side; the mathematics is in core)."""

from . import poster, report, run, scene, views  # noqa: F401
