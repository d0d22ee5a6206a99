#!/usr/bin/env bash
# Install sea-hil into a venv (created or reused) and run the main job on the embedded default:
# `sea-hil demo` — RRC against L1-RRC across loads, each run over the full CAN stack
# (controller + emulated CiA 402 drive and CiA 406 encoder on a virtual bus, lockstep).
# Writes MCAP logs and a report under runs/ (or --out FILE.mcap as the base name).
#
# Usage: tools/demo.sh [sea-hil demo args...]     (SEA_HIL_VENV=DIR to choose the venv)
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${SEA_HIL_VENV:-.venv}
if [ ! -x "$venv/bin/python" ]; then
  "${PYTHON:-python3}" -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q --disable-pip-version-check -e '.[plots]'
exec "$venv/bin/sea-hil" demo "$@"
