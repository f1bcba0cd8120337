#!/usr/bin/env bash
# Run the test suite on real Blender: bpy 5.2 LTS (Python 3.13) and 4.5 LTS (Python 3.11) by
# default, or on the versions given (tools/test.sh 5.2).  Extra pytest arguments after --.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
versions=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do versions+=("$1"); shift; done
[ "${1:-}" = "--" ] && shift
[ ${#versions[@]} -gt 0 ] || versions=(5.2 4.5)
status=0
for v in "${versions[@]}"; do
    py="$(ab_venv "$v")"
    echo "=== Blender $v: $("$py" -c 'import bpy; print(bpy.app.version_string)' 2>/dev/null | tail -n 1)"
    (cd "$AB_ROOT" && "$py" -m pytest tests -q -p no:cacheprovider "$@") || status=$?
done
exit $status
