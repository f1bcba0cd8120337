"""Shared test set-up.

``tests/core`` tests the Blender-independent mathematics and needs only numpy; ``tests/blender``
runs real Blender (the bpy module) with the add-on built, installed from its zip and enabled,
the way a user gets it.  Run everything with ``python -m pytest tests`` (see README).
"""

import importlib.util
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def load_source_package():
    """The repository itself imported as the package ``analytic_bump`` (no bpy needed: the root
    ``__init__`` imports bpy only inside ``register``)."""
    name = "analytic_bump"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(
        name, REPO / "__init__.py", submodule_search_locations=[str(REPO)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


load_source_package()


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """bpy 4.x can crash while the interpreter shuts down, after every test has passed; a crash
    there would turn a green run red (or hide the real exit status).  Once pytest has reported,
    leave with its own exit status and skip the interpreter's teardown."""
    if "bpy" in sys.modules:
        import os

        status = getattr(config, "_ab_exitstatus", None)
        if status is not None:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(int(status))


def pytest_sessionfinish(session, exitstatus):
    session.config._ab_exitstatus = exitstatus
