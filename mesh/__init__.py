"""Blender-side mesh building: the teapot as a Mesh datablock (``build``) and the memory check
that refuses a mesh too large to fit (``memory``)."""

from . import build, memory  # noqa: F401
