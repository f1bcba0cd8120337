"""Core tests import ``analytic_bump.core`` from the source tree (loaded by tests/conftest.py);
they must not import bpy."""
