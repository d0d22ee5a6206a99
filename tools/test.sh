#!/usr/bin/env bash
# Install sea-hil into a venv (created or reused) and run the whole suite: lint, types, the
# tests, then the vcan tier on real SocketCAN: natively when vcan can be made here
# (tools/vcan-setup.sh), otherwise inside a throwaway QEMU VM (tools/vm/vcan-vm).
# A skipped vcan test is a failure in the vcan tier (SEA_HIL_REQUIRE_VCAN=1).
#
# Usage: tools/test.sh [pytest args for the main tier...]
#   SEA_HIL_VENV=DIR   venv to use (default .venv)
#   SEA_HIL_VCAN_TIER=native|vm|skip   force how the vcan tier runs (skip is refused when CI=true)
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${SEA_HIL_VENV:-.venv}
py=${PYTHON:-python3}
started=$(date +%s)

if [ ! -x "$venv/bin/python" ]; then
  echo "== creating venv $venv"
  "$py" -m venv "$venv"
fi
echo "== installing sea-hil[dev,plots] into $venv"
"$venv/bin/python" -m pip install -q --disable-pip-version-check -e '.[dev,plots]'
vpy=$(cd "$(dirname "$venv/bin/python")" && pwd)/python

echo "== ruff"
"$vpy" -m ruff check .
echo "== mypy"
"$vpy" -m mypy sea_hil drivers
echo "== structure: import layers, circles, sizes"
"$vpy" tools/check_structure.py

echo "== pytest: unit, integration, two-process (udp_multicast in a private netns)"
"$vpy" -m pytest -q "$@"

tier=${SEA_HIL_VCAN_TIER:-}
if [ -z "$tier" ]; then
  if tools/vcan-setup.sh --check >/dev/null 2>&1; then tier=native; else tier=vm; fi
fi
vcan_tests=(tests/vcan_smoke tests/twoproc)
case $tier in
  native)
    echo "== vcan tier: native SocketCAN"
    if [ "$(id -u)" = 0 ]; then tools/vcan-setup.sh vcan0; else sudo tools/vcan-setup.sh vcan0; fi
    SEA_HIL_VCAN=vcan0 SEA_HIL_REQUIRE_VCAN=1 "$vpy" -m pytest -q -m vcan "${vcan_tests[@]}"
    ;;
  vm)
    echo "== vcan tier: SocketCAN vcan0 inside a throwaway QEMU VM (this kernel has no CAN)"
    if [ "$(id -u)" = 0 ]; then
      tools/vm/install-deps.sh
    elif ! command -v qemu-system-x86_64 >/dev/null; then
      echo "qemu is missing: run 'sudo tools/vm/install-deps.sh' (or SEA_HIL_VCAN_TIER=skip)" >&2
      exit 1
    fi
    tools/vm/vcan-vm --timeout 1500 -- env SEA_HIL_VCAN=vcan0 SEA_HIL_REQUIRE_VCAN=1 \
      "$vpy" -m pytest -q -p no:cacheprovider -p no:hypothesispytest --durations=5 \
      -m "vcan and not vm_heavy" "${vcan_tests[@]}"
    # Under TCG Python is ~20x slower: the VM runs the tier's core (bring-up and frames on
    # the wire, step vs sim for RRC and L1-RRC, watchdog trip, status, estop); the tests
    # marked vm_heavy run on the host tier on udp_multicast, and a native vcan host runs all.
    ;;
  skip)
    if [ "${CI:-}" = true ]; then echo "the vcan tier cannot be skipped in CI" >&2; exit 1; fi
    echo "== vcan tier skipped (SEA_HIL_VCAN_TIER=skip)"
    ;;
  *) echo "SEA_HIL_VCAN_TIER must be native, vm or skip" >&2; exit 2 ;;
esac
echo "== all tiers passed in $(( $(date +%s) - started )) s"
