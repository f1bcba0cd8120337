#!/usr/bin/env bash
# Shared by run.sh, tools/test.sh and .ci/run: find Python interpreters and make virtual
# environments with Blender as a Python module (bpy from PyPI), one per Blender version.
#
# Pinned versions: the newest bpy wheel of every Blender series from 4.2 on, as PyPI has them
# (`pip index versions bpy` on 2026-12-16; bpy ships one wheel per series for one Python):
#   Blender 4.2 LTS -> bpy 4.2.23 on Python 3.11     Blender 4.3     -> bpy 4.3.0  on Python 3.11
#   Blender 4.4     -> bpy 4.4.0  on Python 3.11     Blender 4.5 LTS -> bpy 4.5.17 on Python 3.11
#   Blender 5.0     -> bpy 5.0.1  on Python 3.11     Blender 5.1     -> bpy 5.1.2  on Python 3.13
#   Blender 5.2 LTS -> bpy 5.2.4  on Python 3.13     Blender 5.3     -> bpy 5.3.1  on Python 3.13
# A new series: add its pin and Python here and to AB_SUPPORTED once the suite passes on it.
# Wheels are cached in $AB_VENVS/pip-cache (PIP_CACHE_DIR), shared by every venv and CI run.
set -euo pipefail

AB_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
AB_VENVS="${AB_VENVS:-$AB_ROOT/.venvs}"
export PIP_CACHE_DIR="${PIP_CACHE_DIR:-$AB_VENVS/pip-cache}"

# The versions CI tests (tools/test.sh with no arguments); keep in sync with the README and
# blender_manifest.toml's blender_version_min (the oldest one here).
AB_SUPPORTED=(5.3 5.2 5.1 5.0 4.5 4.4 4.3 4.2)
declare -A AB_BPY_PIN=([5.3]=5.3.1 [5.2]=5.2.4 [5.1]=5.1.2 [5.0]=5.0.1 [4.5]=4.5.17 [4.4]=4.4.0 [4.3]=4.3.0 [4.2]=4.2.23)
declare -A AB_PYTHON_FOR=([5.3]=3.13 [5.2]=3.13 [5.1]=3.13 [5.0]=3.11 [4.5]=3.11 [4.4]=3.11 [4.3]=3.11 [4.2]=3.11)
# The versions whose default run (tools/test.sh with no arguments, CI) includes the tests marked
# slow (tests/conftest.py): the oldest and the newest, and the LTS series between them; on the
# others the rest of the suite runs (every operator, build, render and compatibility check).
# Naming versions (tools/test.sh 4.3) runs everything on them.  The default run took 35 min
# from a fresh clone with 5.0 in this list, 27 min without it, on days when one version's whole
# suite took 6-8 min.
AB_FULL_SUITE=(5.3 5.2 4.5 4.2)
ab_full_suite() { [[ " ${AB_FULL_SUITE[*]} " == *" $1 "* ]]; }  # ab_full_suite VERSION: in the list?
# Versions tested at once by a run of several (one pytest per core: the suite runs on one core
# but for its renders and bakes); at most 4 (each takes 1.5-2 GB).
AB_JOBS="${AB_JOBS:-$(n="$(nproc 2>/dev/null || echo 1)"; [ "$n" -gt 4 ] && n=4; echo "$n")}"
# bpy 4.3.0 and 4.4.0 were built against numpy 1.x but accept numpy 2, with which their own
# numpy-using parts fail to import ("numpy.core.multiarray failed to import"): pin numpy there.
AB_NUMPY_1=(4.3 4.4)
# What the tests and scripts import besides bpy (hypothesis: the parser fuzz tests;
# matplotlib: scripts/trade.py's plot): module names, each its own pip name unless AB_PIP_FOR says.
AB_EXTRA_MODULES=(numpy pytest hypothesis matplotlib openjd.cli flip_evaluator)
# The pip requirement of a module whose name is not its pip name (openjd.cli: the render-farm
# templates' runner, tests/blender/test_farm.py; flip_evaluator: NVIDIA's ꟻLIP image error,
# scripts/trade.py).
declare -A AB_PIP_FOR=([openjd.cli]=openjd-cli [flip_evaluator]=flip-evaluator)

# The linter tools/lint.sh (and CI) runs, configured in ruff.toml; installed into the 5.2 venv.
AB_RUFF_PIN=0.17.8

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

ab_bpy_version() {  # ab_bpy_version PYTHON -> "4.2.23" (bpy.app.version), or fails with bpy's error on stderr
    "$1" -c 'import bpy; print("%d.%d.%d" % bpy.app.version)' | tail -n 1
}

ab_venv() {  # ab_venv 5.2 -> prints the venv's python, creating or completing it when needed
    local blender="$1"
    local pin="${AB_BPY_PIN[$blender]:-}"
    if [ -z "$pin" ]; then
        echo "error: unknown Blender version $blender (known: ${!AB_BPY_PIN[*]})" >&2; return 1
    fi
    local pyver="${AB_PYTHON_FOR[$blender]}"
    local dir="$AB_VENVS/bpy-$pin"
    local pip=(-m pip install --quiet --disable-pip-version-check)
    if [ ! -x "$dir/bin/python" ]; then
        local py
        py="$(ab_find_python "$pyver")" || { echo "error: Blender $blender needs Python $pyver (for bpy $pin); none found" >&2; return 1; }
        echo "setting up $dir (Python $pyver, bpy $pin) ..." >&2
        "$py" -m venv "$dir" >&2 || { echo "error: could not create $dir" >&2; return 1; }
    fi
    if ! "$dir/bin/python" -c 'import importlib.util, sys; sys.exit(importlib.util.find_spec("bpy") is None)' >/dev/null 2>&1; then
        echo "installing bpy $pin into $dir ..." >&2
        "$dir/bin/python" "${pip[@]}" "bpy==$pin" >&2 || { echo "error: pip could not install bpy==$pin into $dir" >&2; return 1; }
    fi
    if [[ " ${AB_NUMPY_1[*]} " == *" $blender "* ]] \
        && ! "$dir/bin/python" -c 'import sys, numpy; sys.exit(int(numpy.__version__.split(".")[0]) != 1)' >/dev/null 2>&1; then
        echo "installing numpy<2 into $dir ..." >&2
        "$dir/bin/python" "${pip[@]}" "numpy<2" >&2 || { echo "error: pip could not install numpy<2 into $dir" >&2; return 1; }
    fi
    local missing=() m
    for m in "${AB_EXTRA_MODULES[@]}"; do
        "$dir/bin/python" -c "import importlib.util, sys; sys.exit(importlib.util.find_spec('$m') is None)" >/dev/null 2>&1 || missing+=("${AB_PIP_FOR[$m]:-$m}")
    done
    if [ ${#missing[@]} -gt 0 ]; then
        echo "installing ${missing[*]} into $dir ..." >&2
        "$dir/bin/python" "${pip[@]}" "${missing[@]}" >&2 || { echo "error: pip could not install ${missing[*]} into $dir" >&2; return 1; }
    fi
    # bpy installed is not bpy working: import it (errors shown, not hidden) and check the version.
    local got
    got="$(ab_bpy_version "$dir/bin/python")" || { echo "error: bpy $pin is installed in $dir but does not import (see above); an install cut short (a full disk, Ctrl-C) leaves it so: remove $dir and run again" >&2; return 1; }
    if [ "$got" != "$pin" ]; then
        echo "error: $dir has bpy $got, expected $pin" >&2; return 1
    fi
    echo "$dir/bin/python"
}
