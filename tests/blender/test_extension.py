"""The extension as users get it: Blender's own validator, the built zip, installed and enabled."""

from __future__ import annotations

import tomllib
import zipfile

import pytest

bpy = pytest.importorskip("bpy")

from ..conftest import REPO  # noqa: E402
from .conftest import run_extension_cli  # noqa: E402


def test_blender_validator_accepts_the_package():
    r = run_extension_cli("validate", str(REPO))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Success" in r.stdout + r.stderr


def test_manifest_contract():
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text())
    assert manifest["id"] == "analytic_bump"
    assert manifest["name"] == "Analytic Bump"
    assert manifest["type"] == "add-on"
    assert manifest["blender_version_min"] == "4.2.0"
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]


def test_zip_holds_the_add_on_and_nothing_else(built_zip):
    names = zipfile.ZipFile(built_zip).namelist()
    assert "blender_manifest.toml" in names and "__init__.py" in names
    assert "core/data/newell_teapot.txt" in names
    for unwanted in ("tests/", ".ci/", "scripts/", "bench/", "__pycache__", ".pyc", ".venvs/", "tools/", "docs/"):
        assert not [n for n in names if unwanted in n], unwanted


def test_installed_and_enabled_from_the_zip(addon):
    assert addon.__name__ == "bl_ext.user_default.analytic_bump"
    assert addon.__file__.startswith(bpy.utils.user_resource("EXTENSIONS"))
    import addon_utils

    assert addon_utils.check(addon.__name__)[1]  # enabled
    for op in ("mesh.primitive_bezier_teapot_add", "analytic_bump.add_bump_material",
               "analytic_bump.add_displaced_twin", "analytic_bump.compare"):
        category, name = op.split(".")
        assert hasattr(getattr(bpy.ops, category), name), op
    assert hasattr(bpy.types.Object, "analytic_bump")
    assert "AB_PT_main" in dir(bpy.types)


def test_package_imports_are_relative():
    """Blender imports the package as bl_ext.<repo>.analytic_bump: no absolute self-imports."""
    offenders = []
    for path in REPO.rglob("*.py"):
        rel = path.relative_to(REPO)
        if rel.parts[0] in ("tests", "scripts", "bench", ".venvs", "tools") or "site-packages" in rel.parts:
            continue
        text = path.read_text()
        if "import analytic_bump" in text or "from analytic_bump" in text or "bl_ext." in text:
            offenders.append(str(rel))
    assert not offenders, offenders


def test_unregister_and_register_again(addon):
    addon.unregister()
    assert not hasattr(bpy.types.Object, "analytic_bump")
    addon.register()
    assert hasattr(bpy.types.Object, "analytic_bump")

