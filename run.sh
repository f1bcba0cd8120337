#!/usr/bin/env bash
# The main job, on a fresh machine: the side-by-side comparison of analytic bump, true
# displacement and Blender's Bump node, written to out/ (compare.png, error.png, metrics.json).
# Uses `blender` from PATH when it is 4.2 or newer, else Blender as a Python module (bpy 5.2
# from PyPI, set up once in .venvs/).  Extra arguments go to scripts/compare.py.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/tools/env.sh"
cd "$AB_ROOT"
args=("$@")
[ ${#args[@]} -gt 0 ] || args=(--out out)
[[ " ${args[*]}" == *" --out"* ]] || args+=(--out out)  # e.g. ./run.sh --object Suzanne --blend FILE
if command -v blender >/dev/null 2>&1 && blender -b --python-expr 'import bpy, sys; sys.exit(0 if bpy.app.version >= (4, 2, 0) else 1)' >/dev/null 2>&1; then
    exec blender -b --python-exit-code 1 -P scripts/compare.py -- "${args[@]}"
fi
py="$(ab_venv 5.2)"
exec "$py" scripts/compare.py "${args[@]}"
