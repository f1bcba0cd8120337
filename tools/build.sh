#!/usr/bin/env bash
# Build the installable extension zip into dist/ with Blender's own builder (the one inside
# Blender and inside the bpy wheel): then Edit > Preferences > Get Extensions > Install from Disk.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$AB_ROOT"
mkdir -p dist
if command -v blender >/dev/null 2>&1; then
    exec blender --command extension build --source-dir . --output-dir dist
fi
py="$(ab_venv 5.2)"
cli="$("$py" -c 'import bpy, os; print(os.path.join(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli", "blender_ext.py"))' | tail -n 1)"
"$py" "$cli" build --source-dir . --output-dir dist
