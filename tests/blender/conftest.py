"""Blender-side fixtures: real bpy, the add-on built with Blender's own extension builder,
installed from the zip into a throw-away user folder and enabled; a clean scene per test."""

import importlib
import os
import subprocess
import sys
import tempfile

import pytest

# Blender reads HOME once, when bpy is first imported: point it at a throw-away folder so that
# the tests never touch the user's Blender configuration.
_HOME = tempfile.mkdtemp(prefix="analytic_bump_home_")
os.environ["HOME"] = _HOME

from ..conftest import REPO, STRICT  # noqa: E402

if STRICT:
    # tools/test.sh and CI: no bpy, or a bpy that does not import, is an error of the run
    # (pytest reports the ImportError and exits non-zero), never a silent skip.
    import bpy
else:
    bpy = pytest.importorskip("bpy", reason="tests/blender needs the bpy module (pip install bpy)")


def extension_cli() -> str:
    """Blender's extension validator/builder, shipped inside Blender (and the bpy wheel)."""
    return os.path.join(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli", "blender_ext.py")


def run_extension_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, extension_cli(), *args], capture_output=True, text=True)


@pytest.fixture(scope="session")
def built_zip():
    out = tempfile.mkdtemp(prefix="analytic_bump_build_")
    r = run_extension_cli("build", "--source-dir", str(REPO), "--output-dir", out)
    assert r.returncode == 0, r.stdout + r.stderr
    zips = [f for f in os.listdir(out) if f.endswith(".zip")]
    assert len(zips) == 1, zips
    return os.path.join(out, zips[0])


@pytest.fixture(scope="session")
def addon(built_zip):
    """The installed, enabled extension module (``bl_ext.user_default.analytic_bump``)."""
    result = bpy.ops.extensions.package_install_files(
        repo="user_default", filepath=built_zip, enable_on_install=True
    )
    assert result == {"FINISHED"}, result
    return importlib.import_module("bl_ext.user_default.analytic_bump")


@pytest.fixture
def clean_scene(addon):
    """An empty scene with the add-on enabled; Cycles on the CPU."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    return scene


def addon_modules(addon, **aliases):
    """A namespace of the installed add-on's modules: ``addon_modules(addon, sync="bump.sync")``
    gives ``.sync`` = ``bl_ext.user_default.analytic_bump.bump.sync``."""
    import types

    return types.SimpleNamespace(**{alias: importlib.import_module(f"{addon.__name__}.{dotted}")
                                    for alias, dotted in aliases.items()})
