#!/usr/bin/env bash
# Run the test suite on real Blender, on every version CI tests (tools/env.sh AB_SUPPORTED:
# every series from 4.2 LTS to 5.3), or on the versions given (tools/test.sh 5.2 4.2).  Extra
# pytest arguments after -- (tools/test.sh 4.5 -- -k teapot); naming test files or folders
# there runs only those (tools/test.sh 4.2 -- tests/core), else the whole suite (tests).
#
# Several versions run at once (AB_JOBS at a time: one per core, at most 4), each version's
# output shown when it is done.  The default run (no arguments: CI) runs tests/core, which
# needs no Blender, once per distinct Python and numpy rather than once per Blender, and the
# tests marked slow on AB_FULL_SUITE only (see tools/env.sh).
#
# Strict (AB_STRICT=1, see tests/conftest.py): a bpy that is missing or does not import fails
# the run, with its error shown, and every skip must be on the allow-list.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
versions=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do versions+=("$1"); shift; done
[ "${1:-}" = "--" ] && shift
default_run=0
if [ ${#versions[@]} -eq 0 ]; then
    versions=("${AB_SUPPORTED[@]}")
    [ $# -eq 0 ] && default_run=1
fi
export AB_STRICT=1
targets=(tests)
for a in "$@"; do
    [ -e "$AB_ROOT/${a%%::*}" ] && [[ "$a" == tests* ]] && targets=()
done
state="$(mktemp -d "${TMPDIR:-/tmp}/ab-test.XXXXXX")"
trap 'rm -rf "$state"' EXIT
trap 'kill $(jobs -p) 2>/dev/null; exit 130' INT TERM

run_one() {  # run_one VERSION [pytest args...]: set up its venv and run pytest; its status
    local v="$1" start=$SECONDS py rc=0 key
    shift
    if ! py="$(ab_venv "$v")"; then
        echo "=== Blender $v: FAILED to set up (see the error above)" >&2
        echo "Blender $v: setup failed" > "$state/summary-$v"; return 1
    fi
    echo "=== Blender $v: bpy $(ab_bpy_version "$py") on $("$py" -c 'import sys; print("Python %d.%d.%d" % sys.version_info[:3])')"
    local args=("${targets[@]}")
    if [ $default_run -eq 1 ]; then
        args=(tests/blender)
        key="$("$py" -c 'import sys, numpy; print("python%d.%d-numpy%s" % (*sys.version_info[:2], numpy.__version__))')"
        if mkdir "$state/core-$key" 2>/dev/null; then
            args+=(tests/core)
        else
            echo "(tests/core: run once for $key, by another version of this run)"
        fi
        if ! ab_full_suite "$v"; then
            args+=(-m "not slow")
            echo "(tests marked slow: on ${AB_FULL_SUITE[*]} in this run)"
        fi
    fi
    (cd "$AB_ROOT" && "$py" -m pytest "${args[@]}" -q -p no:cacheprovider --basetemp="$state/pytest-$v" "$@") || rc=$?
    echo "Blender $v: $([ $rc -eq 0 ] && echo passed || echo "FAILED (pytest exit $rc)") in $((SECONDS - start)) s" > "$state/summary-$v"
    return $rc
}

status=0
if [ ${#versions[@]} -eq 1 ] || [ "$AB_JOBS" -le 1 ]; then
    for v in "${versions[@]}"; do run_one "$v" "$@" || status=1; done
else
    echo "=== Blender ${versions[*]}: $AB_JOBS at a time, each one's output once it is done"
    declare -A shown=()
    show_done() {
        local v
        for v in "${versions[@]}"; do
            if [ -f "$state/rc-$v" ] && [ -z "${shown[$v]:-}" ]; then
                cat "$state/log-$v"; shown[$v]=1
                [ "$(cat "$state/rc-$v")" = 0 ] || status=1
            fi
        done
    }
    order=("${versions[@]}")
    if [ $default_run -eq 1 ]; then  # the longest first (the whole suite), so that none runs alone at the end
        order=()
        for v in "${versions[@]}"; do ab_full_suite "$v" && order+=("$v"); done
        for v in "${versions[@]}"; do ab_full_suite "$v" || order+=("$v"); done
    fi
    for v in "${order[@]}"; do
        while [ "$(jobs -rp | wc -l)" -ge "$AB_JOBS" ]; do wait -n || true; show_done; done
        ( rc=0; run_one "$v" "$@" > "$state/log-$v" 2>&1 || rc=$?; echo $rc > "$state/rc-$v" ) &
    done
    wait
    show_done
fi
echo "=== summary"
for v in "${versions[@]}"; do cat "$state/summary-$v" 2>/dev/null || echo "Blender $v: did not finish"; done | sed 's/^/  /'
exit $status
