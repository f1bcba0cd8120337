"""Shared start-up for the headless scripts (render.py, compare.py, bench.py).

Each script runs both as ``blender -b --python-exit-code 1 -P scripts/X.py -- ARGS`` and as
``python scripts/X.py ARGS`` with the bpy module.  Either way the add-on is used the way a user
gets it: built into a zip by Blender's own extension builder, installed into a throw-away user
folder, enabled.  (The source tree is never imported directly.)

Errors the user can fix are one line on stderr and a non-zero exit status, never a traceback:
argument errors exit 2, ``ScriptError`` exits 1.
"""

from __future__ import annotations

import argparse
import importlib
import os
import subprocess
import sys
import tempfile

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ADDON_ID = "analytic_bump"


class ScriptError(Exception):
    """An error with a message for the user (printed as one line, exit status 1)."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a one-line error message (argparse's own prints the usage too)."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.stderr.flush()
        _exit(2)


def int_in(lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{value} is outside {lo}..{hi}")
        return value

    return parse


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_float(text: str) -> float:
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def script_args() -> list[str]:
    """The script's own arguments: after ``--`` under Blender, else sys.argv[1:]."""
    if "--" in sys.argv:
        return sys.argv[sys.argv.index("--") + 1 :]
    if _running_inside_blender():
        return []
    return sys.argv[1:]


def _running_inside_blender() -> bool:
    # Blender's own executable puts its options (-b, -P script) in sys.argv.
    return any(a in ("-b", "--background", "-P", "--python") for a in sys.argv[1:])


def output_file(path: str, suffix: str) -> str:
    """An absolute output path whose folder exists (created), with the expected suffix."""
    path = os.path.abspath(path)
    if not path.lower().endswith(suffix):
        raise ScriptError(f"--out must end in {suffix}: {path}")
    folder = os.path.dirname(path)
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise ScriptError(f"cannot create {folder}: {exc.strerror}") from None
    if not os.access(folder, os.W_OK):
        raise ScriptError(f"cannot write to {folder}")
    return path


def output_dir(path: str) -> str:
    path = os.path.abspath(path)
    if os.path.exists(path) and not os.path.isdir(path):
        raise ScriptError(f"--out {path} exists and is not a folder")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise ScriptError(f"cannot create {path}: {exc.strerror}") from None
    return path


_addon = None


def enable_addon():
    """Build the extension zip, install it into a throw-away user folder, enable it; return the
    module (``bl_ext.user_default.analytic_bump``).  HOME must be redirected before bpy first
    loads, so plain-python runs import bpy only here."""
    global _addon
    if _addon is not None:
        return _addon
    if "bpy" not in sys.modules:
        os.environ["HOME"] = tempfile.mkdtemp(prefix="analytic_bump_home_")
    try:
        import bpy
    except ImportError:
        raise ScriptError("no Blender: run under 'blender -b -P' or install the bpy module (pip install bpy)") from None
    cli = os.path.join(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli", "blender_ext.py")
    out = tempfile.mkdtemp(prefix="analytic_bump_zip_")
    # sys.executable is Blender's bundled Python under the binary, the venv's under bpy.
    r = subprocess.run([sys.executable, cli, "build", "--source-dir", REPO, "--output-dir", out],
                       capture_output=True, text=True)
    zips = [f for f in os.listdir(out) if f.endswith(".zip")]
    if r.returncode != 0 or len(zips) != 1:
        raise ScriptError("building the extension failed: " + (r.stdout + r.stderr).strip().replace("\n", " "))
    name = f"bl_ext.user_default.{ADDON_ID}"
    if name not in sys.modules:
        result = bpy.ops.extensions.package_install_files(
            repo="user_default", filepath=os.path.join(out, zips[0]), enable_on_install=True)
        if result != {"FINISHED"}:
            raise ScriptError("installing the extension failed")
    _addon = importlib.import_module(name)
    return _addon


def _exit(status: int) -> None:
    """Leave without running the interpreter's teardown (bpy 4.x can crash there)."""
    sys.stdout.flush()
    sys.stderr.flush()
    if _running_inside_blender():
        sys.exit(status)  # Blender maps it with --python-exit-code
    os._exit(status)


def run(main) -> None:
    """Run ``main()``; a ScriptError becomes one line on stderr and exit status 1."""
    prog = os.path.basename(sys.argv[0]) if not _running_inside_blender() else "script"
    try:
        status = main()
    except ScriptError as exc:
        sys.stderr.write(f"{prog}: error: {exc}\n")
        _exit(1)
        return
    _exit(int(status or 0))
