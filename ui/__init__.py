"""The 3D View sidebar panel."""

from .panel import CLASSES  # noqa: F401
