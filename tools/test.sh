#!/usr/bin/env bash
# Run the test suite on real Blender, on every version CI tests (tools/env.sh AB_SUPPORTED:
# every series from 4.2 LTS to 5.3), or on the versions given (tools/test.sh 5.2 4.2).  Extra
# pytest arguments after -- (tools/test.sh 4.5 -- -k teapot); naming test files or folders
# there runs only those (tools/test.sh 4.2 -- tests/core), else the whole suite (tests).
#
# Strict (AB_STRICT=1, see tests/conftest.py): a bpy that is missing or does not import fails
# the run, with its error shown, and every skip must be on the allow-list.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
versions=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do versions+=("$1"); shift; done
[ "${1:-}" = "--" ] && shift
[ ${#versions[@]} -gt 0 ] || versions=("${AB_SUPPORTED[@]}")
export AB_STRICT=1
targets=(tests)
for a in "$@"; do
    [ -e "$AB_ROOT/${a%%::*}" ] && [[ "$a" == tests* ]] && targets=()
done
status=0
summary=()
for v in "${versions[@]}"; do
    start=$SECONDS
    if ! py="$(ab_venv "$v")"; then
        echo "=== Blender $v: FAILED to set up (see the error above)" >&2
        summary+=("Blender $v: setup failed"); status=1; continue
    fi
    echo "=== Blender $v: bpy $(ab_bpy_version "$py") on $("$py" -c 'import sys; print("Python %d.%d.%d" % sys.version_info[:3])')"
    rc=0
    (cd "$AB_ROOT" && "$py" -m pytest "${targets[@]}" -q -p no:cacheprovider "$@") || rc=$?
    [ $rc -eq 0 ] || status=$rc
    summary+=("Blender $v: $([ $rc -eq 0 ] && echo passed || echo "FAILED (pytest exit $rc)") in $((SECONDS - start)) s")
done
echo "=== summary"
printf '  %s\n' "${summary[@]}"
exit $status
