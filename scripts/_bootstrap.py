"""Shared start-up for the headless scripts (render.py, compare.py, and the benchmarks of bench/).

Each script runs both as ``blender -b --python-exit-code 1 -P scripts/X.py -- ARGS`` and as
``python scripts/X.py ARGS`` with the bpy module.  Either way the add-on is used the way a user
gets it: built into a zip by Blender's own extension builder, installed, enabled.  (The source
tree is never imported directly.)  The user's Blender configuration is never touched: under
plain Python HOME points at a throw-away folder before bpy first loads (Blender reads it once)
and the zip goes into its "user_default" repository; under the Blender program, which has read
the real HOME already, the zip goes into a temporary local repository that lives in memory only
(background Blender does not save preferences).  Add ``--factory-startup`` there so that an
installed copy of the add-on is not loaded beside the checkout's.

API: ``enable_addon() -> module``, ``import_bpy() -> bpy``, ``script_args() -> list[str]``,
``run(main)``, ``ScriptError``, ``ArgumentParser`` and the argument types ``int_in``, ``finite_float``,
``positive_float``; ``output_file``, ``output_dir``.

Errors the user can fix are one line on stderr and a non-zero exit status, never a traceback:
argument errors exit 2, ``ScriptError`` exits 1.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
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
    """argparse type: a whole number in [lo, hi] (the add-on's own, ``core.options``)."""
    return source_options().whole_number_in(lo, hi)


def finite_float(text: str) -> float:
    """argparse type: a finite number (the add-on's own, ``core.options``)."""
    return source_options().finite_number(text)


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
    """True in the Blender program (``blender -P``), False under plain Python with bpy."""
    bpy = sys.modules.get("bpy")
    if bpy is not None:  # always imported already inside Blender; the module has no binary
        return bool(bpy.app.binary_path)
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
_own_home = False


def enable_addon():
    """Build the extension zip from this checkout, install and enable it; return its top-level
    module (``bl_ext.<repository>.analytic_bump``) with its sub-packages imported.  Under plain Python, bpy is imported here
    (after HOME is redirected) unless the caller imported it first.  Idempotent."""
    global _addon
    if _addon is not None:
        return _addon
    bpy = import_bpy()
    cli = os.path.join(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli", "blender_ext.py")
    out = tempfile.mkdtemp(prefix="analytic_bump_zip_")
    # sys.executable is Blender's bundled Python under the binary, the venv's under bpy.
    r = subprocess.run([sys.executable, cli, "build", "--source-dir", REPO, "--output-dir", out],
                       capture_output=True, text=True)
    zips = [f for f in os.listdir(out) if f.endswith(".zip")]
    if r.returncode != 0 or len(zips) != 1:
        raise ScriptError("building the extension failed: " + (r.stdout + r.stderr).strip().replace("\n", " "))
    repo = "user_default" if _own_home else _temporary_repository(bpy)
    name = f"bl_ext.{repo}.{ADDON_ID}"
    if name not in sys.modules:
        result = bpy.ops.extensions.package_install_files(
            repo=repo, filepath=os.path.join(out, zips[0]), enable_on_install=True)
        if result != {"FINISHED"}:
            raise ScriptError("installing the extension failed")
    _addon = importlib.import_module(name)
    # Scripts reach the add-on's parts as attributes (addon.mesh.build, addon.studio, ...):
    # import every sub-package, not only those that registration happened to import.
    for info in pkgutil.iter_modules(_addon.__path__):
        if info.ispkg:
            importlib.import_module(f"{name}.{info.name}")
    return _addon


def import_bpy():
    """The bpy module: under plain Python imported here, after HOME points at a throw-away
    folder (unless the caller imported it first); under Blender the running one."""
    global _own_home
    if "bpy" not in sys.modules:
        os.environ["HOME"] = tempfile.mkdtemp(prefix="analytic_bump_home_")
        if sys.platform == "win32":
            os.environ["APPDATA"] = os.environ["HOME"]
        _own_home = True
    try:
        import bpy
    except ImportError:
        raise ScriptError("no Blender: run under 'blender -b -P' or install the bpy module (pip install bpy)") from None
    return bpy


def _temporary_repository(bpy) -> str:
    """A local extension repository in a temporary folder (not saved: background Blender
    keeps its preferences in memory); its module name."""
    folder = tempfile.mkdtemp(prefix="analytic_bump_repo_")
    result = bpy.ops.preferences.extension_repo_add(
        name="Analytic Bump scripts", type="LOCAL", custom_directory=folder, use_custom_directory=True)
    if result != {"FINISHED"}:
        raise ScriptError("could not add a temporary extension repository")
    for repo in bpy.context.preferences.extensions.repos:
        if os.path.realpath(repo.directory) == os.path.realpath(folder):
            return repo.module
    raise ScriptError("the temporary extension repository was not found after adding it")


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


def given_flags(parser, argv) -> set:
    """The destinations of the flags written in ``argv`` (``--name value`` or ``--name=value``),
    so a script can tell a flag given from its default."""
    by_option = {opt: a.dest for a in parser._actions for opt in a.option_strings}
    return {by_option[t.split("=", 1)[0]] for t in argv if t.startswith("--") and t.split("=", 1)[0] in by_option}


def check_settings(parser, args, options, pattern=None, rotation_degrees=False) -> None:
    """Every numeric setting flag against the add-on's ``core.options``, the ranges the
    operators and the settings keep: a value outside is one line and exit status 2.
    ``--param NAME=VALUE`` is checked against ``pattern``'s parameter of that name."""
    import math

    for option in (*options.OPTIONS.values(), *options.TEAPOT_OPTIONS):
        dest = option.flag[2:].replace("-", "_") if option.flag else None
        value = getattr(args, dest, None) if dest else None
        if value is None:
            continue
        if dest == "rotation" and rotation_degrees:
            value = math.radians(value)
        try:
            options.check_size(value) if dest == "size" else option.check(value)
        except ValueError as exc:
            parser.error(f"{option.flag}: {exc}")
    mapping = {n: getattr(args, n, None) for n in ("scale", "rotation", "shear")}
    if any(v is not None for v in mapping.values()):
        if mapping["rotation"] is not None and rotation_degrees:
            mapping["rotation"] = math.radians(mapping["rotation"])
        try:
            options.check_mapping(**{n: v for n, v in mapping.items() if v is not None})
        except ValueError as exc:
            parser.error(f"--scale/--rotation/--shear: {exc}")
    for item in getattr(args, "param", None) or ():
        name, sep, value = item.partition("=")
        option = options.OPTIONS.get(options.param_property_name(pattern or "", name.strip()))
        if sep and option is not None:
            try:
                option.check(value.strip())
            except ValueError as exc:
                parser.error(f"--param {name.strip()}: {exc}")


def warn_ignored(prog, given, ignored, why) -> None:
    """One warning line on stderr for each flag in ``given`` that ``ignored`` lists."""
    for dest in sorted(given & set(ignored)):
        sys.stderr.write(f"{prog}: warning: --{dest.replace('_', '-')} is ignored {why}\n")


def source_options():
    """The add-on's ``core.options`` (bpy-free) from this checkout, for what a script needs
    before the add-on is enabled: its flags, their ranges and defaults.  Loaded by its path
    under a private package name, apart from the installed add-on ``enable_addon`` gives."""
    name = "_analytic_bump_source"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, os.path.join(REPO, "__init__.py"),
                                                      submodule_search_locations=[REPO])
        package = importlib.util.module_from_spec(spec)
        sys.modules[name] = package
        spec.loader.exec_module(package)
    return importlib.import_module(f"{name}.core.options")
