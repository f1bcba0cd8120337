# SPDX-License-Identifier: GPL-3.0-or-later
"""Analytic Bump: the Utah teapot from its Bezier patches, bump-mapped from the analytic gradient
of a height pattern and compared with true displacement.

This file only registers and unregisters.  bpy is imported lazily, inside ``register``, so that
the Blender-independent mathematics in ``core`` can be imported (by tests, benchmarks) without
Blender.
"""


def register():
    from . import registration

    registration.register()


def unregister():
    from . import registration

    registration.unregister()
