#!/usr/bin/env bash
# The linter as CI runs it: ruff (pinned in tools/env.sh, configured in ruff.toml) over the
# repository.  Extra arguments go to `ruff check` (tools/lint.sh --fix).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
py="$(ab_venv 5.2)"
if [ "$("$py" -m ruff --version 2>/dev/null | awk '{print $2}')" != "$AB_RUFF_PIN" ]; then
    echo "installing ruff $AB_RUFF_PIN into $(dirname "$(dirname "$py")") ..." >&2
    "$py" -m pip install --quiet --disable-pip-version-check "ruff==$AB_RUFF_PIN" >&2
fi
cd "$AB_ROOT"
echo "=== ruff $AB_RUFF_PIN"
"$py" -m ruff check "$@" .
