#!/usr/bin/env bash
# Shared by run.sh, tools/test.sh and .ci/run: find Python interpreters and make virtual
# environments with Blender as a Python module (bpy from PyPI), one per Blender version.
#
# Pinned versions (one bpy wheel per Python version on PyPI):
#   Blender 5.2 LTS -> bpy 5.2.4 on Python 3.13;  Blender 4.5 LTS -> bpy 4.5.17 on Python 3.11.
set -euo pipefail

AB_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
AB_VENVS="${AB_VENVS:-$AB_ROOT/.venvs}"

declare -A AB_BPY_PIN=([5.2]=5.2.4 [4.5]=4.5.17)
declare -A AB_PYTHON_FOR=([5.2]=3.13 [4.5]=3.11)

ab_find_python() {  # ab_find_python 3.13 -> path of a python3.13 that runs, or nothing
    local want="$1" c
    for c in "/usr/bin/python$want" "/usr/local/bin/python$want" \
             $(ls -d "$HOME"/.pyenv/versions/"$want"*/bin/python"$want" /root/.pyenv/versions/"$want"*/bin/python"$want" 2>/dev/null) \
             "$(command -v "python$want" 2>/dev/null || true)"; do
        if [ -n "$c" ] && [ -x "$c" ] && "$c" -c 'import sys' >/dev/null 2>&1; then
            echo "$c"; return 0
        fi
    done
    return 1
}

ab_venv() {  # ab_venv 5.2 -> prints the venv's python, creating it (quietly) when missing
    local blender="$1"
    local pin="${AB_BPY_PIN[$blender]:?unknown Blender version $blender (known: ${!AB_BPY_PIN[*]})}"
    local pyver="${AB_PYTHON_FOR[$blender]}"
    local dir="$AB_VENVS/bpy-$pin"
    if [ ! -x "$dir/bin/python" ] || ! "$dir/bin/python" -c 'import bpy, numpy, pytest' >/dev/null 2>&1; then
        local py
        py="$(ab_find_python "$pyver")" || { echo "error: Blender $blender needs Python $pyver (for bpy $pin); none found" >&2; return 1; }
        echo "setting up $dir (Python $pyver, bpy $pin) ..." >&2
        rm -rf "$dir"
        "$py" -m venv "$dir" >&2
        "$dir/bin/python" -m pip install --quiet --disable-pip-version-check "bpy==$pin" numpy pytest >&2
    fi
    echo "$dir/bin/python"
}
