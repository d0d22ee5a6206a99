#!/usr/bin/env bash
# Install sea-hil into a venv (created or reused) and run the whole suite: lint, types, tests.
# The vcan tier runs natively when vcan0 exists or can be made, otherwise inside a throwaway
# QEMU VM (tools/vm/vcan-vm); under CI=true a skipped vcan tier is a failure.
#
# Usage: tools/test.sh [pytest args...]        (SEA_HIL_VENV=DIR to choose the venv)
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${SEA_HIL_VENV:-.venv}
py=${PYTHON:-python3}

if [ ! -x "$venv/bin/python" ]; then
  echo "== creating venv $venv"
  "$py" -m venv "$venv"
fi
echo "== installing sea-hil[dev]"
"$venv/bin/python" -m pip install -q --disable-pip-version-check -e '.[dev]'

echo "== ruff"
"$venv/bin/python" -m ruff check .
echo "== mypy"
"$venv/bin/python" -m mypy sea_hil drivers

echo "== pytest (unit and integration)"
"$venv/bin/python" -m pytest -q "$@"
