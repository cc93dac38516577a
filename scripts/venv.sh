#!/usr/bin/env bash
# Creates .venv (if missing or stale) with gcs-scripts/requirements.txt and
# prints the path of its python. Used by demo.sh and test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
req=gcs-scripts/requirements.txt
stamp=.venv/.requirements
if [ ! -x .venv/bin/python ] || ! cmp -s "$req" "$stamp"; then
  python3 -m venv .venv >&2
  .venv/bin/python -m pip install --quiet --disable-pip-version-check -r "$req" >&2
  cp "$req" "$stamp"
fi
echo "$PWD/.venv/bin/python"
